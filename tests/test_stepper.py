"""The compiled path, ``simulate(..., backend="compiled")`` (hybrid.stepper, hybrid/csrc/stepper.c;
issue 16): scipy's RK45 rules stepped in C, the same decisions as the scipy path.

The conformance suite (tests/conformance/) runs every scenario on it too (its ``compiled``
method); here: its steps against scipy's RK45 (the same method, so the same steps to rounding),
closed forms, the options and budgets of the scipy path, failures, and the fallback.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import hybrid
from hybrid import native
from hybrid.errors import SimulationError
from models import bouncing_ball, thermostat

# (tests/conftest.py makes the fallback's warning an error: a run that fell back to scipy would pass
# every comparison here)
pytestmark = pytest.mark.cc


def decay(rate: float = 1.0) -> hybrid.Automaton:
    return hybrid.Automaton("decay", ["x"], {"k": rate}, [hybrid.Mode("m", {"x": "-k*x"})], [],
                            {"mode": "m", "state": {"x": 1.0}})


def times(traj) -> list[float]:
    return [jp.t for jp in traj.jumps]


def test_the_steps_are_scipys_rk45_steps():
    """Same method, same rules: the same steps (count and times, to rounding) as scipy's RK45
    on x' = -x, and the samples on the closed form exp(-t) to the tolerance."""
    model = decay()
    scipy_run = hybrid.simulate(model, 10.0, method="RK45", rtol=1e-8, atol=1e-10)
    compiled = hybrid.simulate(model, 10.0, backend="compiled", rtol=1e-8, atol=1e-10)
    assert len(compiled.t) == len(scipy_run.t) > 20
    assert np.allclose(compiled.t, scipy_run.t, rtol=1e-12, atol=0)
    assert compiled.stats["steps"] == scipy_run.stats["steps"] and compiled.stats["nfev"] == scipy_run.stats["nfev"]
    assert np.max(np.abs(compiled.x[:, 0] - np.exp(-compiled.t))) < 1e-8
    # first_step and max_step are honoured as scipy honours them
    capped = hybrid.simulate(model, 1.0, backend="compiled", first_step=1e-3, max_step=0.01)
    reference = hybrid.simulate(model, 1.0, method="RK45", first_step=1e-3, max_step=0.01)
    assert np.diff(capped.t).max() <= 0.01 + 1e-15 and capped.t[1] == pytest.approx(1e-3, rel=1e-12)
    assert np.allclose(capped.t, reference.t, rtol=1e-12, atol=0)


def test_rejected_steps_follow_scipys_rules():
    """Van der Pol (mu = 3): the stepper rejects steps (more flow evaluations than six per
    accepted step) and grows the next one by at most 1 after a rejection, as scipy's RK45."""
    oscillator = hybrid.Automaton("vdp", ["x", "y"], {"mu": 3.0}, [hybrid.Mode("m", {"x": "y",
                                                                                  "y": "mu*(1 - x**2)*y - x"})],
                                  [], {"mode": "m", "state": {"x": 2.0, "y": 0.0}})
    reference = hybrid.simulate(oscillator, 20.0, method="RK45", rtol=1e-6, atol=1e-9)
    compiled = hybrid.simulate(oscillator, 20.0, backend="compiled", rtol=1e-6, atol=1e-9)
    assert reference.stats["nfev"] > 6 * reference.stats["steps"] + 2 + 60, "the problem rejects steps"
    assert compiled.stats["steps"] == reference.stats["steps"] and compiled.stats["nfev"] == reference.stats["nfev"]
    assert np.allclose(compiled.t, reference.t, rtol=1e-9, atol=0)


