import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hybrid
from models.navigation import Obstacle, Scenario, build, random_scenario, run
from models.navigation.geometry import ellipse_distance, limit_cycle_track
from models.navigation.model import ADAPT_LABELS, APPROACH, ATTRACTION, REACHED


def events(traj):
    """(index of the sample before, index after) of each adaptation event's jump chain."""
    chains, k = [], 0
    jumps = traj.jumps
    while k < len(jumps):
        if jumps[k].label in ADAPT_LABELS or jumps[k].target == REACHED:
            k += 1
            continue
        end = k
        while end + 1 < len(jumps) and jumps[end + 1].t == jumps[k].t and jumps[end + 1].label in ADAPT_LABELS:
            end += 1
        before = int(np.nonzero(traj.j == jumps[k].j)[0][-1])
        after = int(np.nonzero(traj.j == jumps[end].j + 1)[0][0])
        chains.append((before, after, jumps[k]))
        k = end + 1
    return chains


def test_empty_environment_heading_error_decays_exponentially():
    scenario = Scenario(start=(1.0, 1.0, 0.0))
    result = run(scenario, rtol=1e-10, atol=1e-12)
    assert result.outcome == "reached" and result.switches == 0
    traj = result.trajectory
    theta_e = traj.output("theta_e")
    flowing = traj.mode == ATTRACTION
    t = traj.t[flowing]
    expected = (math.pi / 4) * np.exp(-scenario.params.K_p * t)
    assert np.max(np.abs(theta_e[flowing] - expected)) < 1e-7
    # Straight-line distance from (1, 1) to the target circle bounds the path from below.
    assert result.path_length >= math.hypot(18, 18) - scenario.params.R_T - 1e-6


def one_obstacle(offset: float) -> Scenario:
    # A circle near the middle of the line from (1, 1) to (19, 19), shifted across it by offset;
    # the robot goes round on its own side: clockwise when the obstacle lies to its right.
    return Scenario(start=(1.0, 1.0, math.pi / 4),
                    obstacles=(Obstacle(10.0 + offset, 10.0 - offset, 1.0, 1.0),))


@pytest.mark.parametrize("offset, direction", [(0.3, 1.0), (-0.3, -1.0)])
def test_one_obstacle_avoided_in_both_directions(offset, direction):
    result = run(one_obstacle(offset))
    assert result.outcome == "reached" and result.min_clearance >= 0
    first = next(jp for jp in result.trajectory.jumps if jp.target == APPROACH and jp.label not in ADAPT_LABELS)
    assert first.post["dir"] == direction


def test_mirrored_scene_gives_mirrored_trajectory():
    scene = one_obstacle(0.3)
    mirror = scene.mirrored()
    assert mirror.obstacles[0].h == pytest.approx(9.7) and mirror.obstacles[0].k == pytest.approx(10.3)
    a, b = run(scene, rtol=1e-10, atol=1e-12), run(mirror, rtol=1e-10, atol=1e-12)
    ja = [jp for jp in a.trajectory.jumps if jp.label not in ADAPT_LABELS]
    jb = [jp for jp in b.trajectory.jumps if jp.label not in ADAPT_LABELS]
    assert [jp.label for jp in ja] == [jp.label for jp in jb]
    assert np.allclose([jp.t for jp in ja], [jp.t for jp in jb], atol=1e-6)
    for p, q in zip(ja, jb):
        # Reflection in the line y = x swaps the coordinates.
        assert p.pre["x"] == pytest.approx(q.pre["y"], abs=1e-6) and p.pre["y"] == pytest.approx(q.pre["x"], abs=1e-6)
    assert [jp.post["dir"] for jp in ja if jp.target == APPROACH] == [-jp.post["dir"] for jp in jb if jp.target == APPROACH]
    assert a.I_w == pytest.approx(b.I_w, rel=1e-6)


