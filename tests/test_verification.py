import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import strategies as st

import hybrid
from hybrid import Automaton, Mode, Transition
from models import bouncing_ball, sampled_data, thermostat
from verification import (always, check_invariant, check_lyapunov, check_structure, eventually, falsify,
                          lie_derivative, until)
from verification import strategies

REGION = {"x": (-2.0, 2.0), "y": (-2.0, 2.0)}


def linear(a, b, c, d, transitions=(), modes=None):
    return Automaton("linear", ["x", "y"], {}, modes or [Mode("m", {"x": f"{a}*x + {b}*y", "y": f"{c}*x + {d}*y"})],
                     list(transitions), {"mode": "m", "state": {"x": 1.0, "y": 0.0}})


def test_lie_derivative_includes_time_and_matches_hand_computation():
    model = Automaton("forced", ["x"], {"k": 2.0}, [Mode("m", {"x": "-k*x + sin(t)"})], [],
                      {"mode": "m", "state": {"x": 0.0}})
    view = hybrid.symbolic(model)
    rate = lie_derivative(model, "m", "x**2 + t")
    f = ca.Function("r", [view.t, view.x, view.parameters], [rate])
    for t, x in [(0.3, 1.2), (2.0, -0.7)]:
        assert float(f(t, x, 2.0)) == pytest.approx(2 * x * (-2 * x + math.sin(t)) + 1, rel=1e-12)


def test_stable_linear_system_not_falsified():
    report = check_lyapunov(linear(-1, 1, -1, -1), "x**2 + y**2", REGION, starts=8, samples=200)
    (flow,) = report.findings
    assert flow.outcome == "not falsified" and flow.worst < 0
    assert flow.effort["samples"] > 100 and flow.effort["starts"] == 8
    assert "not falsified" in str(report) and report.to_dict()["ok"] is True


def test_exponential_rate_condition():
    # V' = -4 V for x' = -2x: V' <= -alpha V holds for alpha <= 4 and fails above.
    model = Automaton("decay", ["x"], {}, [Mode("m", {"x": "-2*x"})], [], {"mode": "m", "state": {"x": 1.0}})
    assert check_lyapunov(model, "x**2", {"x": (-1, 1)}, alpha=3.9, starts=4, samples=100).ok
    bad = check_lyapunov(model, "x**2", {"x": (-1, 1)}, alpha=4.5, starts=4, samples=100)
    assert not bad.ok


def test_unstable_linear_system_falsified_with_a_real_counterexample():
    model = linear(0.5, 1, -1, -1)  # trace -0.5 but V = x^2 + y^2 grows along x
    report = check_lyapunov(model, "x**2 + y**2", REGION, starts=8, samples=200)
    (flow,) = report.falsified
    cx = flow.counterexample
    v_dot = 2 * cx["x"] * (0.5 * cx["x"] + cx["y"]) + 2 * cx["y"] * (-cx["x"] - cx["y"])
    assert v_dot >= 0
    assert math.hypot(cx["x"], cx["y"]) >= 1e-3


def test_resets_that_increase_V_falsify_the_jump_condition():
    model = linear(-1, 0, 0, -1, transitions=[Transition("m", "m", "x >= 1", {"x": "2*x"}, label="kick")])
    report = check_lyapunov(model, "x**2 + y**2", REGION, starts=6, samples=300)
    jump = next(f for f in report.findings if f.check == "jump")
    assert jump.outcome == "falsified"
    cx = jump.counterexample
    assert cx["x"] >= 1 - 1e-6 and (2 * cx["x"]) ** 2 > cx["x"] ** 2
    shrink = linear(-1, 0, 0, -1, transitions=[Transition("m", "m", "x >= 1", {"x": "0.5*x"})])
    assert check_lyapunov(shrink, "x**2 + y**2", REGION, starts=6, samples=300).ok


def test_invariance_of_the_limit_cycle_ellipse():
    def field(scaled):
        rot = ("(a/b)*y", "(b/a)*x") if scaled else ("y", "x")
        q = "(1 - x**2/a**2 - y**2/b**2)"
        return Automaton("cycle", ["x", "y"], {"a": 2.0, "b": 1.0},
                         [Mode("m", {"x": f"{rot[0]} + x*{q}", "y": f"-{rot[1]} + y*{q}"})], [],
                         {"mode": "m", "state": {"x": 2.0, "y": 0.0}})
    h = "x**2/a**2 + y**2/b**2 - 1"
    ok = check_invariant(field(True), "m", h, {"x": (-3, 3), "y": (-3, 3)}, starts=10)
    assert ok.findings[0].outcome == "not falsified" and ok.findings[0].worst < 1e-7
    bad = check_invariant(field(False), "m", h, {"x": (-3, 3), "y": (-3, 3)}, starts=10)
    (finding,) = bad.falsified
    cx = finding.counterexample
    assert cx["x"] ** 2 / 4 + cx["y"] ** 2 == pytest.approx(1.0, abs=1e-6)
    rate = 2 * cx["x"] / 4 * cx["y"] + 2 * cx["y"] * (-cx["x"])  # q = 0 on the ellipse
    assert abs(rate) > 1e-3


