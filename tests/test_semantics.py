"""The simulator's semantics on the defect classes of issue 10, every method, closed forms.

Each test here failed on the commit before the fix (5bde436), or protects a rule of
docs/semantics.md that a mutation of hybrid/run.py, locate.py, crossing.py or zeno.py
would break.
"""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import hybrid
from hybrid import Automaton, Event, Mode, ModelError, SimulationError, Transition
from hybrid.compile import compiled
from models import bouncing_ball, thermostat

METHODS = ["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]
EPS = float(np.finfo(float).eps)


def automaton(states, modes, transitions=(), *, discrete=(), params=None, initial_mode=None, events=(), **initial):
    return Automaton(name="test", states=list(states), discrete=list(discrete), params=params or {},
                     modes=modes, transitions=list(transitions), events=list(events),
                     initial={"mode": initial_mode or modes[0].name, "state": initial})


def ulps(a: float, b: float) -> float:
    return abs(a - b) / np.spacing(max(abs(a), abs(b)))


# ------------------------------------------------------------- 1. relation sharing
def test_relations_differing_in_the_last_ulps_are_not_merged():
    base = 100.0001
    close = float(np.nextafter(np.nextafter(np.nextafter(base, 200), 200), 200))  # 3 ulps above
    for second in (100.0004, close):
        model = automaton(["u"], [Mode("m", {"u": "1"}), Mode("a", {}), Mode("b", {})],
                          [Transition("m", "a", f"u >= {base!r} and k == 0", label="A"),
                           Transition("m", "b", f"u >= {second!r} and k == 1", label="B")],
                          discrete=["k"], u=0.0, k=1)
        relations = compiled(model).analysis.modes["m"].relations
        assert len(relations) == 4  # two thresholds, k == 0, k == 1
        traj = hybrid.simulate(model, 200.0, method="RK45")
        assert [jp.label for jp in traj.jumps] == ["B"]
        assert ulps(traj.jumps[0].t, second) <= 4 and (second == close or traj.jumps[0].t > 100.0003)


# ------------------------------------------------------------- 2. one-state implicit methods
@pytest.mark.parametrize("method", METHODS)
def test_one_state_thermostat_on_every_method(method):
    model = thermostat.build()
    traj = hybrid.simulate(model, 100.0, method=method, rtol=1e-10, atol=1e-12)
    exact = np.array(thermostat.switch_times(model, len(traj.jumps)))
    assert traj.termination == "t_final" and len(traj.jumps) >= 20
    assert np.max(np.abs(np.array([jp.t for jp in traj.jumps]) - exact)) < 1e-6


# ------------------------------------------------------------- 3. options after a jump
@pytest.mark.parametrize("method", METHODS)
def test_first_step_and_max_step_after_a_jump_near_t_final(method):
    # The jump at 0.95 leaves 0.05 of the span, less than first_step.
    model = automaton(["x"], [Mode("m", {"x": "1"})], [Transition("m", "m", "x >= 0.95", {"x": "0"})], x=0.0)
    for options in ({"first_step": 0.1}, {"first_step": 0.1, "max_step": 0.2}, {"max_step": 1e-3}):
        traj = hybrid.simulate(model, 1.0, method=method, **options)
        assert traj.termination == "t_final" and traj.t[-1] == 1.0
        assert traj.jumps[0].t == pytest.approx(0.95, abs=1e-12)
        assert traj.final_state["x"] == pytest.approx(0.05, abs=1e-12)


# ------------------------------------------------------------- 4. non-finite Jacobian
@pytest.mark.parametrize("method", METHODS)
def test_draining_tank_with_an_infinite_jacobian_matches_the_closed_form(method):
    # h' = -k sqrt(max(h, 0)): h(t) = (sqrt(h0) - k t / 2)^2 until 2 sqrt(h0) / k, then 0.  The
    # exact Jacobian -k / (2 sqrt(h)) is infinite at h = 0 although the flow is finite.
    tank = automaton(["h"], [Mode("m", {"h": "-k*sqrt(max(h, 0))"})], params={"k": 1.0}, h=1.0)
    traj = hybrid.simulate(tank, 4.0, method=method, rtol=1e-10, atol=1e-12)
    exact = np.where(traj.t < 2.0, (1.0 - traj.t / 2.0) ** 2, 0.0)
    assert traj.termination == "t_final"
    assert np.max(np.abs(traj.x[:, 0] - exact)) < 1e-7
    if method in ("Radau", "BDF"):
        assert traj.stats["jacobian_fallbacks"] >= 1  # said so, in the statistics
        # the flatter side's quotient: 32 (Radau) and 63 (BDF) steps; the steep side took 4,327
        assert traj.stats["steps"] < 200, traj.stats
    elif method != "LSODA":  # LSODA uses a Jacobian only while it is in its stiff mode
        assert traj.stats["jacobian_fallbacks"] == 0  # explicit methods never ask for one


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_the_jacobian_fallback_evaluates_a_time_dependent_flow_at_its_time(method):
    """h' = -k (1 + sin(t)/2) sqrt(max(h, 0)): sqrt(h) = 1 - (k/2)(t + (1 - cos t)/2) until it
    reaches 0 (a mutation study found the fallback's quotients untested off t-independent flows)."""
    tank = automaton(["h"], [Mode("m", {"h": "-k*(1 + 0.5*sin(t))*sqrt(max(h, 0))"})], params={"k": 1.0}, h=1.0)
    traj = hybrid.simulate(tank, 4.0, method=method, rtol=1e-10, atol=1e-12)
    root = np.maximum(1.0 - 0.5 * (traj.t + 0.5 * (1.0 - np.cos(traj.t))), 0.0)
    assert traj.stats["jacobian_fallbacks"] >= 1
    assert np.max(np.abs(traj.x[:, 0] - root ** 2)) < 1e-7


@pytest.mark.parametrize("method", METHODS)
def test_time_dependent_flows_and_jacobians_see_their_time(method):
    """x' = -(1 + t) x from 1: x = exp(-(t + t^2/2)); the flow and its exact Jacobian (-(1 + t))
    are evaluated at the stepper's time (survivors of a mutation study put None or the state's
    slot there)."""
    model = automaton(["x"], [Mode("m", {"x": "-(1 + t)*x"})], x=1.0)
    traj = hybrid.simulate(model, 2.0, method=method, rtol=1e-10, atol=1e-13)
    assert np.max(np.abs(traj.x[:, 0] - np.exp(-(traj.t + traj.t ** 2 / 2)))) < 1e-8
    assert traj.stats["jacobian_fallbacks"] == 0


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_every_jacobian_fallback_is_counted(method):
    """A drained tank refilled to nothing every second: each flow's Jacobian is asked for at
    h = 0, where it is infinite, so every evaluation is a fallback."""
    tank = automaton(["h"], [Mode("m", {"h": "-sqrt(max(h, 0))"})],
                     [Transition("m", "m", "t >= n + 1", {"h": "0", "n": "n + 1"})], discrete=["n"], h=0.0, n=0)
    traj = hybrid.simulate(tank, 4.5, method=method)
    assert len(traj.jumps) == 4 and np.all(traj.x[:, 0] == 0.0)
    assert traj.stats["jacobian_fallbacks"] == traj.stats["njev"] >= 3, traj.stats


def test_a_flow_not_finite_at_the_start_names_the_time_mode_and_state():
    model = automaton(["x"], [Mode("m", {"x": "log(x)"})], x=0.0)
    with pytest.raises(SimulationError, match="the flow of mode 'm' is not finite") as info:
        hybrid.simulate(model, 1.0)
    assert info.value.t == 0.0 and info.value.mode == "m" and info.value.state == {"x": 0.0}


@pytest.mark.parametrize("method", METHODS)
def test_dense_and_sampled_runs_record_the_discrete_states(method):
    """With dense_output or t_eval every sample carries the discrete states too (x: the
    continuous states, then the discrete ones)."""
    model = automaton(["x"], [Mode("m", {"x": "1"})], [Transition("m", "m", "x >= 1", {"x": "0", "k": "k + 1"})],
                      discrete=["k"], x=0.0, k=0)
    for options in ({"dense_output": True}, {"t_eval": np.linspace(0.0, 3.5, 15)}):
        traj = hybrid.simulate(model, 3.5, method=method, **options)
        assert traj.x.shape[1] == 2
        assert np.array_equal(traj.x[:, 1], np.array(traj.j, dtype=float)), (traj.x[:, 1], traj.j)
        assert traj.j[-1] == 3


def test_every_non_finite_message_names_its_function():
    flow = automaton(["x"], [Mode("m", {"x": "-sqrt(x) - 1"})], x=1.0)
    with pytest.raises(SimulationError, match="the flow of mode 'm' is not finite"):
        hybrid.simulate(flow, 5.0)
    reset = automaton(["x"], [Mode("m", {"x": "-1"})], [Transition("m", "m", "x <= 0", {"x": "log(x - 1)"},
                                                                   label="drop")], x=1.0)
    with pytest.raises(SimulationError, match="the reset of transition 'drop' is not finite"):
        hybrid.simulate(reset, 5.0)
    invariant = automaton(["x"], [Mode("m", {"x": "-1"}, invariant="log(x) >= -50")], x=1.0)
    with pytest.raises(SimulationError, match=r"the invariant of mode 'm' is not finite \(relation 'log\(x\) >= -50'"):
        hybrid.simulate(invariant, 5.0)
    event = automaton(["x"], [Mode("m", {"x": "-1"}, events=[Event("log(x) + 50", name="low")])], x=1.0)
    with pytest.raises(SimulationError, match="an event is not finite"):
        hybrid.simulate(event, 5.0)


# ------------------------------------------------------------- 5. crossings inside long steps
def _upward_crossings(amplitude, omega, phase, level, t_final):
    """Where amplitude*sin(omega*t + phase) >= level first holds after being false, from t = 0
    (and t = 0 itself if it holds there): the self-loop's firing times, its guard held back
    after each jump until it has been seen false."""
    base = math.asin(level / amplitude)
    times = [0.0] if amplitude * math.sin(phase) >= level else []
    n = math.ceil((phase - base) / (2 * math.pi))
    while True:
        t = (base + 2 * math.pi * n - phase) / omega
        if t > t_final:
            return np.array(times)
        if t > 0.0:
            times.append(t)
        n += 1


oscillations = st.tuples(st.floats(0.5, 2.0), st.floats(3.0, 60.0), st.floats(0.0, 2 * math.pi),
                         st.floats(-0.9, 0.9))


@settings(max_examples=12)
@given(oscillations, st.sampled_from(["t", "x"]))
def test_oscillating_guards_lose_no_crossing_on_any_method(wave, variable):
    """Randomised oscillating guards on a linear flow (x' = 1 from 0, so x = t) against the
    closed-form crossing times; the default LSODA steps over many periods at once."""
    amplitude, omega, phase, fraction = wave
    level = fraction * amplitude
    # not on the boundary at t0 or at t_final, where rounding decides
    assume(abs(amplitude * math.sin(phase) - level) > 1e-9 and abs(amplitude * math.sin(6 * omega + phase) - level) > 1e-9)
    guard = f"{amplitude!r}*sin({omega!r}*{variable} + {phase!r}) >= {level!r}"
    model = automaton(["x"], [Mode("m", {"x": "1"})], [Transition("m", "m", guard, {"k": "k + 1"})],
                      discrete=["k"], x=0.0, k=0)
    exact = _upward_crossings(amplitude, omega, phase, level, 6.0)
    for method in METHODS:
        traj = hybrid.simulate(model, 6.0, method=method)
        times = np.array([jp.t for jp in traj.jumps])
        assert len(times) == len(exact), (method, times, exact)
        # Closed form through asin: a few ulps of omega t, over omega.
        assert np.max(np.abs(times - exact), initial=0.0) < 1e-11 * max(1.0, 6.0 * omega) / omega, method


@pytest.mark.parametrize("method", METHODS)
def test_only_the_steps_holding_a_jump_are_looked_at(method):
    """The per-step check proves every other step crossing-free, including the first step
    after each impact, which starts on the invariant's and the guard's boundary and moves
    away from it (its relations are parabolas in t): one flagged step per jump, the fewest
    there can be, and no refinement.  A flagged step whose moving relations each cross once
    (the ball falling through the floor, also over the top of its bounce first) is located without
    a scan: every one of the ball's.  With a uniform cushion over the whole step the ball took two
    scans per bounce."""
    ball = bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0))

    def looked_at(traj):
        stats = traj.stats
        assert stats["scans"] == stats["scanned_steps"], stats
        return stats["scanned_steps"] + stats["direct_steps"]

    traj = hybrid.simulate(ball, 100.0, method=method, rtol=1e-9, atol=1e-12, max_jumps=40)
    np.testing.assert_allclose([jp.t for jp in traj.jumps], bouncing_ball.impact_times(ball, 40), rtol=0, atol=1e-7)
    assert looked_at(traj) == traj.stats["direct_steps"] == 40, traj.stats
    # default tolerances: the Zeno monitor ends the run after the resolvable impacts
    traj = hybrid.simulate(ball, 100.0, method=method)
    assert len(traj.jumps) >= 15 and traj.termination == "zeno"
    assert looked_at(traj) == len(traj.jumps), traj.stats
    therm = thermostat.build()
    traj = hybrid.simulate(therm, 1000.0, method=method)
    assert looked_at(traj) == len(traj.jumps) == 247, traj.stats