def test_a_steep_front_shrinks_steps_as_scipy_does():
    """x' = 1000 tanh(1000 (t - 1)): the front at t = 1 rejects steps by the largest factor
    (MIN_FACTOR); the same steps as scipy's RK45, and x on its closed form log(cosh(...))."""
    front = hybrid.Automaton("front", ["x"], {}, [hybrid.Mode("m", {"x": "1000*tanh(1000*(t - 1))"})], [],
                             {"mode": "m", "state": {"x": 0.0}})
    reference = hybrid.simulate(front, 2.0, method="RK45", rtol=1e-8, atol=1e-8)
    compiled = hybrid.simulate(front, 2.0, backend="compiled", rtol=1e-8, atol=1e-8)
    assert compiled.stats["nfev"] == reference.stats["nfev"] and np.allclose(compiled.t, reference.t, rtol=1e-9, atol=0)
    # log(cosh(a)) = |a| + log1p(exp(-2 |a|)) - log 2, without overflow
    def log_cosh(a):
        return np.abs(a) + np.log1p(np.exp(-2 * np.abs(a))) - math.log(2.0)

    exact = log_cosh(1000 * (compiled.t - 1)) - log_cosh(-1000.0)
    # the conformance suite's allowance for the global error, 100 (rtol |x| + atol) with |x| <= 1000
    assert np.max(np.abs(compiled.x[:, 0] - exact)) < 100 * (1e-8 * 1000 + 1e-8)
    assert np.max(np.abs(compiled.x - reference.x)) < 1e-9


def test_bouncing_ball_and_thermostat_on_their_closed_forms():
    ball = bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0))
    traj = hybrid.simulate(ball, 100.0, backend="compiled", rtol=1e-10, atol=1e-12, max_jumps=40)
    exact = bouncing_ball.impact_times(ball, 40)
    assert len(traj.jumps) == 40 and np.max(np.abs(np.array(times(traj)) - exact)) < 1e-9
    model = thermostat.build()
    traj = hybrid.simulate(model, 300.0, backend="compiled", rtol=1e-10, atol=1e-12)
    exact = thermostat.switch_times(model, len(traj.jumps))
    assert len(traj.jumps) > 60 and np.max(np.abs(np.array(times(traj)) - exact)) < 1e-7
    reference = hybrid.simulate(model, 300.0, method="RK45", rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(np.array(times(traj)) - times(reference))) < 1e-9
    # the same decisions: as many steps, flagged steps located directly and scanned steps
    for key in ("steps", "nfev", "direct_steps", "scanned_steps", "scans"):
        assert traj.stats[key] == reference.stats[key], key
    ball_reference = hybrid.simulate(ball, 100.0, method="RK45", rtol=1e-10, atol=1e-12, max_jumps=40)
    ball_compiled = hybrid.simulate(ball, 100.0, backend="compiled", rtol=1e-10, atol=1e-12, max_jumps=40)
    for key in ("steps", "nfev", "direct_steps", "scanned_steps", "scans"):
        assert ball_compiled.stats[key] == ball_reference.stats[key], key


def test_method_default_and_refusal():
    from hybrid.run import default_method

    # without a method the compiled stepper is RK45's, with one it must be RK45
    default, explicit = (hybrid.simulate(decay(), 1.0, backend="compiled", **options) for options in ({}, {"method": "RK45"}))
    assert default.termination == "t_final" and default.t.tolist() == explicit.t.tolist()
    assert (default_method("compiled"), default_method("vm"), default_method("c")) == ("RK45", "LSODA", "LSODA")
    with pytest.raises(hybrid.ModelError, match="backend='compiled' steps with Dormand-Prince.*LSODA"):
        hybrid.simulate(decay(), 1.0, backend="compiled", method="LSODA")
    with pytest.raises(hybrid.ModelError, match="backend must be"):
        hybrid.simulate(decay(), 1.0, backend="fortran")


