"""Tests that kill mutants which survived mutation testing (mutmut 3) of the simulator
(hybrid/zeno.py, locate.py, runtime.py, ...) against the fast core tests.

Each test's docstring names the mutant(s) it kills, in mutmut's naming
(``hybrid.zeno.xǁZenoMonitorǁjump__mutmut_11`` is the 11th mutant of ZenoMonitor.jump) and by
the change it makes.  Expected values are exact (binary fractions, so that every dwell and
every sum below is computed without rounding) or closed forms.
"""

import numpy as np
import pytest

from hybrid.zeno import ZenoMonitor

EPS = float(np.finfo(float).eps)


def first_detection(monitor: ZenoMonitor, times):
    """(index of the jump at which the monitor reports Zeno, its estimate), or None."""
    for k, t in enumerate(times):
        found = monitor.jump(t)
        if found is not None:
            return k, found[0]
    return None


def halving(t0: float, span: float, n: int = 40):
    """Jumps at t0 + span * (1 - 2**-k), k = 0..n-1: dwells span * 2**-k, ratio 1/2, the
    accumulation point t0 + span; all exact in binary floating point."""
    return [t0 + span * (1.0 - 2.0 ** -k) for k in range(n)]


# ------------------------------------------------------------------- hybrid/zeno.py
def test_zeno_geometric_detection_with_the_smallest_window():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_11 (``before = d[+2]`` for ``d[-2]``):
    with zeno_window = 3 (the smallest the run allows) d[2] is the last dwell itself, the
    ratio is 1 and the geometric test never fires.

    Dwells 2**-k from t0 = 0: the remaining time d r / (1 - r) = 2**-k falls below
    horizon * elapsed = 1e-4 * (1 - 2**-k) first at k = 14; the estimate is exactly 1."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 100.0)
    assert first_detection(monitor, halving(0.0, 1.0)) == (14, 1.0)


def test_zeno_horizon_is_relative_to_the_time_elapsed_since_t0():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_19 (``abs(t + self.t0)`` for
    ``abs(t - self.t0)``): the same halving dwells started at t0 = 1000 must be detected at the
    same jump (k = 14, elapsed time 1 - 2**-k) with the estimate exactly 1001, not at k = 3
    as a scale of t + t0 ~ 2001 would give."""
    monitor = ZenoMonitor(8, 1e-9, 1e-4, 1000.0, 2000.0)
    assert first_detection(monitor, halving(1000.0, 1.0)) == (14, 1001.0)


def test_zeno_horizon_at_tiny_times():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_20 (``64.0 * EPS / abs(t)`` for
    ``64.0 * EPS * abs(t)``): near t = 1e-12 the floor of the scale (64 ulps of t) is far
    below the elapsed time; divided by t it would be ~1e-2 and fire at the first window.

    Dwells 2**-40 * 2**-k (dwell_limit 1e-30: not chattering): detected at k = 14, estimate
    exactly 2**-40."""
    span = 2.0 ** -40
    monitor = ZenoMonitor(8, 1e-30, 1e-4, 0.0, 1.0)
    assert first_detection(monitor, halving(0.0, span)) == (14, span)