def _direct(start, end):
    """``direct`` of the whole per-step test (hybrid.crossing.step_flagged) on a step from t = 0
    to t = 1 of a mode whose one relation is the guard ``x <= 0``, given (value, rate, curvature)
    of x at both ends."""
    model = automaton(["x"], [Mode("m", {"x": "1"})], [Transition("m", "m", "x <= 0", {"x": "1"})], x=1.0)
    flagged = compiled(model).step_flagged("m")
    tols = [64 * EPS, 1e-9, 1e-12]

    def reduced(t, value, rate, curve):  # [g; r; c; s; truth], the truth with its tolerance
        tol = tols[0] * (abs(value) + abs(rate) * abs(t))
        return [value, rate, curve, abs(value), float(value <= tol)]

    prev = [0.0, *tols, *reduced(0.0, *start)]
    out = np.asarray(flagged(prev, reduced(1.0, *end), [1.0, end[0]])).ravel()
    assert out[0] == 1.0  # the guard may hold: the step is looked at
    return bool(out[1])


def _parabola(value, rate, curve, s):
    return (value + rate * s + 0.5 * curve * s * s, rate + curve * s, curve)


@pytest.mark.parametrize("start, curve", [
    ((0.1, 1.0), -3.0),      # over the top in the first half, down through 0 in the second (s = 0.75)
    ((0.02, 0.2), -4.0),     # over the top and down through 0, both in the first half (s = 0.16)
    ((-0.9, 3.0), -3.0),     # up through 0 in the first half (s = 0.37), over the top in the second
    ((0.3, -1.35), 2.0),     # down through 0 (s = 0.28), back up in the second half, staying below
    ((0.5, -1.0), 0.1),      # down through 0, nearly straight: the whole step's test
])
def test_a_step_with_one_crossing_is_located_without_a_scan(start, curve):
    """A relation whose ends are those of one parabola, on either side of the boundary, crosses
    it once, wherever the top of the parabola is: hybrid.crossing's ``once`` (the ball's flight
    over the top of a bounce and through the floor, in one step).  Before, only a parabola
    moving towards the boundary at both ends was, and the ball scanned 31 of its 40 steps."""
    value, rate = start
    assert _direct(_parabola(value, rate, curve, 0.0), _parabola(value, rate, curve, 1.0))


