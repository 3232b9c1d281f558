"""Falsification by optimisation: CasADi nlpsol (IPOPT) from many starting points."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np


def maximize(objective: ca.SX, x: ca.SX, lower: np.ndarray, upper: np.ndarray,
             constraints: list[tuple[ca.SX, float, float]] | None = None, starts: int = 20,
             seed: int = 0) -> tuple[float, np.ndarray | None, int]:
    """max objective(x) over the box [lower, upper] subject to lo <= c(x) <= hi for
    each (c, lo, hi); multi-start from seeded uniform points.  Returns (best value,
    best point or None, number of starts that converged to a feasible point)."""
    constraints = constraints or []
    g = ca.vertcat(*[c for c, _, _ in constraints]) if constraints else ca.SX(0, 1)
    lbg = np.array([lo for _, lo, _ in constraints], dtype=float)
    ubg = np.array([hi for _, _, hi in constraints], dtype=float)
    solver = ca.nlpsol("falsify", "ipopt", {"x": x, "f": -objective, "g": g},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                        "ipopt.max_iter": 300, "ipopt.tol": 1e-10})
    rng = np.random.default_rng(seed)
    f_obj = ca.Function("objective", [x], [objective])
    g_fn = ca.Function("constraints", [x], [g])
    best, best_x, feasible = -math.inf, None, 0
    for _ in range(starts):
        x0 = rng.uniform(lower, upper)
        try:
            sol = solver(x0=x0, lbx=lower, ubx=upper, lbg=lbg, ubg=ubg)
        except RuntimeError:
            continue
        xs = np.asarray(sol["x"]).reshape(-1)
        gv = np.asarray(g_fn(xs)).reshape(-1)
        if np.any(xs < lower - 1e-8) or np.any(xs > upper + 1e-8) or np.any(gv < lbg - 1e-7) or np.any(gv > ubg + 1e-7):
            continue
        value = float(f_obj(xs))
        if not math.isfinite(value):
            continue
        feasible += 1
        if value > best:
            best, best_x = value, xs
    return best, best_x, feasible
