"""Perceived obstacles: a simulated ring of range beams and on-line ellipse fitting.

The robot carries ``beams`` infrared beams (a ring, maximum range, seeded Gaussian noise).
Every ``period`` seconds it scans the true obstacles; each hit is added to the obstacle it
came from (data association is assumed, as in the paper's reference [19]), and the obstacle's
ellipse is re-fitted by weighted least squares (Fitzgibbon's direct ellipse fit, in the
numerically stable form of Halir and Flusser) from all its hits so far.  The navigation runs
on the fitted ellipses — an obstacle not yet seen is parked far away — and the clearance is
measured against the true ones.

The perception loop wraps the automaton: between two scans ``hybrid.simulate`` runs with the
current estimates as parameter values (one compiled automaton for the whole run); a scan that
changes an estimate is an abrupt set-point change, so it starts an adaptation chain (the
paper's §II-D case 2).

>>> import numpy as np
>>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
>>> x, y = 3 + 2 * np.cos(t), 1 + 0.5 * np.sin(t)
>>> [round(v, 6) for v in fit_ellipse(x, y)[:4]]
[3.0, 1.0, 2.0, 0.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

import hybrid

from .geometry import obstacle_distance
from .model import REACHED, build
from .run import SOLVER, NavigationResult
from .scenario import Obstacle, Scenario

UNSEEN = Obstacle(-1000.0, -1000.0, 0.4, 0.4)  # where an obstacle not yet perceived is parked


def fit_ellipse(x: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None
                ) -> tuple[float, float, float, float, float] | None:
    """(h, k, A, B, omega) of the ellipse best fitting the points (weighted algebraic
    least squares with the ellipse constraint 4ac - b^2 = 1), or None when the points do
    not determine an ellipse."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 6:
        return None
    w = np.ones(len(x)) if weights is None else np.asarray(weights, float)
    # Centre and scale for conditioning.
    mx, my = np.average(x, weights=w), np.average(y, weights=w)
    scale = max(np.sqrt(np.average((x - mx) ** 2 + (y - my) ** 2, weights=w)), 1e-12)
    u, v = (x - mx) / scale, (y - my) / scale
    sw = np.sqrt(w)[:, None]
    D1 = np.column_stack([u * u, u * v, v * v]) * sw
    D2 = np.column_stack([u, v, np.ones_like(u)]) * sw
    S1, S2, S3 = D1.T @ D1, D1.T @ D2, D2.T @ D2
    try:
        T = -np.linalg.solve(S3, S2.T)
    except np.linalg.LinAlgError:
        return None
    M = S1 + S2 @ T
    M = np.array([M[2] / 2, -M[1], M[0] / 2])
    try:
        _, vectors = np.linalg.eig(M)
    except np.linalg.LinAlgError:
        return None
    vectors = np.real(vectors)
    cond = 4 * vectors[0] * vectors[2] - vectors[1] ** 2
    good = np.flatnonzero(cond > 0)
    if not good.size:
        return None
    a1 = vectors[:, good[0]]
    a, b, c = a1
    d, e, f = T @ a1
    if a + c < 0:  # an eigenvector's sign is arbitrary: make the quadratic part positive definite
        a, b, c, d, e, f = -a, -b, -c, -d, -e, -f
    # Conic a u^2 + b u v + c v^2 + d u + e v + f = 0 -> centre, axes, angle.
    det = 4 * a * c - b * b
    if det <= 0:
        return None
    uc = (b * e - 2 * c * d) / det
    vc = (b * d - 2 * a * e) / det
    f0 = a * uc * uc + b * uc * vc + c * vc * vc + d * uc + e * vc + f
    eig, axes = np.linalg.eigh(np.array([[a, b / 2], [b / 2, c]]))
    if f0 >= 0 or np.any(eig <= 0):
        return None
    semi = np.sqrt(-f0 / eig)  # eigh: ascending eigenvalues -> semi-axes descending
    major = axes[:, 0]
    omega = math.atan2(major[1], major[0]) % math.pi
    return (float(mx + scale * uc), float(my + scale * vc), float(scale * semi[0]), float(scale * semi[1]),
            float(omega))