@pytest.mark.parametrize("start, curve, mismatch", [
    ((0.1, 1.0), -3.0, -0.3),  # a shallow crossing (rate -0.5 in the middle) against a cushion of 0.15
    ((0.02, 0.2), -4.0, 0.2),  # the top (0.025) within the cushion of the boundary
    ((0.3, -1.35), 2.0, 0.2),  # the bottom (-0.16) with the end's parabola coming back within the cushion
    ((0.3, -1.35), 2.0, -0.2),
    ((0.336, 0.5), -5.0, 0.2),  # through 0 just before the middle (s = 0.48), within the cushion there
])
def test_a_step_that_may_cross_more_than_once_is_scanned(start, curve, mismatch):
    """The same steps with the end's curvature off by ``mismatch`` (still one parabola to 10 %):
    the cushion, half the mismatch, grows with it, and where the relation could stay near its
    boundary within it (a shallow crossing, a top or a bottom near the boundary) and so cross
    it again, the step is scanned."""
    value, rate = start
    end = _parabola(value, rate, curve, 1.0)
    assert not _direct(_parabola(value, rate, curve, 0.0), (end[0], end[1], curve + mismatch))


def _first_root(function, t_final: float) -> float:
    """The first zero of a closed form on [0, t_final], bracketed on a grid of 1e5 points."""
    from scipy.optimize import brentq

    ts = np.linspace(0.0, t_final, 100_001)
    values = function(ts)
    k = int(np.flatnonzero(np.diff(np.sign(values)))[0])
    return brentq(function, ts[k], ts[k + 1], xtol=1e-15)


