"""Navigation beyond the paper (issue 6): moving obstacles so far."""

import math

import numpy as np
import pytest

import hybrid
from models.navigation import Obstacle, Scenario, build, random_scenario, run
from models.navigation.geometry import obstacle_distance
from models.navigation.model import APPROACH

CROSSING = Obstacle(14.0, 6.0, 0.8, 0.5, 0.3, vx=-0.15, vy=0.15)


def test_a_moving_obstacle_crossing_the_path_is_avoided():
    # Without it the robot's straight path meets the moving obstacle's body...
    free = run(Scenario()).trajectory
    t, _, _, x = free.resample(0.02)
    path_clearance = obstacle_distance(CROSSING, x[:, 0], x[:, 1], t) - Scenario().params.R_R
    assert path_clearance.min() < 0
    # ...with it, the robot sees it coming (the centre is a function of t) and goes round.
    result = run(Scenario(obstacles=(CROSSING,)))
    assert result.outcome == "reached" and result.min_clearance >= 0
    assert any(jp.target == APPROACH for jp in result.trajectory.jumps)


def test_theta_d_rate_includes_the_obstacle_motion():
    scenario = Scenario(obstacles=(CROSSING,))
    model = build(scenario)
    traj = run(scenario, rtol=1e-11, atol=1e-12).trajectory
    h, checked = 1e-5, 0
    for k in range(3, len(traj.t) - 3, 5):
        t, j, mode = traj.t[k], traj.j[k], str(traj.mode[k])
        if mode != APPROACH or not [s for s in traj._segments if s.j == j and s.t_start + 2 * h < t < s.t_end - 2 * h]:
            continue
        plus, minus = (hybrid.evaluate(model, mode, traj.at(t + s * h, j), t=t + s * h)["theta_d"] for s in (1, -1))
        exact = hybrid.evaluate(model, mode, traj.at(t, j), t=t)["dtheta_d"]
        assert math.remainder(plus - minus, 2 * math.pi) / (2 * h) == pytest.approx(exact, rel=1e-4, abs=1e-5)
        checked += 1
    assert checked >= 5


def test_moving_share_keeps_the_static_layout():
    still, moving = random_scenario(10, 3), random_scenario(10, 3, moving=0.5)
    assert [(o.h, o.k, o.A, o.B) for o in still.obstacles] == [(o.h, o.k, o.A, o.B) for o in moving.obstacles]
    speeds = [math.hypot(o.vx, o.vy) for o in moving.obstacles if o.vx or o.vy]
    assert speeds and all(0.05 <= v <= 0.2 for v in speeds)


def _path_gap(a, b):
    ta, _, _, xa = a.trajectory.resample(0.05)
    tb, _, _, xb = b.trajectory.resample(0.05)
    grid = ta[ta <= min(ta[-1], tb[-1])]
    return max(np.hypot(np.interp(grid, ta, xa[:, 0]) - np.interp(grid, tb, xb[:, 0]),
                        np.interp(grid, ta, xa[:, 1]) - np.interp(grid, tb, xb[:, 1])))


def test_sampled_control_converges_to_the_continuous_model():
    scenario = random_scenario(10, seed=2)
    continuous = run(scenario)
    gaps, times = [], []
    for dt in (0.1, 0.05, 0.01):
        sampled = run(scenario, sample_time=dt)
        assert sampled.outcome == "reached" and sampled.switches == continuous.switches
        gaps.append(_path_gap(continuous, sampled))
        times.append(abs(sampled.time_to_target - continuous.time_to_target))
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 5e-3
    assert times[0] > times[1] > times[2] and times[2] < 5e-3


def test_sampled_controls_are_held_and_eq3_uses_the_held_control():
    dt = 0.1
    result = run(random_scenario(10, seed=2), sample_time=dt)
    traj = result.trajectory
    samples = [jp for jp in traj.jumps if jp.label == "sample"]
    assert np.allclose(np.diff([jp.t for jp in samples])[:20], dt, atol=1e-9)
    # Between two samples the applied controls do not change.
    v_hold = traj.state("v_hold")
    for before, after in zip(samples[:-1], samples[1:]):
        between = (traj.t > before.t) & (traj.t < after.t)
        if between.any():
            assert np.ptp(v_hold[between]) == 0.0
    # Eq. (3): the amplitude is the control held at the event (F_j(t0 - dt)) minus the new nominal one.
    event = next(jp for jp in traj.jumps if jp.label == "obstacle passed")
    assert event.post["v_pre"] == event.pre["v_hold"]


from models.navigation.planner import path_length, plan, segments_clear, visibility_graph  # noqa: E402


def _segments(scenario, waypoints):
    points = np.array([scenario.start[:2]] + list(waypoints))
    return points[:-1], points[1:]


def test_planned_path_is_collision_free():
    for seed in range(5):
        scenario = random_scenario(10, seed)
        waypoints = plan(scenario)
        assert waypoints[-1] == scenario.target
        a, b = _segments(scenario, waypoints)
        assert segments_clear(scenario, a, b).all()  # it does not even touch an influence ellipse
        # ...so the robot disc following it clears every body (by most of the margin; the
        # influence ellipse is not the exact offset curve of the body, so not by all of it).
        s = np.linspace(0, 1, 400)
        for p, q in zip(a, b):
            x, y = p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])
            for o in scenario.obstacles:
                assert np.min(obstacle_distance(o, x, y)) - scenario.params.R_R > 0.5 * scenario.params.margin