def test_dense_output_and_t_eval_on_the_closed_form():
    model = decay(0.7)
    traj = hybrid.simulate(model, 5.0, backend="compiled", dense_output=True, rtol=1e-10, atol=1e-12)
    probe = np.linspace(0.0, 5.0, 333)
    values = np.array([traj.at(float(t))["x"] for t in probe])
    assert np.max(np.abs(values - np.exp(-0.7 * probe))) < 1e-9
    t, _, _, x = traj.resample(0.01)
    assert len(t) > 400 and np.max(np.abs(x[:, 0] - np.exp(-0.7 * t))) < 1e-9
    t_eval = np.linspace(0.0, 5.0, 41)
    sampled = hybrid.simulate(model, 5.0, backend="compiled", t_eval=t_eval, rtol=1e-10, atol=1e-12)
    assert np.array_equal(sampled.t, t_eval)
    assert np.max(np.abs(sampled.x[:, 0] - np.exp(-0.7 * t_eval))) < 1e-9


def test_more_steps_than_the_buffer_holds_and_the_progress_bar():
    """More steps than one call into C returns (stepper.CAPACITY): the samples continue seamlessly."""
    from hybrid import stepper

    traj = hybrid.simulate(decay(), 10.0, backend="compiled", max_step=10.0 / (2.5 * stepper.CAPACITY),
                           progress=True)
    assert len(traj.t) > 2 * stepper.CAPACITY
    assert np.all(np.diff(traj.t) > 0) and traj.t[-1] == 10.0
    assert np.max(np.abs(traj.x[:, 0] - np.exp(-traj.t))) < 1e-7


def test_held_back_transition_and_events_are_kept_across_steps():
    """A self-loop whose guard stays true for a while after it is taken (held back, then
    released when seen false: the C loop's part) and a record-only event on every crossing."""
    sawtooth = hybrid.Automaton(
        "saw", ["x", "y"], {}, [hybrid.Mode("m", {"x": "1", "y": "cos(t)"})],
        [hybrid.Transition("m", "m", "x >= 1", reset={"x": "0"})], {"mode": "m", "state": {"x": 0.0, "y": 0.0}},
        events=[hybrid.Event("y - 0.5", name="half"), hybrid.Event("y + 0.5", name="rising", direction=1)])
    reference = hybrid.simulate(sawtooth, 20.0, method="RK45", rtol=1e-10, atol=1e-12)
    traj = hybrid.simulate(sawtooth, 20.0, backend="compiled", rtol=1e-10, atol=1e-12)
    assert np.allclose(times(traj), np.arange(1.0, 20.5, 1.0)[:len(traj.jumps)], atol=1e-9) and len(traj.jumps) == 20
    assert np.max(np.abs(np.array(times(traj)) - times(reference))) < 1e-9
    # y = sin(t): 0.5 at asin(0.5) + 2 pi k and pi - asin(0.5) + 2 pi k; rising through -0.5 at
    # -asin(0.5) + 2 pi k (k >= 1), the falling crossings not recorded (and, on the compiled path,
    # not returned to Python: the signs are kept in C)
    crossings = [ev.t for ev in traj.events if ev.name == "half"]
    expected = [math.asin(0.5) + 2 * math.pi * k for k in range(4)] + [math.pi - math.asin(0.5) + 2 * math.pi * k
                                                                        for k in range(3)]
    assert len(crossings) == len(expected) and np.allclose(sorted(crossings), sorted(expected), atol=1e-8)
    rising = [ev.t for ev in traj.events if ev.name == "rising"]
    assert np.allclose(rising, [2 * math.pi * k - math.asin(0.5) for k in (1, 2, 3)], atol=1e-8)
    assert [ev.name for ev in traj.events] == [ev.name for ev in reference.events]
    assert np.allclose([ev.t for ev in traj.events], [ev.t for ev in reference.events], atol=1e-9)