@pytest.mark.parametrize("start, hill", [
    ((0.05, 2.0), (0.5, 0.15)),   # thrown up: over the top and into the hill's side, within one step
    ((0.5, -0.3), (0.3, 0.2)),    # falling: into the hill, before the floor, within one step
])
@pytest.mark.parametrize("method, backend, options", [
    ("RK45", "vm", {}), ("RK45", "compiled", {}), ("RK45", "vm", {"first_step": 1.0}),
    ("LSODA", "vm", {"first_step": 1.0}), ("LSODA", "vm", {"rtol": 1e-3, "atol": 1e-6}),
    ("DOP853", "vm", {"max_step": 1.0, "first_step": 0.5}), ("Radau", "vm", {"max_step": 1.0, "first_step": 0.5}),
])
def test_a_bump_the_flow_does_not_see_is_not_stepped_over(start, hill, method, backend, options):
    """A ball moving right over ground with a narrow hill (a Gaussian of x): the solver's steps
    know nothing of the hill and cover it, the top of the flight and the landing behind it.  At
    the step's ends the hill is ~1e-6 high, so the ends' data are those of the ball's parabola
    through the floor; located on the whole step, the ball passed through the hill to the
    floor behind it.  Only relations affine in time and the states are located without a scan
    (hybrid.crossing, ``once``); this one is scanned, and the ball hits the hill's side at the
    closed form's first root.  Found by a review of the half-step test: it broke the thrown
    case, and the falling case was broken before it."""
    (z0, v0), (height, centre) = start, hill
    ground = f"{height}*exp(-((x - {centre})/0.03)**2)"
    model = automaton(["z", "v", "x"], [Mode("fly", {"z": "v", "v": "-9.81", "x": "1"}),
                                        Mode("stop", {"z": "0", "v": "0", "x": "0"})],
                      [Transition("fly", "stop", f"z <= {ground}", label="hit")], z=z0, v=v0, x=0.0)
    exact = _first_root(lambda t: z0 + v0 * t - 4.905 * t * t - height * np.exp(-((t - centre) / 0.03) ** 2), 1.0)
    traj = hybrid.simulate(model, 1.0, method=method, backend=backend, **options)
    if start == (0.05, 2.0) and options.get("rtol") == 1e-3:
        # A known limit (docs/semantics.md): LSODA's step at rtol 1e-3 is so long that the hill
        # falls between the scan's points.  Pinned both ways: max_step finds it, and should the
        # unbounded run find it too, this test fails, to be moved to the cases above.
        bounded = hybrid.simulate(model, 1.0, method=method, backend=backend, max_step=0.1, **options)
        assert bounded.jumps[0].t == pytest.approx(exact, abs=1e-8)
        assert traj.jumps[0].t != pytest.approx(exact, abs=1e-8), "the known limit no longer holds"
        pytest.xfail("the hill is stepped over by LSODA at rtol 1e-3 (max_step=0.1 finds it)")
    assert traj.jumps[0].t == pytest.approx(exact, abs=1e-8), (traj.jumps[0].t, exact, traj.stats)
    assert traj.stats["direct_steps"] == 0, traj.stats


