"""The paper's stability argument on the navigation automaton (docs/verification.md)."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import hybrid
from models.navigation import random_scenario, run
from models.navigation.lyapunov import V, inequality17_along, rate_gap
from models.navigation.model import APPROACH, ATTRACTION, DEPART, build
from verification import check_lyapunov, prove_lyapunov

SCENE = random_scenario(3, seed=4)
MODEL = build(SCENE)
VIEW = hybrid.symbolic(MODEL)
GAPS = {mode: ca.Function("gap", [VIEW.t, VIEW.x, VIEW.symbols["i"], VIEW.symbols["dir"], VIEW.parameters],
                          [rate_gap(SCENE, mode)]) for mode in (ATTRACTION, APPROACH, DEPART)}


@settings(max_examples=60)
@given(mode=st.sampled_from([ATTRACTION, APPROACH, DEPART]), x=st.floats(0, 20), y=st.floats(0, 20),
       th=st.floats(-math.pi, math.pi), sig=st.floats(0, 3), A_v=st.floats(-0.5, 0.5), A_w=st.floats(-3, 3),
       grow=st.floats(0, 1), i=st.integers(0, 2), direction=st.sampled_from([-1, 1]), t=st.floats(0, 60),
       Kp=st.floats(0.5, 10), Tmax=st.floats(1, 5))
def test_V_rate_from_the_flow_is_the_papers_formula(mode, x, y, th, sig, A_v, A_w, grow, i, direction, t, Kp, Tmax):
    # Away from the two singular points of the law: the target (d = 0) and the avoided centre (D_RO = 0).
    assume(math.hypot(x - SCENE.target[0], y - SCENE.target[1]) > 0.3)
    o = SCENE.obstacles[i]
    assume(math.hypot(x - o.h, y - o.k) > 0.1)
    state = dict(MODEL.initial["state"], x=x, y=y, th=th, sig=sig, A_v=A_v, A_w=A_w, grow=grow)
    xs = [state[s] for s in MODEL.states]
    p = VIEW.parameter_values.copy()
    names = [n for n in VIEW.symbols if n not in ("t",) and n not in MODEL.all_states]
    p[names.index("Kp")] = Kp
    p[names.index("Tmax")] = Tmax
    gap = float(GAPS[mode](t, xs, i, direction, p))
    scale = 1 + abs(float(hybrid.evaluate(MODEL, mode, dict(state, i=i, dir=direction), t=t,
                                          params={"Kp": Kp, "Tmax": Tmax})["theta_e"])) * (Kp + abs(A_w))
    assert abs(gap) <= 1e-9 * scale


def test_the_sampled_identity_check_has_the_power_to_see_a_wrong_formula():
    """The property above would fail on a wrong formula: with the adaptive term's sign
    flipped (V' = -K_p theta_e^2 + G theta_e) the same gap is far from 0 at sampled states,
    while the paper's is within 1e-9."""

    def gap_at(formula, state):
        expr = rate_gap(SCENE, ATTRACTION, formula=formula)
        free = ca.symvar(expr)  # evaluated by symbol name: no reliance on a shared symbol table
        values = {**MODEL.params, **state, "t": 0.0, "i": 0, "dir": 1}
        return float(ca.Function("gap", free, [expr])(*[values[str(s)] for s in free]))

    worst_wrong = worst_right = 0.0
    for k in range(10):
        state = dict(MODEL.initial["state"], x=1.0 + 1.6 * k, y=2.0 + 0.9 * k, th=-1.0 + 0.2 * k, A_w=0.3, sig=0.2)
        worst_wrong = max(worst_wrong, abs(gap_at("-Kp*theta_e**2 + G_w*theta_e", state)))
        worst_right = max(worst_right, abs(gap_at("-Kp*theta_e**2 - G_w*theta_e", state)))
    assert worst_right <= 1e-9 < 1e-2 < worst_wrong


def test_inequality_17_decides_where_V_decreases_proved_and_falsified():
    """On the stated regions where (17) holds with margin the model's own V' < 0 is proved
    (interval branch and bound); where (17) fails a counterexample is found and it is a
    state where K_p theta_e^2 + G theta_e <= 0, computed from the model's outputs."""
    from models.navigation.proofs import DECREASE_REGIONS, prove_decrease
    from verification import check_certificate

    reports = prove_decrease(SCENE, workers=2)
    for name, report in reports.items():
        assert report.proved, (name, str(report))
        assert check_certificate(MODEL, report.certificate).ok
        region = DECREASE_REGIONS[name]
        state = dict(MODEL.initial["state"], **{k: (a + b) / 2 for k, (a, b) in region.items()})
        out = hybrid.evaluate(MODEL, ATTRACTION, state)
        assert MODEL.params["Kp"] * abs(out["theta_e"]) - abs(out["G_w"]) >= 0.1
    failing = {"x": (2.0, 18.0), "y": (2.0, 18.0), "th": (-3.0, 3.0), "A_w": (-2.0, 2.0), "sig": (0.0, 1.0)}
    report = prove_lyapunov(MODEL, V, failing, modes=[ATTRACTION], jumps=False, max_boxes=2000)
    (finding,) = report.findings
    assert finding.outcome == "falsified"
    out = hybrid.evaluate(MODEL, ATTRACTION, dict(MODEL.initial["state"], **finding.counterexample))
    assert MODEL.params["Kp"] * out["theta_e"] ** 2 + out["G_w"] * out["theta_e"] <= 0


def test_the_scaled_field_keeps_its_ellipse_in_the_delta_sense_and_the_printed_one_does_not():
    from models.navigation.proofs import limit_cycle, prove_limit_cycle
    from verification import check_certificate

    scaled = limit_cycle("scaled")
    report = prove_limit_cycle(scaled, delta=0.05)
    assert report.proved and check_certificate(scaled, report.certificate).ok
    printed = prove_limit_cycle(limit_cycle("printed"), delta=0.05)
    level = printed.findings[0]
    assert level.outcome == "falsified"
    x, y = level.counterexample["x"], level.counterexample["y"]
    assert abs(x * x / 4 + y * y - 1) <= 0.05  # on the band, where |h'| > 3 delta


def test_V_decreasing_everywhere_is_falsified_where_the_paper_says():
    region = {"x": (2.0, 18.0), "y": (2.0, 18.0), "th": (-3.0, 3.0), "A_w": (-2.0, 2.0), "sig": (0.0, 1.0)}
    report = check_lyapunov(MODEL, V, region, modes=[ATTRACTION], jumps=False, starts=10, samples=300,
                            equilibrium={"x": 100.0})  # no equilibrium inside: exclude nothing
    (finding,) = report.falsified
    state = dict(MODEL.initial["state"], **finding.counterexample)
    out = hybrid.evaluate(MODEL, ATTRACTION, state)
    theta_e, G, Kp = out["theta_e"], out["G_w"], MODEL.params["Kp"]
    assert -Kp * theta_e ** 2 - G * theta_e >= -1e-9
    # The paper's caveat: |theta_e| < |G| / K_p with theta_e G < 0.
    assert abs(theta_e) <= abs(G) / Kp + 1e-9 and theta_e * G <= 1e-12
    # Without the adaptive function (G = 0) V' = -K_p theta_e^2 < 0 away from theta_e = 0.
    region0 = {"x": (2.0, 18.0), "y": (2.0, 18.0), "th": (-3.0, 3.0)}
    plain = check_lyapunov(build(SCENE, adaptive=False), V, region0, modes=[ATTRACTION], jumps=False,
                           starts=6, samples=200, equilibrium={"x": 100.0})
    assert plain.findings[0].worst <= 1e-9


def test_inequality_17_along_trajectories():
    results = [run(random_scenario(10, seed)) for seed in range(3)]
    stats = inequality17_along(results)
    assert 0.5 < stats["fraction_of_time_17_holds"] < 1.0
    assert stats["largest_V_increase_while_17_holds"] < 1e-9
    assert stats["largest_abs_theta_e_while_17_fails"] > 0


def test_V_can_jump_up_at_a_switch():
    traj = run(random_scenario(10, seed=2)).trajectory
    theta = traj.output("theta_e")
    ups = []
    for jp in traj.jumps:
        if jp.label in ("adapt v", "adapt w") or jp.target == "target_reached":
            continue
        before = int(np.nonzero(traj.j == jp.j)[0][-1])
        after = int(np.nonzero(traj.j == jp.j + 1)[0][0])
        ups.append(0.5 * theta[after] ** 2 - 0.5 * theta[before] ** 2)
    assert max(ups) > 1e-3  # theta_d jumps with the set-point: V is not continuous across switches


def test_structure_of_the_navigation_automaton():
    from verification import check_structure

    report = check_structure(build(random_scenario(3, seed=0)), samples=300)
    assert report.ok, str(report)
    assert {f.outcome for f in report.findings if f.check in ("reachability", "dead ends", "termination")} == {"proved"}


@pytest.mark.slow
def test_falsify_finds_and_shrinks_a_collision_without_the_safety_mode():
    from models.navigation.strategies import scenes_near_the_line
    from verification import falsify

    result = falsify(lambda s: not run(s, safety=False, t_final=150.0).collided, scenes_near_the_line(),
                     max_examples=1000, trajectory_of=lambda s: run(s, safety=False).trajectory)
    print(result)
    # A small scene (three obstacles after shrinking, docs/verification.md) that really collides.
    assert result.falsified and len(result.counterexample.obstacles) <= 3
    assert run(result.counterexample, safety=False).collided


def test_the_safe_rules_survive_a_collision_search_that_breaks_the_papers():
    """issue 12: verification.falsify over scenes near the line, pairs of bodies closer than the
    robot's diameter and random environments finds a collision with the paper's rules, not with
    the safe ones (a derandomized few here; 2,000 by hand: docs/scripts/falsify_safety.py),
    and the recorded shrunk two-obstacle collision does not happen under the safe rules."""
    import json
    from pathlib import Path

    from models.navigation.scenario import Scenario, rules_params
    from models.navigation.strategies import narrow_gaps, scenes_to_falsify
    from verification import falsify

    def never_collides(rules):
        choice = rules_params(rules).choice
        return lambda scene: not run(scene.with_params(choice=choice), t_final=150.0).collided

    paper = falsify(never_collides("paper"), narrow_gaps(), max_examples=200)
    assert paper.falsified and run(paper.counterexample).collided
    safe = falsify(never_collides("safe"), scenes_to_falsify(), max_examples=30)
    assert not safe.falsified and safe.examples == 30
    record = json.loads((Path(__file__).parent.parent / "models/navigation/collision_scene.json").read_text())
    scene = Scenario.from_dict(record["scenario"])
    assert run(scene).collided and not run(scene.with_params(choice="ellipse")).collided
