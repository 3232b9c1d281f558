"""The paper's stability argument, checked on the navigation automaton's own flow
(docs/verification.md): V = theta_e^2 / 2, eq. (15)-(17).

>>> from models.navigation import random_scenario, run
>>> stats = inequality17_along([run(random_scenario(3, seed=1))])
>>> 0.0 < stats["fraction_of_time_17_holds"] <= 1.0
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import hybrid
from verification import lie_derivative

from .model import REACHED, build
from .run import NavigationResult
from .scenario import Scenario

V = "0.5*theta_e**2"
PAPER_RATE = "-Kp*theta_e**2 - G_w*theta_e"  # eq. (15)-(16): V' = -K_p theta_e^2 - G theta_e


def rate_gap(scenario: Scenario, mode: str, adaptive: bool = True, safety: bool = True,
             formula: str = PAPER_RATE) -> ca.SX:
    """V' derived symbolically from the automaton's flow minus ``formula`` (the paper's)."""
    model = build(scenario, adaptive=adaptive, safety=safety)
    view = hybrid.symbolic(model)
    return lie_derivative(model, mode, V) - view.expression(mode, formula)


def inequality17_along(results: list[NavigationResult], spacing: float = 0.02) -> dict[str, float]:
    """Along simulated runs: the share of time inequality (17), K_p > -G/theta_e (i.e.
    V' < 0 or theta_e = 0), holds; whether V ever increases while it holds (the largest
    increase between neighbouring samples); the largest |theta_e| while it fails."""
    held_time = total_time = 0.0
    worst_increase, worst_theta = -np.inf, 0.0
    for result in results:
        traj = result.trajectory
        model = result.model
        t, j, modes, x = traj.resample(spacing)
        names = traj.state_names
        theta_e, G, Kp = [], [], model.params["Kp"]
        for k in range(len(t)):
            if modes[k] == REACHED:
                theta_e.append(np.nan)
                G.append(np.nan)
                continue
            out = hybrid.evaluate(model, str(modes[k]), dict(zip(names, x[k])), t=t[k])
            theta_e.append(out["theta_e"])
            G.append(out["G_w"])
        theta_e, G = np.array(theta_e), np.array(G)
        rate = -Kp * theta_e ** 2 - G * theta_e
        holds = rate < 0
        dt = np.diff(t)
        same = (j[1:] == j[:-1]) & np.isfinite(theta_e[1:]) & np.isfinite(theta_e[:-1])
        total_time += float(np.sum(dt[same]))
        held_time += float(np.sum(dt[same & holds[:-1] & holds[1:]]))
        Vs = 0.5 * theta_e ** 2
        inc = (Vs[1:] - Vs[:-1])[same & holds[:-1] & holds[1:]]
        if inc.size:
            worst_increase = max(worst_increase, float(inc.max()))
        failing = np.isfinite(theta_e) & ~holds
        if failing.any():
            worst_theta = max(worst_theta, float(np.max(np.abs(theta_e[failing]))))
    return {"fraction_of_time_17_holds": held_time / total_time if total_time else float("nan"),
            "largest_V_increase_while_17_holds": worst_increase,
            "largest_abs_theta_e_while_17_fails": worst_theta}