@pytest.mark.parametrize("ground, face", [
    ("heights[floor(x/0.1)]", 0.1),                     # a block in a terrain table, indexed by the cell
    ("(0.5 if 0.14 <= x and x <= 0.34 else 0.0)", 0.14),  # a wall written with an if
    ("0.25*(1 + sign(x - 0.14))", 0.14),                # a step written with sign
])
def test_a_wall_of_zero_slope_is_not_stepped_over(ground, face):
    """Floors, signs and ifs between constants have a derivative of 0 wherever it exists,
    so the relation ``z <= wall(x)`` looks affine to its Hessian's structure; located on the
    whole step, the ball thrown over the wall went through it to the floor behind it (found by
    a review of the affine test).  Relations with a non-smooth operation are scanned
    (hybrid.crossing.affine): the ball hits the wall's face."""
    model = automaton(["z", "v", "x"], [Mode("fly", {"z": "v", "v": "-9.81", "x": "1"}),
                                        Mode("stop", {"z": "0", "v": "0", "x": "0"})],
                      [Transition("fly", "stop", f"z <= {ground}", label="hit")],
                      params={"heights": (0.0, 0.5, 0.5) + (0.0,) * 9}, z=0.05, v=2.0, x=0.0)
    assert compiled(model).condition_sets["fly"].kinds.affine.nonzeros() == [0.0]
    traj = hybrid.simulate(model, 1.0, method="RK45")
    assert traj.jumps[0].t == pytest.approx(face, abs=1e-12) and traj.stats["direct_steps"] == 0, traj.stats


def _over_the_hill():
    """A ball thrown into a 1.2 m hill (a Gaussian of x) and out of it within one solver step,
    above the floor at both of the step's ends: the guard holds from 0.2796 s on."""
    model = automaton(["z", "v", "x"], [Mode("fly", {"z": "v", "v": "-9.81", "x": "1"}),
                                        Mode("stop", {"z": "0", "v": "0", "x": "0"})],
                      [Transition("fly", "stop", "z <= 1.2*exp(-((x - 0.3)/0.03)**2)", label="hit")],
                      z=0.3, v=3.0, x=0.0)
    exact = _first_root(lambda t: 0.3 + 3.0 * t - 4.905 * t * t - 1.2 * np.exp(-((t - 0.3) / 0.03) ** 2), 1.0)
    return model, exact


def test_a_hill_within_one_step_is_found_with_a_bounded_step():
    """What the per-step check can clear (the test below), max_step finds."""
    model, exact = _over_the_hill()
    assert hybrid.simulate(model, 1.0, method="RK45", max_step=0.1).jumps[0].t == pytest.approx(exact, abs=1e-9)


@pytest.mark.xfail(strict=True, reason="a known limit (docs/semantics.md, what a step can hide): the step "
                   "over the hill ends above the floor at both ends, its ends' data are the ball's parabola, "
                   "and the per-step check clears it; the ball hits the floor at 0.699 s")
def test_a_hill_within_one_step():
    model, exact = _over_the_hill()
    assert hybrid.simulate(model, 1.0, method="RK45").jumps[0].t == pytest.approx(exact, abs=1e-9)


def _turning_back():
    """x' = P'(t), P = (1/2 - t)(1 - 100 t^3 (1 - t)^3) expanded: at t = 0 and t = 1 the value,
    rate and curvature of a line, yet three crossings of 0 in between; DOP853 (order 8) integrates
    the degree-7 path exactly in one step at loose tolerances (found by a review)."""
    model = automaton(["x"], [Mode("a", {"x": "-1 - 150*t**2 + 1000*t**3 - 2250*t**4 + 2100*t**5 - 700*t**6"}),
                              Mode("b", {"x": "0"})], [Transition("a", "b", "x <= 0", label="hit")], x=0.5)
    exact = _first_root(lambda t: (0.5 - t) * (1 - 100 * t ** 3 * (1 - t) ** 3), 1.0)
    return model, exact, dict(method="DOP853", first_step=1.0, rtol=1e-3, atol=0.05)


def test_a_state_turning_back_within_a_step_is_found_with_a_bounded_step():
    """What the direct location of an affine relation can miss (the test below), max_step finds."""
    model, exact, options = _turning_back()
    assert hybrid.simulate(model, 1.2, max_step=0.1, **options).jumps[0].t == pytest.approx(exact, abs=1e-9)


@pytest.mark.xfail(strict=True, reason="a known limit (docs/semantics.md, what a step can hide): an affine "
                   "relation is located on a step from its ends' data, as solve_ivp's events are from a sign "
                   "change, and this one long step is located at the third crossing, 0.6859, not the first")
def test_a_state_turning_back_within_one_long_step():
    model, exact, options = _turning_back()
    assert hybrid.simulate(model, 1.2, **options).jumps[0].t == pytest.approx(exact, abs=1e-9)


