"""Sampled-data feedback: an unstable plant under a zero-order-hold controller.

Plant ``x' = a x + b u``; every ``dt`` seconds a clock ``tau`` triggers the
jump ``u := -K x, tau := 0``, and ``u`` is held in between (zero flow).
Between samples the plant is linear, so the samples obey the exact
discretisation ``x[k+1] = exp(a dt) x[k] + (exp(a dt) - 1) / a * b * u[k]``.

>>> import hybrid
>>> m = build()
>>> traj = hybrid.simulate(m, 1.0, rtol=1e-10, atol=1e-12)
>>> len(traj.jumps)
11
"""

from __future__ import annotations

import math

import hybrid


def build(a: float = 1.0, b: float = 1.0, K: float = 3.0, dt: float = 0.1, x0: float = 1.0) -> hybrid.Automaton:
    """The loop, with the first sample taken at t = 0 (the clock starts full)."""
    return hybrid.Automaton(
        name="sampled_data",
        description="Unstable first-order plant under a zero-order-hold state feedback.",
        states=["x", "u", "tau"],
        params={"a": a, "b": b, "K": K, "dt": dt},
        modes=[hybrid.Mode("hold", flow={"x": "a*x + b*u", "tau": "1"}, invariant="tau <= dt",
                           outputs={"error": "abs(x)"})],
        transitions=[hybrid.Transition("hold", "hold", guard="tau >= dt", reset={"u": "-K*x", "tau": "0"},
                                       label="sample")],
        initial={"mode": "hold", "state": {"x": x0, "u": 0.0, "tau": dt}},
    )


def samples(model: hybrid.Automaton, count: int) -> list[float]:
    """x at the sampling instants 0, dt, 2 dt, ... in closed form."""
    p = model.params
    phi = math.exp(p["a"] * p["dt"])
    gamma = (phi - 1.0) / p["a"] * p["b"]
    x = [model.initial["state"]["x"]]
    while len(x) < count:
        x.append((phi - gamma * p["K"]) * x[-1])
    return x
