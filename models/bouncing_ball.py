"""Bouncing ball: free fall with a restitution coefficient, the textbook Zeno system.

Flow ``x' = v, v' = -g`` in mode ``flight`` (invariant ``x >= 0``); at impact
(``x <= 0`` and ``v < 0``) the reset ``v := -e v``.  Dropped from height h0
at rest, the first impact is at ``t1 = sqrt(2 h0 / g)``, impact k (k = 0, 1,
...) at ``t1 (1 + 2 e (1 - e^k) / (1 - e))``, and the impacts accumulate at
the Zeno time ``t1 (1 + e) / (1 - e)``.  Each bounce multiplies the energy
``g x + v^2 / 2`` by ``e^2``.

The same model is shipped as ``bouncing_ball.toml``; this module builds it
from CasADi symbols, to show the Python side of the DSL.

>>> import hybrid
>>> ball = build(e=0.5, height=hybrid_height(1.0))
>>> round(zeno_time(ball), 6)
3.0
"""

from __future__ import annotations

import math

import casadi as ca

import hybrid


def hybrid_height(t1: float, g: float = 9.81) -> float:
    """The drop height whose first impact is at time ``t1``."""
    return 0.5 * g * t1 * t1


def build(e: float = 0.8, g: float = 9.81, height: float = 1.0) -> hybrid.Automaton:
    """The bouncing ball, dropped at rest from ``height``."""
    x, v, grav, rest = hybrid.symbols("x v g e")
    return hybrid.Automaton(
        name="bouncing_ball",
        description="A ball dropped on the floor, bouncing with restitution e.",
        states=["x", "v"],
        params={"g": g, "e": e},
        modes=[hybrid.Mode("flight", flow={"x": v, "v": -grav}, invariant=x >= 0)],
        transitions=[hybrid.Transition("flight", "flight", guard=ca.logic_and(x <= 0, v < 0),
                                       reset={"v": -rest * v}, label="bounce")],
        initial={"mode": "flight", "state": {"x": height, "v": 0.0}},
    )


def first_impact(ball: hybrid.Automaton) -> float:
    return math.sqrt(2.0 * ball.initial["state"]["x"] / ball.params["g"])


def impact_times(ball: hybrid.Automaton, count: int) -> list[float]:
    """Closed-form impact times of a ball dropped at rest."""
    t1, e = first_impact(ball), ball.params["e"]
    return [t1 * (1.0 + 2.0 * e * (1.0 - e ** k) / (1.0 - e)) for k in range(count)]


def zeno_time(ball: hybrid.Automaton) -> float:
    """Where the impacts accumulate: t1 (1 + e) / (1 - e)."""
    e = ball.params["e"]
    return first_impact(ball) * (1.0 + e) / (1.0 - e)
