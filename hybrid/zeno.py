"""The Zeno monitor (docs/semantics.md, "Termination"): chattering, and jump
intervals shrinking geometrically towards an accumulation point that the
solver can no longer resolve."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

EPS = float(np.finfo(float).eps)


def resolution_horizon(rtol: float, atol: float) -> float:
    """The default ``zeno_horizon``: the relative time left to an accumulation point
    below which the solver would only resolve its own errors.  A dwell of length d
    near the accumulation point is computed with a relative error of order
    tol / d**2 (the state change over it is O(d**2), its errors O(tol)), so the
    dwells stop being meaningful near d ~ sqrt(tol) of the time scale."""
    return math.sqrt(max(rtol, atol, EPS))


class ZenoMonitor:
    """Fed the time of every jump; says when the recent jumps look Zeno.  Plain
    floats: it runs after every jump, on a handful of numbers."""

    def __init__(self, window: int, dwell: float, horizon: float, t0: float, t_final: float,
                 sign: float = 1.0) -> None:
        # Times are in the direction of integration (tau = -t in a backward run: sign -1);
        # messages give them as the user reads them.
        self.window, self.dwell_limit, self.horizon = window, dwell, horizon
        self.t0, self.t_final, self.sign = t0, t_final, sign
        self.dwells: deque[float] = deque(maxlen=window)
        self.last: float | None = None

    def jump(self, t: float) -> tuple[float, str] | None:
        """Record a jump at ``t``; (estimated accumulation time, message) if Zeno."""
        if self.last is not None:
            self.dwells.append(t - self.last)
        self.last = t
        if len(self.dwells) < self.window:
            return None
        dwells = self.dwells
        last, before = dwells[-1], dwells[-2]
        scale = max(abs(t - self.t0), 64.0 * EPS * abs(t))
        if last >= self.dwell_limit:
            # Not chattering (that needs every dwell short); and the geometric test below
            # extrapolates with the last ratio, so that ratio alone can rule it out.
            r = last / before if before > 0 else 1.0
            if not 0 < r < 1 or last * r / (1.0 - r) >= self.horizon * scale:
                return None
        d = list(dwells)
        if max(d) < self.dwell_limit:
            r = d[-1] / d[-2] if d[-2] > 0 else 1.0
            estimate = t + d[-1] * r / (1.0 - r) if 0 < r < 1 else t
            if estimate > self.t_final:
                return None  # an accumulation point after t_final is not reached by the run
            return estimate, (f"{self.window} jumps less than {self.dwell_limit:g} apart: Zeno behaviour or "
                              f"chattering on a guard, accumulation estimated at t = {self.sign * estimate:.10g}")
        if min(d) <= 0:
            return None
        ratios = [b / a for a, b in zip(d, d[1:])]
        # Dwell times shrinking by a steady ratio sum to a finite time: once what remains of the
        # series is below the horizon, the solver would soon only be resolving rounding errors.
        if 0 < min(ratios) and max(ratios) < 1 and max(ratios) - min(ratios) < 0.05:
            r = ratios[-1]
            remaining = d[-1] * r / (1.0 - r)
            estimate = t + remaining
            if remaining < self.horizon * scale and estimate <= self.t_final:
                return estimate, (f"jump intervals shrink geometrically (ratio {r:.6g}): Zeno behaviour, "
                                  f"accumulation estimated at t = {self.sign * estimate:.10g}")
        return None
