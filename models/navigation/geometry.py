"""Geometry in numpy: exact point-to-ellipse distance and the limit-cycle track.

>>> import numpy as np
>>> round(float(ellipse_distance(np.array([3.0]), np.array([0.0]), 2.0, 1.0)[0]), 12)
1.0
>>> round(float(ellipse_distance(np.array([0.0]), np.array([0.0]), 2.0, 1.0)[0]), 12)
-1.0
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .scenario import Obstacle


def ellipse_distance(u: np.ndarray, v: np.ndarray, a, b) -> np.ndarray:
    """Signed distance from points (u, v), in the ellipse's frame, to the ellipse
    u²/a² + v²/b² = 1 with a >= b > 0: positive outside, negative inside.  ``a`` and ``b``
    may be arrays (one ellipse per point), so many ellipses are handled in one call.

    The closest point is x = (a² u/(s + a²), b² v/(s + b²)) where s solves
    F(s) = (a u/(s + a²))² + (b v/(s + b²))² - 1 = 0 (Eberly, "Distance from a
    point to an ellipse"); F decreases on the bracket used, solved for all points at once
    by bisection (:func:`_bisect`)."""
    u = np.abs(np.asarray(u, dtype=float))
    v = np.abs(np.asarray(v, dtype=float))
    u, v, a, b = np.broadcast_arrays(u, v, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    inside = (u / a) ** 2 + (v / b) ** 2 < 1.0
    out = np.empty(u.shape, dtype=float)
    circle = a - b <= 1e-12 * a
    out[circle] = np.hypot(u[circle], v[circle]) - a[circle]  # signed already
    general = ~circle & (v > 1e-12 * b)
    # v = 0: on the major axis.  Inside points near the centre are closest to (x0, b-ish).
    axis = ~circle & ~general
    if axis.any():
        ua, aa, bb = u[axis], a[axis], b[axis]
        near = ua < (aa * aa - bb * bb) / aa
        x0 = np.where(near, aa * aa * ua / (aa * aa - bb * bb), aa)
        x1 = np.where(near, bb * np.sqrt(np.clip(1 - (x0 / aa) ** 2, 0, None)), 0.0)
        out[axis] = np.hypot(x0 - ua, x1)
    if general.any():
        ug, vg, ag, bg = u[general], v[general], a[general], b[general]

        def F(s, au, a2, bv, b2):
            # (a u / (s + a²))² + (b v / (s + b²))² - 1, its products made once (the same floats)
            return (au / (s + a2)) ** 2 + (bv / (s + b2)) ** 2 - 1.0

        low = -bg * bg + bg * vg
        high = -bg * bg + np.sqrt(ag * ag * ug * ug + bg * bg * vg * vg)
        high = np.maximum(high, low + 1e-300)
        root = _bisect(F, low, high, (ag * ug, ag * ag, bg * vg, bg * bg))
        x0 = ag * ag * ug / (root + ag * ag)
        x1 = bg * bg * vg / (root + bg * bg)
        out[general] = np.hypot(x0 - ug, x1 - vg)
    return np.where(inside & ~circle, -out, out)


def _bisect(F, low: np.ndarray, high: np.ndarray, args: tuple) -> np.ndarray:
    """The zeros of decreasing functions, F(low) >= 0 >= F(high), elementwise, to the tolerance
    scipy's find_root was given here before (1e-15 + 4e-16 |s|): bisection on all points at
    once.  Written out because scipy's elementwise find_root spent most of a campaign run's
    measurements (a fifth of the run) in its per-iteration bookkeeping; bisection cannot
    leave the bracket and needs at most about 60 halvings."""
    low, high = low.copy(), high.copy()
    # Each point stops at its own tolerance, so that its result does not depend on the other
    # points of the call (nearest_distance prunes pairs and must equal the unpruned minimum).
    # The points still going are kept packed (most stop within a few halvings of each other,
    # so the arrays are seldom repacked), and a point's bracket is written back when it stops.
    index, lo, hi, packed = np.arange(low.size), low, high, args
    for _ in range(200):
        middle = 0.5 * (lo + hi)
        going = ~(hi - lo <= 1e-15 + 4e-16 * np.abs(middle))
        if not going.all():
            stopped = ~going
            low[index[stopped]], high[index[stopped]] = lo[stopped], hi[stopped]
            index, lo, hi, middle = index[going], lo[going], hi[going], middle[going]
            packed = tuple(a[going] for a in packed)
            if not index.size:
                break
        above = F(middle, *packed) > 0.0
        lo, hi = np.where(above, middle, lo), np.where(above, hi, middle)
    low[index], high[index] = lo, hi
    return 0.5 * (low + high)


def nearest_distance(obstacles, x: np.ndarray, y: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """min over ``obstacles`` of :func:`obstacle_distance` at each point, exactly, with the
    exact distance computed only where it can be the minimum: an ellipse lies between its
    circles of radius B and A, so its signed distance d satisfies r - A <= d <= r - B (r: the
    distance to its centre), and an obstacle whose lower bound exceeds another's upper bound
    is not the nearest.  All the remaining (point, obstacle) pairs go to one root-finding call.

    >>> from models.navigation.scenario import Obstacle
    >>> obstacles = [Obstacle(0.0, 0.0, 2.0, 1.0), Obstacle(5.0, 0.0, 1.0, 1.0)]
    >>> [round(float(d), 12) for d in nearest_distance(obstacles, np.array([3.0, 3.5]), np.array([0.0, 0.0]))]
    [1.0, 0.5]
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    t = np.broadcast_to(np.asarray(t, dtype=float), x.shape)
    n = len(obstacles)
    U = np.empty((n,) + x.shape)
    V = np.empty_like(U)
    for k, o in enumerate(obstacles):
        c, s = np.cos(o.omega), np.sin(o.omega)
        dx, dy = x - (o.h + o.vx * t), y - (o.k + o.vy * t)
        U[k], V[k] = c * dx + s * dy, -s * dx + c * dy
    A = np.array([o.A for o in obstacles]).reshape((n,) + (1,) * x.ndim)
    B = np.array([o.B for o in obstacles]).reshape((n,) + (1,) * x.ndim)
    r = np.hypot(U, V)
    candidate = (r - A) <= np.min(r - B, axis=0)
    exact = np.full(U.shape, np.inf)
    exact[candidate] = ellipse_distance(U[candidate], V[candidate], np.broadcast_to(A, U.shape)[candidate],
                                        np.broadcast_to(B, U.shape)[candidate])
    return np.min(exact, axis=0)


def obstacle_distance(o: Obstacle, x: np.ndarray, y: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """Signed distance from world points to the obstacle's boundary (centre moving with t)."""
    h, k = o.h + o.vx * np.asarray(t), o.k + o.vy * np.asarray(t)
    c, s = np.cos(o.omega), np.sin(o.omega)
    dx, dy = np.asarray(x) - h, np.asarray(y) - k
    return ellipse_distance(c * dx + s * dy, -s * dx + c * dy, o.A, o.B)


def limit_cycle_track(o: Obstacle, a: float, b: float, clockwise: bool, start: tuple[float, float],
                      field: str = "scaled", duration: float = 30.0) -> np.ndarray:
    """The path of the limit-cycle field from ``start`` (world frame), as planned when
    the obstacle is first seen (the dashed tracks of the paper's Fig. 4): (n, 2) array."""
    m = 1.0 if clockwise else -1.0
    c, s = np.cos(o.omega), np.sin(o.omega)

    def rhs(_t, z):
        xe, ye = z
        q = 1 - xe ** 2 / a ** 2 - ye ** 2 / b ** 2
        if field == "scaled":
            return [m * (a / b) * ye + xe * q, -m * (b / a) * xe + ye * q]
        return [m * ye + xe * q, -m * xe + ye * q]

    dx, dy = start[0] - o.h, start[1] - o.k
    sol = solve_ivp(rhs, (0.0, duration), [c * dx + s * dy, -s * dx + c * dy], max_step=0.05, rtol=1e-8)
    xe, ye = sol.y
    return np.column_stack([o.h + c * xe - s * ye, o.k + s * xe + c * ye])