def test_affine_relations_are_told_from_the_others():
    """hybrid.crossing.affine on the kinds of relation a model writes: affine in time and the
    continuous states (parameters and discrete states are constants of the flow, inputs enter as
    value + slope (t - start)) and nothing non-smooth in them."""
    from hybrid import crossing

    z = ca.SX.sym("z", 6)
    t, x, v, p, k = z[0], z[1], z[2], z[3], z[4]
    moving = z[:3]
    cases = {"x": x, "x - p": x - p, "p*x + 2*v - t": p * x + 2 * v - t, "k*x": k * x,
             "x*v": x * v, "exp(x)": ca.exp(x), "t*t": t * t, "fabs(x)": ca.fabs(x), "fmin(x, v)": ca.fmin(x, v),
             "floor(x)": ca.floor(x), "x >= p": x >= p, "if_else(x > 0, 1, 0)": ca.if_else(x > 0, 1.0, 0.0),
             "sign(p)*x": ca.sign(p) * x}
    found = dict(zip(cases, crossing.affine(ca.vertcat(*cases.values()), z, moving)))
    assert found == {name: name in ("x", "x - p", "p*x + 2*v - t", "k*x") for name in cases}


@pytest.mark.parametrize("method", METHODS)
def test_a_polynomial_guard_crossing_three_times_in_a_step_fires_at_the_first(method):
    """x' = 1 with one step over the whole run (first_step = 1): the guard, a polynomial of
    degree 7 in x, crosses 0 at 0.1175, 0.3014 and 0.8035, and its ends look like one parabola
    crossing once; it fires at the first root (review of the half-step test: it fired at the
    last)."""
    text = "0.2 + 0.5*x - 4*x**2 + 1000*x**3*(1-x)**3*(x-0.3)"
    model = automaton(["x"], [Mode("a", {"x": "1"}), Mode("b", {"x": "0"})],
                      [Transition("a", "b", f"{text} <= 0", label="hit")], x=0.0)
    exact = _first_root(lambda x: 0.2 + 0.5 * x - 4 * x ** 2 + 1000 * x ** 3 * (1 - x) ** 3 * (x - 0.3), 1.0)
    for backend in ["vm", "compiled"] if method == "RK45" else ["vm"]:
        traj = hybrid.simulate(model, 1.0, method=method, first_step=1.0, backend=backend)
        assert traj.jumps[0].t == pytest.approx(exact, abs=1e-9), (backend, traj.jumps[0].t, exact)


@pytest.mark.parametrize("method", METHODS)
def test_the_two_tiers_of_the_step_check_decide_alike(method, monkeypatch):
    """Modes of many relations check each step with the cheap Taylor half first and the whole
    test only where it flags (hybrid.crossing.split); the whole test can only clear steps
    the cheap one flags, so both builds give the same runs, jump for jump."""
    from hybrid import crossing

    amplitude, omega, phase, level = 1.3, 17.0, 0.4, 0.2
    oscillating = automaton(["x"], [Mode("m", {"x": "1"})],
                            [Transition("m", "m", f"{amplitude}*sin({omega}*x + {phase}) >= {level}", {"k": "k + 1"})],
                            discrete=["k"], x=0.0, k=0)
    models = [(bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0)), 100.0),
              (thermostat.build(), 300.0), (oscillating, 6.0)]
    runs = {}
    for threshold in (0, 10_000):  # every mode in two tiers; every mode at once
        monkeypatch.setattr(crossing, "SPLIT_RELATIONS", threshold)
        runs[threshold] = [hybrid.simulate(model, t_final, method=method, max_jumps=60) for model, t_final in models]
    for two, one in zip(runs[0], runs[10_000]):
        assert [jp.t for jp in two.jumps] == [jp.t for jp in one.jumps]
        assert two.stats["scanned_steps"] == one.stats["scanned_steps"]
        assert two.stats["direct_steps"] == one.stats["direct_steps"]
    assert len(runs[0][2].jumps) == len(_upward_crossings(amplitude, omega, phase, level, 6.0))


# ------------------------------------------------------------- 6. Zeno after t_final
@pytest.mark.parametrize("method", ["RK45", "DOP853", "LSODA"])
def test_no_zeno_cut_for_an_accumulation_point_after_t_final(method):
    ball = bouncing_ball.build(e=0.8, height=1.0)
    zeno = bouncing_ball.zeno_time(ball)
    exact = bouncing_ball.impact_times(ball, 400)
    for before in (1e-2, 1e-3, 3e-4):
        t_final = zeno - before
        traj = hybrid.simulate(ball, t_final, method=method, rtol=1e-10, atol=1e-12)
        assert traj.termination == "t_final", traj.message
        assert len(traj.jumps) == sum(1 for t in exact if t <= t_final)


def test_zeno_horizon_follows_the_solver_tolerances():
    from hybrid.zeno import resolution_horizon

    assert resolution_horizon(1e-8, 1e-10) == pytest.approx(1e-4)
    assert resolution_horizon(1e-12, 1e-14) == pytest.approx(1e-6)
    ball = bouncing_ball.build(e=0.8, height=1.0)
    loose = hybrid.simulate(ball, 100.0, method="RK45", rtol=1e-6, atol=1e-8)
    tight = hybrid.simulate(ball, 100.0, method="RK45", rtol=1e-12, atol=1e-14)
    assert loose.termination == tight.termination == "zeno"
    assert len(tight.jumps) > len(loose.jumps) + 10  # tighter tolerances resolve more impacts


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_zeno_time_is_extrapolated_not_the_last_jump(method):
    for e, height in [(0.8, 1.0), (0.5, 2.0), (0.9, 0.3)]:
        ball = bouncing_ball.build(e=e, height=height)
        traj = hybrid.simulate(ball, 100.0, method=method, rtol=1e-10, atol=1e-12)
        assert traj.termination == "zeno"
        exact = bouncing_ball.zeno_time(ball)
        # measured 3e-14 .. 2e-12; the last impact is ~1e-5 before the accumulation point
        assert abs(traj.zeno_time - exact) < 1e-9
        assert exact - traj.jumps[-1].t > 1e-7