@dataclass
class RangeSensor:
    beams: int = 36
    max_range: float = 3.0
    sigma: float = 0.01          # standard deviation of the range noise, m
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def scan(self, obstacles, x: float, y: float, heading: float, t: float):
        """(hit x, hit y, obstacle index, range) of the beams that hit an obstacle."""
        angles = heading + np.linspace(0, 2 * math.pi, self.beams, endpoint=False)
        dx, dy = np.cos(angles), np.sin(angles)
        best = np.full(self.beams, np.inf)
        which = np.full(self.beams, -1)
        for n, o in enumerate(obstacles):
            h, k = o.centre(t)
            c, s = math.cos(o.omega), math.sin(o.omega)
            px, py = (c * (x - h) + s * (y - k)) / o.A, (-s * (x - h) + c * (y - k)) / o.B
            ux, uy = (c * dx + s * dy) / o.A, (-s * dx + c * dy) / o.B
            qa, qb, qc = ux * ux + uy * uy, 2 * (px * ux + py * uy), px * px + py * py - 1
            disc = qb * qb - 4 * qa * qc
            hit = disc >= 0
            s1 = np.where(hit, (-qb - np.sqrt(np.maximum(disc, 0))) / (2 * qa), np.inf)
            s1 = np.where(s1 > 0, s1, np.inf)
            closer = s1 < best
            best = np.where(closer, s1, best)
            which = np.where(closer, n, which)
        seen = best <= self.max_range
        ranges = best[seen] + self._rng.normal(0.0, self.sigma, int(seen.sum()))
        return x + ranges * dx[seen], y + ranges * dy[seen], which[seen], ranges


def run_perceived(scenario: Scenario, adaptive: bool = True, safety: bool = True, t_final: float = 200.0,
                  sensor: RangeSensor | None = None, period: float = 0.2) -> NavigationResult:
    """Navigate on the ellipses fitted on-line from the sensor's hits; measure against the truth."""
    sensor = sensor or RangeSensor()
    truth = scenario.obstacles
    estimate = [UNSEEN] * len(truth)
    hits: list[list[tuple[float, float, float]]] = [[] for _ in truth]
    model = build(replace(scenario, obstacles=tuple(estimate)), adaptive=adaptive, safety=safety)
    state, mode, t = dict(model.initial["state"]), model.initial["mode"], 0.0
    previous = None  # the estimates the robot navigated on until this scan
    pieces, jumps, clear_min, termination, message = [], 0, math.inf, "t_final", ""
    while t < t_final and mode != REACHED:
        hx, hy, idx, ranges = sensor.scan(truth, state["x"], state["y"], state["th"], t)
        changed = False
        for px, py, n, r in zip(hx, hy, idx, ranges):
            hits[n].append((px, py, r))
        for n in set(idx.tolist()):
            pts = np.array(hits[n])
            fitted = fit_ellipse(pts[:, 0], pts[:, 1], 1.0 / (sensor.sigma ** 2 + 1e-4 * pts[:, 2] ** 2))
            if fitted is None:
                continue
            h, k, A, B, om = fitted
            if not (0.05 < B <= A < 5.0):
                continue  # a fit from one side of an obstacle can be degenerate: keep the last
            new = Obstacle(h, k, A, B, om)
            if new != estimate[n]:
                estimate[n], changed = new, True
        params = {"oh": [o.h for o in estimate], "ok": [o.k for o in estimate], "oA": [o.A for o in estimate],
                  "oB": [o.B for o in estimate], "oOm": [o.omega for o in estimate]}
        if changed and previous is not None and mode != REACHED:
            # A new estimate is an abrupt set-point change: an adaptation event.
            applied = hybrid.evaluate(model, mode, state, t=t, params=previous)
            state.update(v_pre=applied["v"], w_pre=applied["w"], adapt=1.0)
        previous = params
        try:
            piece = hybrid.simulate(model, (t, min(t + period, t_final)), x0=state, mode=mode, params=params,
                                    dense_output=True, **SOLVER)
        except hybrid.SimulationError as exc:
            piece, termination, message = exc.trajectory, "error", str(exc)
        pieces.append(piece)
        jumps += len(piece.jumps)
        tt, _, _, xx = piece.resample(0.02) if any(s.interpolants for s in piece._segments) else (
            piece.t, None, None, piece.x)
        if truth:
            d = np.min([obstacle_distance(o, xx[:, 0], xx[:, 1], tt) for o in truth], axis=0) - scenario.params.R_R
            clear_min = min(clear_min, float(d.min()))
        state, mode, t = piece.final_state, piece.final_mode, piece.t_final
        if termination == "error" or piece.termination not in ("t_final", "terminal"):
            termination, message = termination if termination == "error" else piece.termination, piece.message
            break
    reached = mode == REACHED
    if reached:
        termination, message = "terminal", f"target reached at t = {t:.10g}"
    collided = clear_min < 0
    outcome = "collided" if collided else "reached" if reached else "timeout" if termination == "t_final" else "stuck"
    switches = sum(1 for p in pieces for jp in p.jumps if jp.label not in ("adapt v", "adapt w") and jp.target != REACHED)
    return NavigationResult(outcome=outcome, reached=reached, collided=collided,
                            time_to_target=t if reached else math.nan, I_v=state["I_v"], I_w=state["I_w"],
                            min_clearance=clear_min, path_length=state["L"], switches=switches,
                            negative_v_fraction=math.nan, termination=termination, message=message,
                            trajectory=pieces[-1], model=model)