def test_adaptive_function_makes_controls_continuous():
    scenario = random_scenario(10, seed=2)
    with_af, without = run(scenario), run(scenario, adaptive=False)
    for result, continuous in ((with_af, True), (without, False)):
        traj = result.trajectory
        v, w = traj.output("v"), traj.output("w")
        # A chain at t = 0 applies the first control rather than changing one: nothing to smooth.
        jumps = [(abs(v[after] - v[before]), abs(w[after] - w[before])) for before, after, jp in events(traj)
                 if jp.t > 0]
        assert len(jumps) >= 3
        if continuous:
            assert max(max(dv, dw) for dv, dw in jumps) < 1e-6
        else:
            assert max(dw for _, dw in jumps) > 1e-2
    # Eq. (3): the first amplitude is the applied control before minus the new nominal control.
    traj = with_af.trajectory
    before, after, first = next(chain for chain in events(traj) if chain[2].t > 0)
    adapt_v = next(jp for jp in traj.jumps if jp.label == "adapt v" and jp.t == first.t)
    assert adapt_v.post["A_v"] == pytest.approx(traj.output("v")[before] - traj.output("v_nom")[after], abs=1e-12)
    adapt_w = next(jp for jp in traj.jumps if jp.label == "adapt w" and jp.t == first.t)
    assert adapt_w.post["A_w"] == pytest.approx(traj.output("w")[before] - traj.output("w_nom")[after], abs=1e-12)


def test_adaptive_function_reaches_eps_after_T_when_far():
    # Leave avoidance far from every obstacle: under attraction T = T_max, so G = eps at t0 + T_max.
    scenario = one_obstacle(0.3)
    result = run(scenario, rtol=1e-10, atol=1e-12)
    traj = result.trajectory
    leave = next(jp for jp in traj.jumps if jp.label == "no constrained obstacle")
    state = traj.at(leave.t + scenario.params.T_max)
    assert state["sig"] == pytest.approx(1.0, abs=1e-8)
    out = hybrid.evaluate(build(scenario), ATTRACTION, state, t=leave.t + scenario.params.T_max)
    for u in ("v", "w"):
        amplitude = state[f"A_{u}"]
        assert abs(amplitude) > math.e * scenario.params.eps  # a real switch, not a tiny one
        assert abs(out[f"G_{u}"]) == pytest.approx(scenario.params.eps, rel=1e-6)


def test_safety_mode_cuts_the_adaptive_function_near_an_obstacle():
    scenario = Scenario(obstacles=(Obstacle(10.0, 10.0, 1.0, 1.0),))
    p = scenario.params
    model = build(scenario)
    # Start avoiding, 0.05 m inside D_OE - p*Margin (D_OE = 1.7 for this circle), with an amplitude.
    d = 1.0 + p.R_R + p.margin - p.p * p.margin - 0.05
    start = {"x": 10.0 - d, "y": 10.0, "th": 0.0, "A_v": 0.2, "A_w": 0.5, "i": 0, "dir": 1}
    out = hybrid.evaluate(model, APPROACH, start)
    assert out["T"] == p.eps and out["DOE"] == pytest.approx(1.7)
    traj = hybrid.simulate(model, 0.02, x0=start, mode=APPROACH, dense_output=True, rtol=1e-10, atol=1e-12)
    later = traj.at(0.01)
    g = hybrid.evaluate(model, APPROACH, later, t=0.01)
    assert abs(g["G_v"]) < 1e-12 and abs(g["G_w"]) < 1e-12
    # Outside D_OE the same amplitude decays over T_max instead.
    far = dict(start, x=10.0 - 1.8)
    assert hybrid.evaluate(model, APPROACH, far)["T"] == p.T_max


def test_theta_d_rate_matches_finite_differences():
    scenario = random_scenario(10, seed=4)
    model = build(scenario)
    traj = run(scenario, rtol=1e-11, atol=1e-12).trajectory
    h = 1e-5
    checked = 0
    for k in range(5, len(traj.t) - 5, 7):
        t, j, mode = traj.t[k], traj.j[k], str(traj.mode[k])
        seg = [s for s in traj._segments if s.j == j and s.t_start + 2 * h < t < s.t_end - 2 * h]
        if mode == REACHED or not seg:
            continue
        plus, minus = (hybrid.evaluate(model, mode, traj.at(t + s * h, j), t=t + s * h)["theta_d"] for s in (1, -1))
        fd = math.remainder(plus - minus, 2 * math.pi) / (2 * h)
        exact = hybrid.evaluate(model, mode, traj.at(t, j), t=t)["dtheta_d"]
        assert fd == pytest.approx(exact, rel=1e-4, abs=1e-5)
        checked += 1
    assert checked > 20