@pytest.mark.parametrize("denominator, expected", [(63.5, (3, 1.0 + 8 * EPS)), (64.5, None)])
def test_zeno_scale_floor_is_64_ulps_of_t(denominator, expected):
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_22 (``65.0 * EPS`` for ``64.0 * EPS``):
    jumps at 1, 1 + 4 ulps, 1 + 6 ulps, 1 + 7 ulps (dwells 4, 2, 1 ulps, ratio 1/2) have an
    elapsed time below the floor, so the scale is exactly 64 EPS t and the remaining time is
    one ulp: with horizon 1/63.5 it is under horizon * scale (estimate 1 + 8 ulps), with
    1/64.5 it is not (65 EPS t would make it fire)."""
    monitor = ZenoMonitor(3, 1e-30, 1.0 / denominator, 1.0, 2.0)
    times = [1.0, 1.0 + 4 * EPS, 1.0 + 6 * EPS, 1.0 + 7 * EPS]
    assert first_detection(monitor, times) == expected


def test_zeno_monitor_after_two_simultaneous_jumps():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_27 (``if (before > 0) or True``) and
    __mutmut_29 (``if before >= 0``): two jumps at the same instant (a zero dwell, as when a
    guard holds right after a reset) followed by a long dwell is not Zeno, and the ratio of
    the last two dwells must not be taken (it would divide by zero)."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 100.0)
    assert first_detection(monitor, [0.0, 0.5, 0.5, 1.5, 3.0]) is None


def test_zeno_geometric_detection_of_long_dwells_late_in_a_long_run():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_28 (``r = last * before`` for
    ``last / before``): dwells 4, 2, 1 after t = 10000 shrink by 1/2, the remaining time
    (1) is below 1e-4 of the elapsed time (10007), so the accumulation point 10008 is
    reported; the product of the dwells (2) is no ratio below 1."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 1e5)
    assert first_detection(monitor, [10000.0, 10004.0, 10006.0, 10007.0]) == (3, 10008.0)


@pytest.mark.parametrize("t_final", [1.0, 100.0])
def test_zeno_accumulation_point_exactly_at_t_final_is_reached(t_final):
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_112 (``estimate < self.t_final`` for
    ``<=``): halving dwells accumulate at exactly 1.0; a run that ends at t_final = 1.0
    reaches that point, so the Zeno cut is made (the same jump and estimate as for a later
    t_final)."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, t_final)
    assert first_detection(monitor, halving(0.0, 1.0)) == (14, 1.0)


def test_zeno_periodic_jumps_at_the_dwell_limit_are_not_zeno():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_36 (``0 < r <= 1``), __mutmut_37
    (``0 < r < 2``: both divide by 1 - r = 0) and __mutmut_45 (``max(d) <= dwell_limit``:
    chattering is every dwell *below* the limit): jumps exactly one dwell limit apart."""
    monitor = ZenoMonitor(3, 1.0, 1e-4, 0.0, 100.0)
    assert first_detection(monitor, [float(k) for k in range(10)]) is None


def test_zeno_irregularly_shrinking_dwells_are_not_geometric():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_84 (``... and max(ratios) < 1 or
    spread < 0.05``), __mutmut_85 (``0 < min(ratios) or ...``) and __mutmut_96 (spread
    ``< 1.05``): dwells 10000, 5000, 1 shrink (ratios 0.5, 2e-4) but not by a steady ratio,
    so no accumulation point is extrapolated."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 1e5)
    assert first_detection(monitor, [0.0, 1e4, 1.5e4, 1.5e4 + 1.0]) is None


def test_zeno_a_ratio_of_one_in_the_window_is_not_geometric():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_90 (``max(ratios) <= 1``) and
    __mutmut_91 (``max(ratios) < 2``): dwells 1, 1, 0.98 late in a run (ratios 1 and 0.98,
    spread 0.02): every ratio must be below 1, so this is not reported, although the
    extrapolation (48) would be below 1e-4 of the elapsed time (50)."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 1e7)
    assert first_detection(monitor, [5e5, 5e5 + 1.0, 5e5 + 2.0, 5e5 + 2.98]) is None


def test_zeno_extrapolates_with_the_last_ratio():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_98 (``ratios[+1]``) and __mutmut_99
    (``ratios[-2]``), with the remaining-time and estimate mutants __mutmut_100..108: dwells
    1024, 512, 272, 136 (ratios 1/2, 17/32, 1/2, spread 1/32) from t = 1e7 extrapolate with
    the last ratio 1/2: remaining 136 * 1 = 136, estimate exactly 10001944 + 136."""
    monitor = ZenoMonitor(4, 1e-9, 1e-4, 0.0, 1e8)
    times = [1e7, 1e7 + 1024, 1e7 + 1536, 1e7 + 1808, 1e7 + 1944]
    assert first_detection(monitor, times) == (4, 1e7 + 2080)


# chattering: every dwell in the window below zeno_dwell
def test_zeno_chattering_estimate_is_the_geometric_limit():
    """Kills the chattering-estimate mutants of hybrid.zeno.xǁZenoMonitorǁjump (e.g.
    __mutmut_50 ``d[+1] / d[-2]``, __mutmut_52 ``d[-1] / d[+2]``, __mutmut_53 ``d[-3]``,
    __mutmut_57 ``d[-2] > 1``, __mutmut_60..69) and __mutmut_73 (``estimate >= t_final``):
    five dwells 2**-31 .. 2**-35 (all below 1e-9) from t = 1, ratio 1/2: chattering, with the
    accumulation estimated at exactly 1 + 2**-30, which equals t_final and is reached."""
    t_acc = 1.0 + 2.0 ** -30
    monitor = ZenoMonitor(5, 1e-9, 1e-4, 0.0, t_acc)
    times = [1.0 + 2.0 ** -30 * (1.0 - 2.0 ** -k) for k in range(6)]
    found = first_detection(monitor, times)
    assert found == (5, t_acc)


def test_zeno_chattering_estimate_with_a_zero_dwell_earlier_in_the_window():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_54 (``if d[+2] > 0``) and __mutmut_55
    (``if d[-3] > 0``): dwells (4, 2, 0, 2, 1) * 2**-33: the last two give the ratio 1/2, so
    the estimate is the last jump plus one more dwell, whatever an earlier dwell was."""
    u = 2.0 ** -33
    times = [1.0, 1.0 + 4 * u, 1.0 + 6 * u, 1.0 + 6 * u, 1.0 + 8 * u, 1.0 + 9 * u]
    monitor = ZenoMonitor(5, 1e-9, 1e-4, 0.0, 2.0)
    assert first_detection(monitor, times) == (5, 1.0 + 10 * u)