# ------------------------------------------------------------- 7. located times at every scale
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scale", [1e-12, 7e-5, 1.0, 3e6])
def test_located_times_are_within_ulps_of_the_crossing_at_every_scale(method, scale):
    crossing = 0.7 * scale
    for guard, fraction in ((f"u >= {crossing!r}", 0.5), (f"t >= {crossing!r}", 0.7), (f"u >= {crossing!r}", 0.35)):
        model = automaton(["u"], [Mode("m", {"u": "1"}), Mode("e", {})], [Transition("m", "e", guard)], u=0.0)
        # a first step ending on, or just before, the crossing
        traj = hybrid.simulate(model, scale, method=method, first_step=fraction * scale)
        assert len(traj.jumps) == 1
        jump = traj.jumps[0]
        if guard.startswith("u"):
            # The stepper's own u is off u = t by its rounding (5 ulps for LSODA on scipy 1.17 at
            # 7e-5): the located time is within 4 ulps of where the *solver's* solution crosses,
            # which is the exact crossing moved by that error; the pre-jump state is on the guard.
            assert ulps(jump.pre["u"], crossing) <= 4, (guard, jump.pre)
            assert ulps(jump.t, crossing) <= 4 + ulps(jump.pre["u"], jump.t), (guard, jump.t, jump.pre)
        else:
            assert ulps(jump.t, crossing) <= 4, (guard, jump.t)


def test_event_tolerance_is_relative():
    # An absolute tolerance of 1e-9 would make u >= 1e-12 hold at u = 0.
    model = automaton(["u"], [Mode("m", {"u": "1"}), Mode("e", {})], [Transition("m", "e", "u >= 1e-12")], u=0.0)
    traj = hybrid.simulate(model, 1e-11)
    assert traj.jumps[0].t == pytest.approx(1e-12, rel=1e-14)


# ------------------------------------------------------------- 8. crawling and budgets
def test_a_crawling_solver_ends_with_a_simulation_error():
    pole = automaton(["y"], [Mode("m", {"y": "tan(y + 1)"})], y=0.0)
    with pytest.raises(SimulationError, match="crawls|no progress|solver failed") as info:
        hybrid.simulate(pole, 2.0, method="RK45", rtol=1e-6)
    assert info.value.t == pytest.approx(0.1726, abs=1e-3) and info.value.mode == "m"
    singular = automaton(["x"], [Mode("m", {"x": "x + pi - 1e300/x"})], x=1.0)
    for method in ("RK45", "LSODA"):
        with pytest.raises(SimulationError):
            hybrid.simulate(singular, 2.0, method=method)


def test_step_and_time_budgets():
    decay = automaton(["x"], [Mode("m", {"x": "-x"})], x=1.0)
    with pytest.raises(SimulationError, match="max_steps = 5") as info:
        hybrid.simulate(decay, 100.0, method="RK45", max_steps=5, rtol=1e-12)
    assert len(info.value.trajectory.t) == 6
    with pytest.raises(SimulationError, match="time_limit"):
        hybrid.simulate(decay, 1e3, method="RK23", rtol=1e-13, atol=1e-15, time_limit=0.05)
    assert hybrid.simulate(decay, 1.0, max_steps=10_000, time_limit=60.0).termination == "t_final"


# ------------------------------------------------------------- backward integration
@pytest.mark.parametrize("method", METHODS)
def test_backward_integration_of_a_decay(method):
    decay = automaton(["x"], [Mode("m", {"x": "-x"})], x=1.0)
    traj = hybrid.simulate(decay, (1.0, 0.0), method=method, rtol=1e-10, atol=1e-12, t_eval=[0.75, 0.5, 0.25, 0.0])
    assert traj.t[0] == 1.0 and traj.t[-1] == 0.0 and np.all(np.diff(traj.t) < 0)
    np.testing.assert_allclose(traj.x[:, 0], np.exp(1.0 - traj.t), rtol=1e-8)


@pytest.mark.parametrize("method", METHODS)
def test_backward_run_retraces_the_forward_run(method):
    # The elastic ball with a guard symmetric in v is reversible: forward to T, then back.
    ball = automaton(["x", "v"], [Mode("fly", {"x": "v", "v": "-9.81"}, invariant="x >= 0")],
                     [Transition("fly", "fly", "x <= 0", {"v": "-v"}, label="bounce")], x=1.0, v=0.0)
    forward = hybrid.simulate(ball, 3.0, method=method, rtol=1e-11, atol=1e-13)
    back = hybrid.simulate(ball, (3.0, 0.0), x0=forward.final_state, method=method, rtol=1e-11, atol=1e-13,
                           dense_output=True)
    assert back.termination == "t_final" and len(back.jumps) == len(forward.jumps) == 3
    np.testing.assert_allclose([jp.t for jp in back.jumps][::-1], [jp.t for jp in forward.jumps], atol=1e-8)
    assert back.final_state["x"] == pytest.approx(1.0, abs=1e-7) and back.final_state["v"] == pytest.approx(0.0, abs=1e-6)
    # the dense output of a backward run is read in real time
    t1 = math.sqrt(2 / 9.81)
    assert back.at(0.5 * t1, j=len(back.jumps))["x"] == pytest.approx(1 - 0.5 * 9.81 * (0.5 * t1) ** 2, abs=1e-7)


