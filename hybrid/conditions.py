"""Conditions (guards and invariants) as the parser gives them (hybrid.expr): a tree of
:class:`Relation` atoms, each one zero-crossing function ``g``, joined by ``and``, ``or``,
``not`` and ``if``/``else``; the tolerant truth of relations (:class:`RelationKinds`) and a
condition's truth from its relations' (:func:`condition_holds`), shared by the simulator and
the verification checks.

>>> import casadi as ca
>>> x = ca.SX.sym("x")
>>> guard = And((Relation(x, "le", "x <= 0", x <= 0), Not(Relation(x - 1, "lt", "x < 1", x < 1))))
>>> [r.text for r in relations(guard)], condition_holds(guard, [True, False])
(['x <= 0', 'x < 1'], True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Union

import casadi as ca
import numpy as np


@dataclass(frozen=True, eq=False)
class Relation:
    """One comparison, normalised to a zero-crossing function ``g``.

    ``kind`` is ``"le"`` (holds iff g <= 0: ``a <= b`` and ``a >= b``),
    ``"lt"`` (g < 0: ``a < b`` and ``a > b``), ``"eq"`` (g == 0) or ``"ne"``
    (g != 0).  The simulator evaluates them with a tolerance
    (docs/semantics.md): a closed relation holds up to ``tol`` past its
    boundary, an open one only ``tol`` inside it.
    """

    g: ca.SX
    kind: str
    text: str
    sx: ca.SX  # the comparison as written, for numeric use (strictness kept)
    # |a| + |b| for the comparison of a with b: the magnitude against which g's rounding
    # error, and so the relation's tolerance, is measured (docs/semantics.md).
    scale: ca.SX | None = None

    def to_sx(self) -> ca.SX:
        return self.sx


def _joined(items: tuple, join) -> ca.SX:
    """The items' SX joined left to right by ``join`` (ca.logic_and or ca.logic_or)."""
    out = items[0].to_sx()
    for item in items[1:]:
        out = join(out, item.to_sx())
    return out


@dataclass(frozen=True, eq=False)
class And:
    items: tuple["BoolExpr", ...]

    def to_sx(self) -> ca.SX:
        return _joined(self.items, ca.logic_and)


@dataclass(frozen=True, eq=False)
class Or:
    items: tuple["BoolExpr", ...]

    def to_sx(self) -> ca.SX:
        return _joined(self.items, ca.logic_or)


@dataclass(frozen=True, eq=False)
class Not:
    item: "BoolExpr"

    def to_sx(self) -> ca.SX:
        return ca.logic_not(self.item.to_sx())


@dataclass(frozen=True, eq=False)
class Const:
    value: bool

    def to_sx(self) -> ca.SX:
        return ca.SX(1.0 if self.value else 0.0)


@dataclass(frozen=True, eq=False)
class IfElse:
    cond: "BoolExpr"
    then: "BoolExpr"
    other: "BoolExpr"

    def to_sx(self) -> ca.SX:
        return ca.if_else(self.cond.to_sx(), self.then.to_sx(), self.other.to_sx())


BoolExpr = Union[Relation, And, Or, Not, Const, IfElse]


def is_bool(value: object) -> bool:
    return isinstance(value, (Relation, And, Or, Not, Const, IfElse))


def relations(node: BoolExpr) -> list[Relation]:
    """The relation atoms of a condition, in reading order."""
    if isinstance(node, Relation):
        return [node]
    if isinstance(node, (And, Or)):
        return [r for item in node.items for r in relations(item)]
    if isinstance(node, Not):
        return relations(node.item)
    if isinstance(node, IfElse):
        return relations(node.cond) + relations(node.then) + relations(node.other)
    return []


class RelationKinds:
    """The tolerant truth of relations of the given kinds (docs/semantics.md): le holds
    while g <= tol, lt while g < -tol, eq while |g| <= tol, ne while |g| > tol.  The one
    implementation the simulator and the verification checks share."""

    def __init__(self, kinds: Sequence[str], tol: float) -> None:
        kinds = np.array(list(kinds), dtype=object)
        self.tol = tol
        self.le, self.lt = kinds == "le", kinds == "lt"
        self.eq, self.ne = kinds == "eq", kinds == "ne"
        self.ordered = self.le | self.lt
        self.has_eq = bool((self.eq | self.ne).any())
        # le: g <= tol and lt: g < -tol, as one comparison against per-relation bounds.
        self.upper = np.where(self.le, np.nextafter(tol, np.inf), -tol)

    def truth(self, g: np.ndarray) -> np.ndarray:
        """Truth of each relation (last axis of g)."""
        if not self.has_eq:
            return g < self.upper
        out = np.empty(np.shape(g), dtype=bool)
        out[..., self.ordered] = g[..., self.ordered] < self.upper[self.ordered]
        out[..., self.eq] = np.abs(g[..., self.eq]) <= self.tol
        out[..., self.ne] = np.abs(g[..., self.ne]) > self.tol
        return out


def condition_holds(node: "BoolExpr", truth: Sequence[bool]) -> bool:
    """A condition from the truth of its relations, given in ``relations(node)`` order."""
    values = iter(truth)
    positions = {id(rel): next(values) for rel in relations(node)}

    def ev(n) -> bool:
        if isinstance(n, Relation):
            return bool(positions[id(n)])
        if isinstance(n, And):
            return all(ev(i) for i in n.items)
        if isinstance(n, Or):
            return any(ev(i) for i in n.items)
        if isinstance(n, Not):
            return not ev(n.item)
        if isinstance(n, IfElse):
            return ev(n.then) if ev(n.cond) else ev(n.other)
        return bool(n.value)

    return ev(node)