def test_a_purely_discrete_automaton_and_inputs():
    clock = hybrid.Automaton("ticks", [], {}, [hybrid.Mode("a", {}), hybrid.Mode("b", {})],
                             [hybrid.Transition("a", "b", "t >= 1.5 * (n + 1)", reset={"n": "n + 1"}),
                              hybrid.Transition("b", "a", "t >= 1.5 * n + 0.75")],
                             {"mode": "a", "state": {"n": 0}}, discrete=["n"])
    traj = hybrid.simulate(clock, 5.0, backend="compiled")
    assert times(traj) == pytest.approx([1.5, 2.25, 3.0, 3.75, 4.5], abs=1e-12)
    assert traj.final_state["n"] == 3
    driven = hybrid.Automaton("driven", ["x"], {}, [hybrid.Mode("m", {"x": "u"})],
                              [hybrid.Transition("m", "m", "x >= 1", reset={"x": "0"})],
                              {"mode": "m", "state": {"x": 0.0}}, inputs={"u": (0.0, 2.0)})
    signal = hybrid.Signal([0.0, 1.0, 2.5], [0.5, 2.0, 1.0])
    traj = hybrid.simulate(driven, 3.9, backend="compiled", inputs={"u": signal}, rtol=1e-10, atol=1e-12)
    # x = 0.5 t: 0.5 at t = 1; then 2 per second: 1 at 1.25, and from 0 again at 1.75 and 2.25; 0.5 at the
    # step to 1 per second at 2.5, so 1 at 3.0
    assert times(traj) == pytest.approx([1.25, 1.75, 2.25, 3.0], abs=1e-9)


def test_an_event_whose_sign_an_input_step_flips_after_starting_on_zero():
    """g = x - u starts at 0 (any sign counts: an event at 0, rising), is positive over the steps
    the C loop takes alone, and the input's step at t = 1 flips it: an event at 1, falling."""
    model = hybrid.Automaton("flip", ["x"], {}, [hybrid.Mode("m", {"x": "1"})], [],
                             {"mode": "m", "state": {"x": 0.0}}, inputs={"u": (0.0, 2.0)},
                             events=[hybrid.Event("x - u", name="flip")])
    signal = hybrid.Signal([0.0, 1.0], [0.0, 2.0])
    for options in ({"method": "RK45"}, {"backend": "compiled"}):
        traj = hybrid.simulate(model, 1.5, inputs={"u": signal}, max_step=0.05, **options)
        assert [(ev.name, ev.t, ev.direction) for ev in traj.events] == [("flip", 0.0, 1), ("flip", 1.0, -1)], options


def test_a_crossing_on_an_input_break_is_decided_on_the_new_piece_as_on_scipy():
    """Found by a review: h' = u with u ramping 0 -> 2 over [0, 1] (first-order hold) reaches
    h = 1 exactly at the break t = 1.  The compiled path's dense output of the flagged step was
    the C loop's sum, a last bit off scipy's K.T @ P, and put the crossing one float before the
    break (a jump on the old piece, then 12 more steps); now the same jumps and steps."""
    tank = hybrid.Automaton("tank", ["h"], {}, [hybrid.Mode("fill", {"h": "u"})],
                            [hybrid.Transition("fill", "fill", "h >= 1", reset={"h": "0"}, label="empty")],
                            {"mode": "fill", "state": {"h": 0.0}}, inputs={"u": (0.0, 2.0)})
    for values, second in (([0.0, 2.0, 0.0], 2.0), ([0.0, 2.0, 1.0], 3.0 - math.sqrt(2.0))):
        options = {"rtol": 1e-10, "atol": 1e-12, "inputs": {"u": hybrid.Signal([0.0, 1.0, 2.0], values, hold="linear")}}
        reference = hybrid.simulate(tank, 2.0, method="RK45", **options)
        traj = hybrid.simulate(tank, 2.0, backend="compiled", **options)
        assert times(traj) == times(reference) and traj.stats["steps"] == reference.stats["steps"]
        assert times(traj)[0] == 1.0 and times(traj)[1] == pytest.approx(second, abs=1e-9)