def test_backward_time_guard_fires_at_its_first_instant_in_the_direction_of_integration():
    model = automaton(["x"], [Mode("a", {"x": "1"}), Mode("b", {"x": "-1"})],
                      [Transition("a", "b", "t <= 1.25", label="switch")], x=0.0)
    traj = hybrid.simulate(model, (2.0, 0.0), method="RK45")
    assert [jp.t for jp in traj.jumps] == [pytest.approx(1.25, abs=1e-14)]
    # x' = 1 backward from 2 to 1.25 (x = -0.75), then x' = -1 back to 0 (x = 0.5)
    assert traj.final_state["x"] == pytest.approx(0.5, abs=1e-10)


# ------------------------------------------------------------- record-only events
@pytest.mark.parametrize("method", METHODS)
def test_events_on_a_harmonic_oscillator(method):
    # x = cos t, v = -sin t: x falls through 0 at pi/2 + 2 pi k, v rises through 0 at pi + 2 pi k
    osc = automaton(["x", "v"], [Mode("m", {"x": "v", "v": "-x"},
                                      events=[Event("x", direction=-1, name="down"), Event("v", direction=1)])],
                    x=1.0, v=0.0)
    traj = hybrid.simulate(osc, 20.0, method=method, rtol=1e-10, atol=1e-12)
    down = [ev.t for ev in traj.events if ev.name == "down"]
    up = [ev.t for ev in traj.events if ev.name == "v"]
    np.testing.assert_allclose(down, [math.pi / 2 + 2 * math.pi * k for k in range(3)], atol=1e-8)
    np.testing.assert_allclose(up, [math.pi + 2 * math.pi * k for k in range(3)], atol=1e-8)
    assert all(ev.direction == -1 for ev in traj.events if ev.name == "down")
    assert all(abs(ev.state["x"]) < 1e-8 for ev in traj.events if ev.name == "down")
    assert traj.termination == "t_final" and not traj.jumps


@pytest.mark.parametrize("method", METHODS)
def test_terminal_event_after_n_crossings(method):
    osc = automaton(["x", "v"], [Mode("m", {"x": "v", "v": "-x"})], x=1.0, v=0.0,
                    events=[Event("x", terminal=3, name="zero")])
    traj = hybrid.simulate(osc, 20.0, method=method, rtol=1e-10, atol=1e-12)
    assert traj.termination == "event" and traj.status == 0 and traj.success
    assert [ev.direction for ev in traj.events] == [-1, 1, -1]
    assert traj.t[-1] == pytest.approx(5 * math.pi / 2, abs=1e-8)


def test_events_and_jumps_together_and_per_mode():
    # The ball: record every apex (v falls through 0) in flight; events do not jump.
    ball = bouncing_ball.build(e=0.5, height=1.0)
    modes = [Mode(m.name, m.flow, m.invariant, events=[Event("v", direction=-1, name="apex")]) for m in ball.modes]
    with_events = Automaton(name="ball", states=ball.states, params=ball.params, modes=modes,
                            transitions=ball.transitions, initial=ball.initial)
    plain = hybrid.simulate(ball, 2.0, rtol=1e-10, atol=1e-12)
    traj = hybrid.simulate(with_events, 2.0, rtol=1e-10, atol=1e-12)
    assert [jp.t for jp in traj.jumps] == pytest.approx([jp.t for jp in plain.jumps], abs=1e-12)
    impacts = [jp.t for jp in traj.jumps]
    # apex halfway between impacts k and k+1; as under solve_ivp, v = 0 at t0 followed by
    # v < 0 is a crossing, recorded at t0
    expected = [0.0] + [(a + b) / 2 for a, b in zip(impacts, impacts[1:])]
    apexes = [ev.t for ev in traj.events]
    np.testing.assert_allclose(apexes[:len(expected)], expected, atol=1e-8)
    assert [ev.j for ev in traj.events[:4]] == [0, 1, 2, 3]


def test_events_round_trip_through_model_files(tmp_path):
    osc = automaton(["x", "v"], [Mode("m", {"x": "v", "v": "-x"}, events=[Event("x - 0.5", direction=1, terminal=2)])],
                    x=1.0, v=0.0, events=[Event("v", name="v zero")])
    for suffix in ("toml", "json"):
        path = tmp_path / f"osc.{suffix}"
        hybrid.dump(osc, path)
        assert hybrid.load(path) == osc
    with pytest.raises(ModelError, match="direction must be"):
        Event("x", direction=2)
    with pytest.raises(ModelError, match="terminal must be"):
        Event("x", terminal=-1)
    with pytest.raises(ModelError, match="event 'bad'"):
        automaton(["x"], [Mode("m", {"x": "1"}, events=[Event("y + 1", name="bad")])], x=0.0)