def test_zeno_chattering_estimate_after_a_zero_dwell():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_56 (``if d[-2] >= 0``), __mutmut_61
    (``if (0 < r < 1) or True``), __mutmut_71 (``0 < r <= 1``) and __mutmut_72 (``r < 2``):
    dwells (4, 2, 1, 0, 1) * 2**-33: after a zero dwell no ratio is known (r = 1) and the
    estimate is the last jump itself; no division by zero."""
    u = 2.0 ** -33
    times = [1.0, 1.0 + 4 * u, 1.0 + 6 * u, 1.0 + 7 * u, 1.0 + 7 * u, 1.0 + 8 * u]
    monitor = ZenoMonitor(5, 1e-9, 1e-4, 0.0, 2.0)
    assert first_detection(monitor, times) == (5, 1.0 + 8 * u)


def test_zeno_zero_dwell_between_long_ones_is_not_geometric():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_75 (``min(d) < 0`` for ``<= 0``):
    dwells 1, 0, 1e-12 (not chattering: one is above the limit) have no ratios (the zero
    would be divided by)."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 100.0)
    assert first_detection(monitor, [0.0, 1.0, 1.0, 1.0 + 2.0 ** -40]) is None


def test_zeno_chattering_needs_every_dwell_below_the_limit():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_45 (``max(d) <= dwell_limit``): dwells
    1, 0.5, 0.25 with zeno_dwell = 1: the first equals the limit, so this is not chattering,
    and the geometric test (remaining 0.25, far above 1e-4 of 1.75) does not fire either."""
    monitor = ZenoMonitor(3, 1.0, 1e-4, 0.0, 100.0)
    assert first_detection(monitor, [0.0, 1.0, 1.5, 1.75]) is None