def test_v_and_w_rates_match_finite_differences():
    scenario = random_scenario(3, seed=5)
    model = build(scenario)
    traj = run(scenario, rtol=1e-11, atol=1e-12).trajectory
    h = 1e-5
    for k in range(5, len(traj.t) - 5, 11):
        t, j, mode = traj.t[k], traj.j[k], str(traj.mode[k])
        if mode == REACHED or not [s for s in traj._segments if s.j == j and s.t_start + 2 * h < t < s.t_end - 2 * h]:
            continue
        plus, minus = (hybrid.evaluate(model, mode, traj.at(t + s * h, j), t=t + s * h) for s in (1, -1))
        exact = hybrid.evaluate(model, mode, traj.at(t, j), t=t)
        for u in ("v", "w"):
            assert (plus[u] - minus[u]) / (2 * h) == pytest.approx(exact[f"d{u}"], rel=1e-4, abs=1e-5)


def test_scaled_field_keeps_the_ellipse_and_printed_does_not():
    o = Obstacle(0.0, 0.0, 2.0, 1.0)
    for field, keeps in (("scaled", True), ("printed", False)):
        track = limit_cycle_track(o, 2.0, 1.0, True, (2.0, 0.0), field=field, duration=20.0)
        Q = track[:, 0] ** 2 / 4.0 + track[:, 1] ** 2
        if keeps:
            assert np.max(np.abs(Q - 1.0)) < 1e-6
        else:
            assert np.max(np.abs(Q - 1.0)) > 0.1
            late = track[len(track) // 2:]
            assert 1.5 < np.max(np.abs(late[:, 0])) < 1.7  # the printed orbit cuts inside, max |x| ~ 1.59


def test_point_to_ellipse_distance_matches_brute_force():
    rng = np.random.default_rng(1)
    u, v = rng.uniform(-4, 4, 300), rng.uniform(-3, 3, 300)
    u[:3] = 0.0
    v[3:6] = 0.0
    a, b = 2.0, 0.7
    d = ellipse_distance(u, v, a, b)
    phi = np.linspace(0, 2 * np.pi, 200001)
    brute = np.array([np.min(np.hypot(a * np.cos(phi) - x, b * np.sin(phi) - y)) for x, y in zip(u, v)])
    assert np.max(np.abs(np.abs(d) - brute)) < 1e-7
    assert np.array_equal(d < 0, (u / a) ** 2 + (v / b) ** 2 < 1)


def test_model_file_round_trip_gives_the_same_trajectory(tmp_path):
    scenario = random_scenario(10, seed=2)
    model = build(scenario)
    hybrid.dump(model, tmp_path / "nav.toml")
    back = hybrid.load(tmp_path / "nav.toml")
    assert back == model
    a = hybrid.simulate(model, 30.0, rtol=1e-8)
    b = hybrid.simulate(back, 30.0, rtol=1e-8)
    assert len(a.jumps) == len(b.jumps) > 5
    assert np.max(np.abs(np.array([jp.t for jp in a.jumps]) - [jp.t for jp in b.jumps])) <= 1e-9


def test_mode_graph_is_fig1_whatever_the_number_of_obstacles():
    small, large = build(random_scenario(1, seed=0)), build(random_scenario(30, seed=0))
    for model in (small, large):
        g = model.graph()
        assert set(g.nodes) == {ATTRACTION, APPROACH, "avoid_repulsive", REACHED}
        assert g.number_of_edges() == small.graph().number_of_edges()


@st.composite
def scenes(draw, max_obstacles=3):
    n = draw(st.integers(0, max_obstacles))
    obstacles = []
    for _ in range(n):
        A = draw(st.floats(0.4, 1.2))
        obstacles.append(Obstacle(draw(st.floats(4, 16)), draw(st.floats(4, 16)), A,
                                  draw(st.floats(0.2, 1.0)) * A, draw(st.floats(0, math.pi))))
    return Scenario(obstacles=tuple(obstacles))


@settings(max_examples=15)
@given(scenes())
def test_every_run_ends_with_a_termination_reason(scenario):
    result = run(scenario, t_final=120.0)
    assert result.termination in ("t_final", "terminal", "zeno", "blocked", "max_jumps", "error")
    assert result.outcome in ("reached", "collided", "timeout", "stuck")
    assert result.I_v >= 0 and result.I_w >= 0
    assert (not result.reached) or result.termination == "terminal"


def test_recorded_shrunk_collision_is_real():
    # python -m models.navigation.figures --search-collision: Hypothesis found and shrank this scene,
    # where the robot collides although the safety mode is on (docs/navigation.md).
    import json
    from pathlib import Path

    from models.navigation.scenario import bodies_overlap

    record = json.loads((Path(__file__).parent.parent / "models/navigation/collision_scene.json").read_text())
    scenario = Scenario.from_dict(record["scenario"])
    assert len(scenario.obstacles) == 2 and not bodies_overlap(*scenario.obstacles)
    result = run(scenario)
    assert result.collided and result.min_clearance == pytest.approx(record["min_clearance"], abs=1e-6)


@pytest.mark.slow
def test_hypothesis_finds_and_shrinks_a_collision_with_the_safety_mode_on():
    from hypothesis import HealthCheck, find
    from hypothesis import settings as hsettings

    from models.navigation.strategies import scenes_near_the_line

    import json
    from pathlib import Path

    import hypothesis

    record = json.loads((Path(__file__).parent.parent / "models/navigation/collision_scene.json").read_text())
    found = find(scenes_near_the_line(), lambda s: run(s, t_final=150.0).collided,
                 settings=hsettings(max_examples=2000, deadline=None, database=None, derandomize=True,
                                    suppress_health_check=list(HealthCheck)))
    print("shrunk colliding scene:", found)
    assert run(found).collided and len(found.obstacles) <= 2
    # The documented search reproduces the recorded scene (the search is derandomized; its
    # sequence of examples belongs to the Hypothesis version recorded with it).
    if hypothesis.__version__ == record["hypothesis"]:
        assert found == Scenario.from_dict(record["scenario"])


def test_the_nearest_distance_is_the_minimum_over_every_obstacle_exactly():
    """The pruned clearance (geometry.nearest_distance: exact distances only where an
    obstacle can be the nearest) equals the minimum of the exact distance to every obstacle,
    bit for bit, on random points and times, with moving obstacles."""
    from models.navigation.geometry import nearest_distance, obstacle_distance

    rng = np.random.default_rng(3)
    for seed in range(6):
        scenario = random_scenario(10, seed, moving=0.5 if seed % 2 else 0.0)
        x, y, t = rng.uniform(0, 20, 2000), rng.uniform(0, 20, 2000), rng.uniform(0, 80, 2000)
        brute = np.min([obstacle_distance(o, x, y, t) for o in scenario.obstacles], axis=0)
        assert np.array_equal(nearest_distance(scenario.obstacles, x, y, t), brute)


def test_the_safe_rules_watchdog_ends_a_chattering_run_as_stuck():
    """Without the adaptive function, seed 41 chatters between two obstacles (avoid one, pass
    it, switch to the other, and back) without moving: the paper's rules switch until the
    10,000-jump budget; the safe rules' watchdog ends it in the terminal mode "stuck" after
    200 switches within 0.5 m of the mark."""
    from models.navigation.model import STUCK
    from models.navigation.scenario import Params, rules_params

    scene = random_scenario(10, 41, params=rules_params("safe"))
    result = run(scene, adaptive=False)
    assert result.outcome == "stuck" and result.termination == "terminal"
    assert result.trajectory.final_mode == STUCK and 200 <= result.switches < 300
    assert not result.collided
    chatter = run(random_scenario(10, 41, params=Params(choice="ellipse")), adaptive=False)
    assert chatter.termination == "max_jumps"  # the same rules without the watchdog
