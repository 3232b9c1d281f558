"""The indicators behind the study's headline gains, and its summary, protected by closed
forms (issue 12): each test names the mutation it kills."""

import math

import numpy as np
import pytest

import hybrid

from models.navigation import run
from models.navigation.campaign import summarize
from models.navigation.model import ADAPT_LABELS
from models.navigation.scenario import Obstacle, Scenario

# One obstacle on the start-target line: the robot avoids it once (a switch at t > 0, as the
# robot starts outside its influence ellipse), then passes it and returns to attraction.
ONE = Scenario(obstacles=(Obstacle(10.0, 10.0, 1.0, 1.0),))


def _pieces(result, name: str, spacing: float = 0.005):
    """(total variation of the applied control over the flow intervals, sum of the jumps
    of the applied control at adaptation events at t > 0), from the trajectory itself: the
    flow part on the dense output, interval by interval, the jumps at the jump samples."""
    traj, model = result.trajectory, result.model
    times, js, modes, states = traj.resample(spacing)
    flow_tv = 0.0
    for jj in np.unique(js):
        ks = np.nonzero(js == jj)[0]
        if modes[ks[0]] == "target_reached":
            continue
        series = [hybrid.evaluate(model, str(modes[k]), dict(zip(traj.state_names, states[k])), t=times[k])[name]
                  for k in ks]
        flow_tv += float(np.sum(np.abs(np.diff(series))))
    values = traj.output(name)
    jumps = 0.0
    chains: dict[float, list] = {}
    for jp in traj.jumps:
        if jp.target != "target_reached":
            chains.setdefault(jp.t, []).append(jp)
    for t, chain in chains.items():
        if t > 0 and any(jp.label in ADAPT_LABELS for jp in chain):
            before = int(np.nonzero(traj.j == chain[0].j)[0][-1])
            after = int(np.nonzero(traj.j == chain[-1].j + 1)[0][0])
            jumps += abs(values[after] - values[before])
    return flow_tv, jumps


@pytest.mark.parametrize("name", ["I_v", "I_w"])
def test_the_indicator_is_the_flow_variation_plus_the_jumps(name):
    """Kills: the jump term of I_v or I_w removed, and the flow integral of I_v halved.
    Without the adaptive function every switch jumps the control; I is the flow's total
    variation (measured on the dense output) plus those jumps (measured at the jumps)."""
    result = run(ONE, adaptive=False)
    assert result.reached and result.switches >= 2
    control = "v" if name == "I_v" else "w"
    flow_tv, jumps = _pieces(result, control)
    assert jumps > 0.02  # the switches make real jumps, so dropping them shows
    assert abs(getattr(result, name) - (flow_tv + jumps)) <= 2e-3 * (flow_tv + jumps)
    smooth = run(ONE, adaptive=True)
    flow_af, jumps_af = _pieces(smooth, control)
    assert jumps_af <= 1e-9  # with the adaptive function the applied control does not jump
    assert abs(getattr(smooth, name) - flow_af) <= 2e-3 * flow_af


def test_a_switch_at_t0_counts_no_jump_and_sets_no_adaptation():
    """The robot starts inside an influence ellipse, so avoidance starts at t = 0: the
    attraction control it replaces was never applied, so I counts no jump and the adaptive
    function starts at 0 (A_v = A_w = 0)."""
    scene = Scenario(obstacles=(Obstacle(2.2, 2.2, 0.6, 0.6),))
    for adaptive in (True, False):
        result = run(scene, adaptive=adaptive)
        traj = result.trajectory
        assert traj.jumps[0].t == 0.0 and traj.jumps[0].label not in ADAPT_LABELS
        first_flow = int(np.nonzero(traj.t > 0)[0][0]) - 1
        state = dict(zip(traj.state_names, traj.x[first_flow]))
        assert state["A_v"] == 0.0 and state["A_w"] == 0.0 and state["I_v"] == 0.0 and state["I_w"] == 0.0


def test_a_graze_is_a_collision():
    """Kills: the collision threshold moved to -0.1.  The robot (radius 0.3) starts 0.25 m
    from a body, a clearance of -0.05 m at t = 0."""
    scene = Scenario(obstacles=(Obstacle(1.75, 1.0, 0.5, 0.5),))
    result = run(scene, t_final=5.0)
    assert result.min_clearance <= -0.05 + 1e-12
    assert result.collided and not result.reached and result.outcome == "collided"


def _row(run_, side, I_v, I_w, reached=True, collided=False):
    return {"run": run_, "variant": side, "adaptive": side, "reached": reached, "collided": collided,
            "outcome": "collided" if collided else "reached" if reached else "timeout",
            "time_to_target": 50.0, "I_v": I_v, "I_w": I_w, "switches": 3, "path_length": 30.0,
            "min_clearance": 0.1}


def test_success_excludes_collisions_and_gains_use_clean_pairs_only():
    """Kills: success counted without excluding collisions."""
    rows = [_row(0, True, 1.0, 1.0), _row(0, False, 2.0, 2.0),
            _row(1, True, 1.0, 1.0, collided=True), _row(1, False, 2.0, 2.0),
            _row(2, True, 1.0, 1.0), _row(2, False, 4.0, 4.0, reached=False)]
    table = summarize(rows, bootstrap=200)
    assert table["with_af"]["success_rate"] == pytest.approx(2 / 3)
    assert table["with_af"]["collisions"] == 1
    assert table["paired_runs"] == 1
    assert table["gain_I_v"]["ratio_of_means"] == pytest.approx(0.5)


def test_the_confidence_intervals_are_95_percent_intervals():
    """Kills: the bootstrap CI taken at the 25th/75th percentiles.  400 pairs with known
    spread: the normal CI of the mean gain is mean +- 1.96 sd/sqrt(n) exactly, and the
    bootstrap CI of the ratio of means matches the delta method's +- 1.96 se to 15 %
    (a 50 % interval would be +- 0.67 se)."""
    rng = np.random.default_rng(7)
    n = 400
    a = 1.0 + 0.3 * rng.standard_normal(n)
    b = 2.0 + 0.5 * rng.standard_normal(n)
    rows = [r for k in range(n) for r in (_row(k, True, a[k], a[k]), _row(k, False, b[k], b[k]))]
    table = summarize(rows, bootstrap=4000, seed=3)
    gains = 1 - a / b
    half = 1.96 * gains.std(ddof=1) / math.sqrt(n)
    low, high = table["gain_I_v"]["ci95"]
    assert low == pytest.approx(gains.mean() - half) and high == pytest.approx(gains.mean() + half)
    ma, mb = a.mean(), b.mean()
    var = (a.var(ddof=1) / mb ** 2 + ma ** 2 * b.var(ddof=1) / mb ** 4) / n  # independent a, b
    expected = 1.96 * math.sqrt(var)
    low, high = table["gain_I_v"]["ratio_ci95"]
    assert (high - low) / 2 == pytest.approx(expected, rel=0.15)
