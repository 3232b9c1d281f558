"""Running one scenario: the automaton, simulated, and its outcome and indicators."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import hybrid

from .geometry import nearest_distance
from .model import ADAPT_LABELS, REACHED, build
from .scenario import Scenario

# A jump chain at one instant can hold several adaptation events of three jumps each (event,
# adapt v, adapt w): the Zeno monitor's window is widened so that only real chattering counts.
# The method is simulate's default (LSODA; the compiled stepper's own RK45 with backend="compiled").
SOLVER = {"rtol": 1e-7, "atol": 1e-9, "zeno_window": 30}


@dataclass
class NavigationResult:
    """The outcome of one run (docs/navigation.md, section 7)."""

    outcome: str                 # "reached", "collided", "timeout" or "stuck"
    reached: bool
    collided: bool
    time_to_target: float        # NaN unless reached
    I_v: float                   # total variation of v over [0, T_T]: flow integral + jumps
    I_w: float
    min_clearance: float         # min over the run and the obstacles of distance - R_R
    path_length: float
    switches: int                # adaptation events (controller, obstacle or phase changes)
    negative_v_fraction: float   # share of the time with v < 0
    termination: str
    message: str
    trajectory: hybrid.HybridTrajectory = field(repr=False)
    model: hybrid.Automaton = field(repr=False, default=None)

    def row(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in ("trajectory", "model")}


def clearance(scenario: Scenario, traj: hybrid.HybridTrajectory, spacing: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(t, clearance) along the dense trajectory (samples at most ``spacing`` apart): the
    exact distance from the robot's centre to the nearest obstacle boundary minus R_R
    (negative: a collision)."""
    t, _, _, x = traj.resample(spacing)
    if not scenario.obstacles:
        return t, np.full(len(t), np.inf)
    names = traj.state_names
    px, py = x[:, names.index("x")], x[:, names.index("y")]
    distances = nearest_distance(scenario.obstacles, px, py, t)
    return t, distances - scenario.params.R_R


def run(scenario: Scenario, adaptive: bool = True, safety: bool = True, t_final: float = 200.0,
        sample_time: float | None = None, planned: bool = False,
        waypoints: list[tuple[float, float]] | None = None, **solver: Any) -> NavigationResult:
    """Build, simulate and measure one scenario (``sample_time``: a sampled-data controller;
    ``planned``: follow the visibility-graph plan of the known environment; ``waypoints``: follow
    these instead, e.g. a plan made without some obstacles)."""
    if planned and waypoints is None:
        from .planner import plan

        waypoints = plan(scenario)
    model = build(scenario, adaptive=adaptive, safety=safety, sample_time=sample_time, waypoints=waypoints)
    options = {**SOLVER, **solver}
    try:
        traj = hybrid.simulate(model, t_final, dense_output=True, **options)
    except hybrid.SimulationError as exc:
        traj = exc.trajectory
        traj.termination, traj.message = "error", str(exc)
    at_target = traj.final_mode == REACHED
    end = traj.final_state
    switches = sum(1 for jp in traj.jumps if jp.label not in ADAPT_LABELS + ("sample", "next waypoint")
                   and jp.target != REACHED)
    _, clear = clearance(scenario, traj)
    min_clearance = float(np.min(clear)) if len(clear) else math.inf
    collided = min_clearance < 0
    reached = at_target and not collided  # a collided run is not a success, wherever it ends
    v = traj.output("v_app")
    flowing = np.isfinite(v)
    dt = np.diff(traj.t)
    neg = float(np.sum(dt[(v[:-1] < 0) & flowing[:-1]]) / traj.t[-1]) if traj.t[-1] > 0 else 0.0
    if collided:
        outcome = "collided"
    elif at_target:
        outcome = "reached"
    elif traj.termination == "t_final":
        outcome = "timeout"
    else:
        outcome = "stuck"
    return NavigationResult(
        outcome=outcome, reached=reached, collided=collided,
        time_to_target=float(traj.t[-1]) if reached else math.nan,
        I_v=float(end["I_v"]), I_w=float(end["I_w"]), min_clearance=min_clearance,
        path_length=float(end["L"]), switches=switches, negative_v_fraction=neg,
        termination=traj.termination, message=traj.message, trajectory=traj, model=model)
