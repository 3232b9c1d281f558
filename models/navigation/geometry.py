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
from scipy.optimize import elementwise

from .scenario import Obstacle


def ellipse_distance(u: np.ndarray, v: np.ndarray, a: float, b: float) -> np.ndarray:
    """Signed distance from points (u, v), in the ellipse's frame, to the ellipse
    u²/a² + v²/b² = 1 with a >= b > 0: positive outside, negative inside.

    The closest point is x = (a² u/(s + a²), b² v/(s + b²)) where s solves
    F(s) = (a u/(s + a²))² + (b v/(s + b²))² - 1 = 0 (Eberly, "Distance from a
    point to an ellipse"); F is monotone on the bracket used, solved for all
    points at once by scipy's elementwise root finder."""
    u = np.abs(np.asarray(u, dtype=float))
    v = np.abs(np.asarray(v, dtype=float))
    if a - b <= 1e-12 * a:
        return np.hypot(u, v) - a  # a circle
    inside = (u / a) ** 2 + (v / b) ** 2 < 1.0
    out = np.empty_like(u)
    general = v > 1e-12 * b
    # v = 0: on the major axis.  Inside points near the centre are closest to (x0, b-ish).
    axis = ~general
    if axis.any():
        ua = u[axis]
        x0 = np.where(ua < (a * a - b * b) / a, a * a * ua / (a * a - b * b), a)
        x1 = np.where(ua < (a * a - b * b) / a, b * np.sqrt(np.clip(1 - (x0 / a) ** 2, 0, None)), 0.0)
        out[axis] = np.hypot(x0 - ua, x1)
    if general.any():
        ug, vg = u[general], v[general]

        def F(s, uu, vv):
            return (a * uu / (s + a * a)) ** 2 + (b * vv / (s + b * b)) ** 2 - 1.0

        low = -b * b + b * vg
        high = -b * b + np.sqrt(a * a * ug * ug + b * b * vg * vg)
        high = np.maximum(high, low + 1e-300)
        root = elementwise.find_root(F, (low, high), args=(ug, vg),
                                     tolerances={"xatol": 1e-15, "xrtol": 4e-16}).x
        x0 = a * a * ug / (root + a * a)
        x1 = b * b * vg / (root + b * b)
        out[general] = np.hypot(x0 - ug, x1 - vg)
    return np.where(inside, -out, out)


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