def test_planned_path_is_no_longer_than_brute_force_on_small_scenes():
    import networkx as nx

    for seed in range(4):
        scenario = random_scenario(2, seed)
        graph = visibility_graph(scenario, per_obstacle=6)
        start, target = tuple(map(float, scenario.start[:2])), tuple(map(float, scenario.target))
        brute = min(sum(graph[u][v]["weight"] for u, v in zip(p, p[1:]))
                    for p in nx.all_simple_paths(graph, start, target))
        assert path_length(scenario, plan(scenario, per_obstacle=6)) <= brute + 1e-9


def test_planned_mode_follows_the_waypoints_with_adaptation_events():
    scenario = random_scenario(10, seed=2)
    waypoints = plan(scenario)
    result = run(scenario, planned=True)
    assert result.outcome == "reached" and result.min_clearance > 0
    changes = [jp for jp in result.trajectory.jumps if jp.label == "next waypoint"]
    assert [jp.post["wp"] for jp in changes] == list(range(1, len(waypoints)))
    for jp in changes:  # each waypoint change triggers the parameter-adaptation chain
        after = [k for k in result.trajectory.jumps if k.t == jp.t and k.label in ("adapt v", "adapt w")]
        assert len(after) >= 2
    reactive = run(scenario)
    assert result.path_length < reactive.path_length and result.I_w < reactive.I_w


def test_avoidance_stays_active_for_what_the_plan_did_not_foresee():
    scenario = Scenario(obstacles=(Obstacle(10.0, 10.0, 1.0, 1.0),))
    blind = plan(Scenario())  # planned without the obstacle: straight to the target
    assert blind == [scenario.target]
    result = run(scenario, waypoints=blind)
    assert result.outcome == "reached" and result.min_clearance >= 0
    assert any(jp.target == APPROACH for jp in result.trajectory.jumps)


from models.navigation.perception import RangeSensor, fit_ellipse, run_perceived  # noqa: E402

TRUE = Obstacle(5.0, 6.0, 1.2, 0.4, 0.7)


def _scan_around(obstacle, sigma, seed=0, positions=8):
    sensor = RangeSensor(beams=72, max_range=3.0, sigma=sigma, seed=seed)
    xs, ys = [], []
    for a in np.linspace(0, 2 * math.pi, positions, endpoint=False):
        hx, hy, idx, _ = sensor.scan([obstacle], obstacle.h + 2.2 * math.cos(a), obstacle.k + 2.2 * math.sin(a), 0.0, 0.0)
        xs.extend(hx)
        ys.extend(hy)
    return np.array(xs), np.array(ys)


def test_ellipse_fit_recovers_a_known_ellipse_from_noiseless_hits():
    x, y = _scan_around(TRUE, sigma=0.0)
    assert len(x) > 30
    h, k, A, B, omega = fit_ellipse(x, y)
    assert max(abs(h - TRUE.h), abs(k - TRUE.k), abs(A - TRUE.A), abs(B - TRUE.B)) < 1e-6
    assert abs(math.remainder(omega - TRUE.omega, math.pi)) < 1e-6
    # One side only (an arc of the ellipse) is enough without noise.
    t = np.linspace(0.3, 2.5, 25)
    c, s = math.cos(TRUE.omega), math.sin(TRUE.omega)
    ax, ay = TRUE.A * np.cos(t), TRUE.B * np.sin(t)
    arc = fit_ellipse(TRUE.h + c * ax - s * ay, TRUE.k + s * ax + c * ay)
    assert max(abs(arc[0] - TRUE.h), abs(arc[2] - TRUE.A), abs(arc[3] - TRUE.B)) < 1e-6


def test_ellipse_fit_degrades_gracefully_with_noise():
    errors = []
    for sigma in (0.005, 0.02, 0.05):
        worst = 0.0
        for seed in range(5):
            fitted = fit_ellipse(*_scan_around(TRUE, sigma, seed))
            assert fitted is not None
            worst = max(worst, abs(fitted[0] - TRUE.h), abs(fitted[1] - TRUE.k), abs(fitted[2] - TRUE.A),
                        abs(fitted[3] - TRUE.B))
        errors.append(worst)
        assert worst < 4 * sigma + 1e-3  # of the order of the noise, never a blow-up
    assert errors[0] < errors[1] < errors[2]


def test_navigation_on_perceived_obstacles():
    scenario = random_scenario(10, seed=2)
    perceived = run_perceived(scenario, sensor=RangeSensor(seed=1))
    assert perceived.outcome == "reached" and perceived.min_clearance > 0
    # The clearance is measured against the true obstacles, and differs from the known-map run.
    known = run(scenario)
    assert perceived.min_clearance != known.min_clearance


def test_scenario_strategy_follows_the_generator_rules():
    from hypothesis import find

    from models.navigation.scenario import bodies_overlap, influence_contains
    from models.navigation.strategies import scenarios

    crowded = find(scenarios(n_obstacles=(3, 6)), lambda s: len(s.obstacles) >= 5)
    assert len(crowded.obstacles) == 5
    for k, o in enumerate(crowded.obstacles):
        assert 3.0 <= o.h <= 17.0 and 3.0 <= o.k <= 17.0 and 0.2 <= o.B <= o.A <= 1.2
        assert not influence_contains(o, crowded.params, *crowded.start[:2])
        assert not influence_contains(o, crowded.params, *crowded.target)
        assert not any(bodies_overlap(o, q) for q in crowded.obstacles[k + 1:])