def test_a_tolerance_below_100_eps_is_raised_as_scipy_raises_it():
    """Found by a review: rtol = 0 went to the C stepper as 0, where scipy raises it to 100 eps
    with a warning; the steps differed silently."""
    with pytest.warns(UserWarning, match="rtol.* is too small"):
        compiled = hybrid.simulate(decay(), 5.0, backend="compiled", rtol=0.0, atol=1e-12)
    with pytest.warns(UserWarning, match="rtol.* is too small"):
        reference = hybrid.simulate(decay(), 5.0, method="RK45", rtol=0.0, atol=1e-12)
    assert compiled.stats["steps"] == reference.stats["steps"] and np.allclose(compiled.t, reference.t, rtol=1e-12,
                                                                                  atol=0)


def test_budgets_and_failures_name_the_problem():
    with pytest.raises(SimulationError, match="max_steps = 5 solver steps"):
        hybrid.simulate(decay(), 10.0, backend="compiled", max_steps=5, max_step=0.1)
    blowup = hybrid.Automaton("blowup", ["x"], {}, [hybrid.Mode("m", {"x": "x**2"})], [],
                              {"mode": "m", "state": {"x": 1.0}})
    # scipy's RK45 fails there with the same message (its step would be below the spacing of floats)
    with pytest.raises(SimulationError, match="solver failed in mode 'm': Required step size is less than") as info:
        hybrid.simulate(blowup, 2.0, backend="compiled")
    assert info.value.t < 1.0 + 1e-6 and info.value.trajectory is not None
    stiff = hybrid.Automaton("stiff", ["x"], {}, [hybrid.Mode("m", {"x": "-1e10*(x - cos(t))"})], [],
                             {"mode": "m", "state": {"x": 1.0}})
    for options in ({"method": "RK45"}, {"backend": "compiled"}):
        with pytest.raises(SimulationError, match="solver crawls in mode 'm': 1000 steps in a row .* stiff for"):
            hybrid.simulate(stiff, 1.0, **options)
    root = hybrid.Automaton("root", ["x"], {}, [hybrid.Mode("m", {"x": "-sqrt(x)"})],
                            [hybrid.Transition("m", "m", "x <= -1")], {"mode": "m", "state": {"x": 1.0}})
    with pytest.raises(SimulationError, match="solver failed in mode 'm': Required step size is less than"):
        hybrid.simulate(root, 5.0, backend="compiled")


def test_navigation_takes_the_same_jumps_as_the_scipy_path():
    from models.navigation import model as navigation, scenario as scenarios

    model = navigation.build(scenarios.random_scenario(3, 3))
    reference = hybrid.simulate(model, 200.0, method="RK45", max_jumps=10**5)
    traj = hybrid.simulate(model, 200.0, backend="compiled", max_jumps=10**5)
    assert [jp.label for jp in traj.jumps] == [jp.label for jp in reference.jumps] and len(traj.jumps) > 10
    # the default rtol = 1e-8: the step sizes differ by rounding, the jump times by the tolerance
    assert np.max(np.abs(np.array(times(traj)) - times(reference))) < 1e-6
    assert traj.final_mode == reference.final_mode


def test_without_a_compiler_the_run_falls_back_to_scipys_rk45(tmp_path, monkeypatch):
    from hybrid import stepper

    monkeypatch.setenv("HYBRID_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(stepper, "_LIBRARY", None)
    native._FAILED.clear()
    model = hybrid.Automaton("fallback_stepper", ["x"], {"k": 0.25}, [hybrid.Mode("m", {"x": "-k*x"})],
                             [hybrid.Transition("m", "m", "x <= 0.5", reset={"x": "1"})],
                             {"mode": "m", "state": {"x": 1.0}})
    with pytest.warns(RuntimeWarning, match="backend='compiled' is not available .*no C compiler.*RK45"):
        traj = hybrid.simulate(model, 10.0, backend="compiled")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reference = hybrid.simulate(model, 10.0, method="RK45")
    assert times(traj) == times(reference) and len(traj.jumps) == 3