def test_zeno_no_cut_when_the_accumulation_point_is_after_t_final():
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_109 (``remaining < ... or estimate <=
    t_final``): halving dwells accumulating at 1.0 are not cut in a run that ends at 0.99."""
    monitor = ZenoMonitor(3, 1e-9, 1e-4, 0.0, 0.99)
    assert first_detection(monitor, halving(0.0, 1.0)) is None


@pytest.mark.parametrize("horizon, expected", [(1.0 / 10007, None), (1.0001 / 10007, (3, 10008.0))])
def test_zeno_remaining_time_must_be_strictly_below_the_horizon(horizon, expected):
    """Kills hybrid.zeno.xǁZenoMonitorǁjump__mutmut_110 (``remaining <= horizon * scale``):
    dwells 4, 2, 1 after t = 10000 with zeno_dwell = 1.5 (the last dwell is below it, the
    others not: no chattering, and the last-ratio pre-check is skipped); remaining 1,
    elapsed 10007, and horizon 1/10007 makes horizon * scale exactly 1.0: not below."""
    assert (1.0 / 10007) * 10007.0 == 1.0
    monitor = ZenoMonitor(3, 1.5, horizon, 0.0, 1e5)
    assert first_detection(monitor, [10000.0, 10004.0, 10006.0, 10007.0]) == expected


# ------------------------------------------------------------------- hybrid/runtime.py, locate.py
import hybrid  # noqa: E402
from hybrid import Automaton, Mode, Transition  # noqa: E402

METHODS = ["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]


def _automaton(states, modes, transitions, **initial):
    return Automaton(name="test", states=list(states), discrete=[], params={}, modes=modes,
                     transitions=list(transitions), events=[], initial={"mode": modes[0].name, "state": initial})


@pytest.mark.parametrize("with_equality", [False, True])
def test_hidden_pair_without_interior_samples(with_equality):
    """Kills hybrid.runtime.xǁModeRuntimeǁchanges__mutmut_2 (``truth_a == truth_b``) and,
    with an equality relation in the mode, __mutmut_4 (``changed = ...`` for ``changed |=``:
    the truth changes of the ordered relations dropped when the mode has an eq/ne relation).

    x' = 1 from 0, guard (x - 1)**2 <= 0.01: true only on [0.9, 1.1], inside one solver step
    and, with event_samples=0 (which simulate raises to one interior point), between two scan
    points: only the hidden-pair probe finds it.
    Closed form: the jump is at t = 0.9, on every method.  (With the mutants the crossing
    is missed: no jump, or the x == 2.5 one.)"""
    transitions = [Transition("m", "e", "(x - 1)**2 <= 0.01")]
    if with_equality:
        transitions.append(Transition("m", "f", "x == 2.5"))
    model = _automaton(["x"], [Mode("m", {"x": "1"}), Mode("e", {}), Mode("f", {})], transitions, x=0.0)
    for method in METHODS:
        traj = hybrid.simulate(model, 3.0, method=method, event_samples=0)
        assert [jp.target for jp in traj.jumps] == ["e"], method
        assert abs(traj.jumps[0].t - 0.9) < 1e-14, (method, traj.jumps[0].t)


from hybrid.locate import far_side, resolution  # noqa: E402


def test_resolution_is_a_millionth_of_the_step_or_64_ulps_of_t():
    """Kills the hybrid.locate.x_resolution mutants (__mutmut_1..15: ``1e-6 / step``,
    ``1.000001 * step``, ``64.0 * EPS / max(...)``, ``64.0 / EPS``, ``65.0 * EPS``, and the
    ones dropping or replacing an argument of either max): exact values on both branches,
    with the larger |t| at either end."""
    assert resolution(0.0, 2.0, 2.0) == 1e-6 * 2.0
    assert resolution(-2e6, -1.9e6, 1e5) == 1e-6 * 1e5
    assert resolution(-3e6, -3e6 + 1e-3, 1e-3) == 64.0 * EPS * 3e6
    assert resolution(3e6 - 1e-3, 3e6, 1e-3) == 64.0 * EPS * 3e6


def _counted(f, limit=200):
    calls = []

    def g(t):
        calls.append(t)
        if len(calls) > limit:
            raise RuntimeError("far_side does not terminate")
        return f(t)
    return g, calls


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_far_side_returns_the_root_when_it_is_already_on_the_far_side_or_zero(side):
    """Kills hybrid.locate.x_far_side__mutmut_3 (``value == 0.0 and ...``), __mutmut_4
    (``value != 0.0``), __mutmut_5 (``value == 1.0``) and __mutmut_7 (``sign != side``):
    a root where f is zero, or already has the far end's sign, is returned as it is."""
    root, t_end = 0.5, 1.0
    f, _ = _counted(lambda t: 0.0 if t == root else side)
    assert far_side(f, root, t_end, side) == root
    f, _ = _counted(lambda t: side * (1.0 + (t - root)))
    assert far_side(f, root, t_end, side) == root


def test_far_side_steps_in_doubling_ulps():
    """Kills hybrid.locate.x_far_side__mutmut_15 (loop never entered), __mutmut_25
    (``root - step``), __mutmut_28..32 (the in-loop sign test), __mutmut_33
    (``step = 2.0``), __mutmut_34 (``step /= 2.0``: never terminates) and __mutmut_35
    (``step *= 3.0``): f changes sign 3 ulps after root; the candidates are root + 1, 2, 4
    ulps, so the first on the far side is exactly root + 4 ulps (a zero at root + 3 ulps
    would be returned by a tripling step)."""
    root = 1.0
    u = np.spacing(root)
    crossing = root + 3 * u
    f, calls = _counted(lambda t: t - crossing)
    assert far_side(f, root, 2.0, 1.0) == root + 4 * u
    assert calls == [root, root + u, root + 2 * u, root + 4 * u]


def test_far_side_with_the_end_at_the_root():
    """Kills hybrid.locate.x_far_side__mutmut_19 (``else True``: the loop would run, and
    never end, when t_end is not after root): root == t_end with f on the near side
    returns t_end without stepping."""
    f, calls = _counted(lambda t: -1.0)
    assert far_side(f, 1.0, 1.0, 1.0) == 1.0
    assert calls == [1.0]


def test_far_side_returns_a_candidate_where_f_is_zero():
    """Kills hybrid.locate.x_far_side__mutmut_30 (``value == 1.0`` for ``value == 0.0`` in the
    stepping loop): f is exactly zero at root + 2 ulps, which is on the boundary and returned
    (not the next candidate, root + 4 ulps)."""
    root = 1.0
    u = np.spacing(root)
    f, calls = _counted(lambda t: t - (root + 2 * u))
    assert far_side(f, root, 2.0, 1.0) == root + 2 * u
    assert calls == [root, root + u, root + 2 * u]