@pytest.mark.parametrize("model", [bouncing_ball.build(), thermostat.build(), sampled_data.build()],
                         ids=lambda m: m.name)
def test_shipped_models_pass_the_structural_checks(model):
    report = check_structure(model, samples=500)
    assert report.ok, str(report)


def test_structural_checks_catch_broken_models():
    broken = Automaton(
        "broken", ["x"], {},
        [Mode("start", {"x": "1"}), Mode("orphan", {}), Mode("sink", {"x": "1"}, invariant="x <= 5"),
         Mode("end", {}, terminal=True), Mode("loop", {"x": "0"})],
        [Transition("start", "sink", "x >= 1", label="a"), Transition("start", "loop", "x >= 0.5", label="b"),
         Transition("start", "end", "x >= 0.7", label="c", priority=1),
         Transition("loop", "loop", "x <= 10", {"x": "x + 1"}, label="tick")],
        {"mode": "start", "state": {"x": 0.0}})
    report = check_structure(broken, samples=500)
    found = {(f.check, f.outcome) for f in report.findings}
    assert ("reachability", "falsified") in found  # orphan
    assert ("dead ends", "falsified") in found     # sink: its invariant ends the flow, no way out
    dead = next(f for f in report.findings if f.check == "dead ends")
    assert "sink" in dead.detail and "flow forever" in dead.detail and "orphan" in dead.detail.split("forever")[1]
    assert ("termination", "falsified") in found   # from sink and loop, no terminal mode
    overlap = next(f for f in report.falsified if f.check == "overlap")
    assert "'a'" in overlap.subject and "'b'" in overlap.subject and overlap.counterexample["x"] >= 1 - 1e-9
    zeno = next(f for f in report.falsified if f.check == "zeno")
    assert "tick" in zeno.subject and zeno.counterexample["x"] <= 9


def test_two_transition_zeno_cycle_is_found():
    ping = Automaton("ping", ["x"], {}, [Mode("a", {"x": "1"}), Mode("b", {"x": "1"})],
                     [Transition("a", "b", "x >= 0"), Transition("b", "a", "x >= 0")],
                     {"mode": "a", "state": {"x": -1.0}})
    report = check_structure(ping, samples=200)
    assert any(f.check == "zeno" for f in report.falsified)


def test_falsify_shrinks_a_counterexample_and_keeps_its_trajectory():
    # "the ball never bounces above 0.3 m" over drop heights: shrinks to the smallest failing height.
    def apex_after_first_bounce(height):
        traj = hybrid.simulate(bouncing_ball.build(e=0.8, height=height), 3.0)
        return max(traj.state("x")[traj.j == 1], default=0.0)

    result = falsify(lambda h: apex_after_first_bounce(h) <= 0.3, st.floats(0.1, 2.0), max_examples=100,
                     trajectory_of=lambda h: hybrid.simulate(bouncing_ball.build(height=h), 3.0))
    assert result.falsified and result.trajectory is not None
    # A real counterexample (apex = e^2 h > 0.3), shrunk by Hypothesis to a simple value.
    assert apex_after_first_bounce(result.counterexample) > 0.3 and result.counterexample > 0.3 / 0.64
    held = falsify(lambda h: apex_after_first_bounce(h) <= h, st.floats(0.1, 2.0), max_examples=30)
    assert not held.falsified and held.examples == 30


def test_monitors_give_signed_robustness():
    traj = hybrid.simulate(thermostat.build(), 50.0, dense_output=True, rtol=1e-10)
    low = always(lambda s: s.state("x") - 18.0)(traj)
    assert abs(low.value) < 1e-6  # touches 18 at every switch on
    assert always(lambda s: s.state("x") - 17.0)(traj).value == pytest.approx(1.0, abs=1e-6)
    assert not always(lambda s: s.state("x") - 19.0)(traj).satisfied
    hot = eventually(lambda s: s.state("x") - 21.9)(traj)
    assert hot.value == pytest.approx(0.1, abs=1e-6)
    # Mode-aware: heating until the first switch; robustness is positive.
    heat_until_idle = until(lambda s: np.where(s.mode == "heating", 1.0, -1.0),
                            lambda s: np.where(s.mode == "idle", 1.0, -1.0))(traj)
    assert heat_until_idle.satisfied
    assert heat_until_idle.time == pytest.approx(traj.jumps[0].t, abs=1e-9)
    never = until(lambda s: np.where(s.mode == "idle", 1.0, -1.0), lambda s: s.state("x") - 25.0)(traj)
    assert not never.satisfied


def test_strategies_cover_the_region():
    from hypothesis import find

    m = thermostat.build()
    state = find(strategies.states(m, {"x": (10.0, 30.0)}), lambda s: s["x"] > 29.0)
    assert 29.0 < state["x"] <= 30.0
    p = find(strategies.params(m, {"a": (0.05, 0.5)}), lambda p: p["a"] > 0.4)
    assert p["low"] == 18.0 and 0.4 < p["a"] <= 0.5
    with pytest.raises(hybrid.ModelError, match="unknown"):
        strategies.states(m, {"q": (0, 1)})