def test_hidden_pair_of_an_event_without_interior_samples():
    """Kills the mutants of the second half of hybrid.locate.xǁScannerǁexamine (from the
    probe to the right end: __mutmut_85..130, e.g. ``back = rt.changes(R_star, R_right, ...)``
    with its arguments swapped or dropped, ``if not back.any()`` negated, the last bracket's
    ends replaced) and of the probe's event tracking.

    A record-only event 0.01 - (x - 1)**2 on x' = 1 from 0 crosses zero twice inside one
    step, between two scan points (event_samples=0, raised to one interior point by simulate): up at exactly x = 0.9 and down
    at x = 1.1 (closed form), both recorded, on every method."""
    from hybrid import Event

    model = _automaton(["x"], [Mode("m", {"x": "1"}, events=[Event("0.01 - (x - 1)**2", name="near")])], [],
                       x=0.0)
    for method in METHODS:
        traj = hybrid.simulate(model, 3.0, method=method, event_samples=0)
        assert [(ev.name, ev.direction) for ev in traj.events] == [("near", 1), ("near", -1)], method
        np.testing.assert_allclose([ev.t for ev in traj.events], [0.9, 1.1], rtol=0, atol=1e-14, err_msg=method)
        assert traj.termination == "t_final" and not traj.jumps


def test_tangent_guard_without_interior_samples():
    """Kills hybrid.locate.xǁScannerǁexamine__mutmut_67 (the probe's state ``y_star`` not
    passed to the first bracket: the jump's state is taken at the probe) and __mutmut_28
    (``t_star = left_t + s_star / (right_t - left_t)``: the probe off the fitted extremum).

    Guard (x - 1)**2 <= 0 on x' = 1 from 0 only touches: it holds at the single instant
    t = 1 (closed form), inside one step and, with event_samples=0 (raised to one interior
    point), between two scan points; the hidden-pair probe lands on the extremum and the jump is taken there, with
    the state x = 1, on every method."""
    model = _automaton(["x"], [Mode("m", {"x": "1"}), Mode("e", {})], [Transition("m", "e", "(x - 1)**2 <= 0")],
                       x=0.0)
    for method in METHODS:
        traj = hybrid.simulate(model, 3.0, method=method, event_samples=0)
        assert len(traj.jumps) == 1, method
        jump = traj.jumps[0]
        assert abs(jump.t - 1.0) < 1e-14 and abs(jump.pre["x"] - 1.0) < 1e-14, (method, jump)


VALUES = [0.0, -0.0, 1.5, -2.0, 5e-324, -5e-324, np.inf, -np.inf, np.nan, 1e308]


@pytest.mark.parametrize("side", [1.0, -1.0])
@pytest.mark.parametrize("value", VALUES)
def test_locates_sign_tests_are_numpys(value, side):
    """hybrid.locate.sign and .beyond (the event path's scalar tests without numpy) give what
    ``np.sign`` and ``value == 0 or np.sign(value) == side`` give, at zeros of both signs,
    subnormals, infinities and NaN."""
    from hybrid.locate import beyond, sign

    expected = np.sign(value)
    assert (sign(value) == expected) or (np.isnan(expected) and np.isnan(sign(value)))
    assert beyond(value, side) == bool(value == 0.0 or np.sign(value) == side)
    assert beyond(np.float64(value), side) == beyond(value, side)


@pytest.mark.filterwarnings("ignore:overflow encountered")
@pytest.mark.parametrize("shape", [(0,), (1,), (3,), (24,), (25,), (4, 6), (7, 5)])
def test_finite_and_any_true_are_numpys_on_small_and_large_arrays(shape):
    """hybrid.runtime.finite (an elementwise loop up to 24 entries, a sum beyond) and any_true
    give ``np.isfinite(a).all()`` and ``a.any()``, with a NaN, an infinity or an overflowing
    sum of finite values at any position."""
    from hybrid.runtime import any_true, finite

    base = np.arange(1.0, 1.0 + int(np.prod(shape))).reshape(shape)
    assert finite(base)
    cases = [base]
    for position in range(base.size):
        for bad in (np.nan, np.inf, -np.inf, 1e308):
            case = base.copy().reshape(-1)
            case[position] = bad
            if bad == 1e308:
                case[:] = 1e308  # every term finite, the sum not
            cases.append(case.reshape(shape))
    for case in cases:
        assert finite(case) == bool(np.isfinite(case).all())
    if len(shape) == 1:
        for k in range(-1, shape[0]):
            flags = np.zeros(shape, dtype=bool)
            if k >= 0:
                flags[k] = True
            assert any_true(flags) == bool(flags.any())
