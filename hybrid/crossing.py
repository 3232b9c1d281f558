"""Crossing detection as compiled CasADi functions, so a solver step costs
one or two buffer calls rather than dozens of small numpy operations.

For a mode with relations ``g`` (kinds le/lt/eq/ne, see :mod:`hybrid.expr`)
and their rates ``r = dg/dt`` along the flow:

* ``step_check(z, prev) -> (cur, [status, total])``: ``cur = [g; r]`` at
  the step end ``z``; ``prev = [t_a, tol, g_a, r_a]`` at the step start;
  ``total`` the sum of ``cur`` and of the continuous states (finite exactly
  when all of them are, barring overflow).  ``status`` is 1 when some relation changes truth over the step, may reach its
  boundary inside it (its distance to the boundary is within twice the step
  times its largest rate), or has a hidden double crossing by the cubic
  Hermite test below; 0 otherwise, and the step needs no closer look.
* ``step_scan(Z, tol) -> (GR, changed, hidden, flags)`` on P points (the
  step's ends and interior samples of its dense output): values and rates at
  every point, per interval and relation whether the truth changes and the
  position s in (0, 1) of a hidden crossing (2 where there is none), and per
  interval whether either happens.

The Hermite test fits, on an interval of length h, the cubic p(s) with
p(0) = g_a, p(1) = g_b, p'(0) = h r_a, p'(1) = h r_b and flags a relation
whose ends lie on one side of its boundary while an extremum of p lies on
the other: two crossings between two points, invisible to a sign check.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca

from .expr import And, BoolExpr, IfElse, Not, Or, Relation


class _Kinds:
    """0/1 masks of the relation kinds, so that every test below is built with a
    handful of vector operations whatever the number of relations (CasADi drops
    the terms a zero mask multiplies)."""

    def __init__(self, kinds: Sequence[str]) -> None:
        def mask(kind: str) -> ca.DM:
            return ca.DM([1.0 if k == kind else 0.0 for k in kinds])

        self.le, self.lt, self.eq, self.ne = (mask(k) for k in ("le", "lt", "eq", "ne"))
        self.band = self.eq + self.ne

    def truth(self, g: ca.SX, tol: ca.SX) -> ca.SX:
        return (self.le * (g <= tol) + self.lt * (g < -tol)
                + self.eq * (ca.fabs(g) <= tol) + self.ne * (ca.fabs(g) > tol))

    def edge(self, tol: ca.SX) -> ca.SX:
        return (self.le - self.lt) * tol

    def changed(self, g_a: ca.SX, g_b: ca.SX, tol: ca.SX) -> ca.SX:
        flip = self.truth(g_a, tol) != self.truth(g_b, tol)
        return ca.logic_or(flip, self.band * (ca.sign(g_a) != ca.sign(g_b)))


def _hidden(h, d, r_a, e, r_b) -> ca.SX:
    """Elementwise: s in (0, 1) of a Hermite extremum across the boundary
    (d, e: end values minus the boundary), else 2."""
    C = h * r_a
    D = h * r_b
    B = 3.0 * (e - d) - 2.0 * C - D
    A = 2.0 * (d - e) + C + D
    disc = B * B - 3.0 * A * C
    root = ca.sqrt(ca.fmax(disc, 0.0))
    cubic = ca.fabs(A) > 1e-12 * (ca.fabs(B) + ca.fabs(C) + 1e-300)
    same_side = ca.sign(d) == ca.sign(e)
    safe_a = ca.if_else(cubic, 3.0 * A, 1.0)
    safe_b = ca.if_else(B == 0, 1.0, 2.0 * B)
    linear = ca.if_else(B == 0, 2.0, -C / safe_b)
    best = 2.0 * ca.SX.ones(d.shape)
    for sign in (1.0, -1.0):
        s = ca.if_else(cubic, (-B + sign * root) / safe_a, linear)
        p = ((A * s + B) * s + C) * s + d
        across = ca.logic_and(ca.logic_and(ca.logic_and(disc >= 0, s > 0), ca.logic_and(s < 1, same_side)),
                              ca.sign(p) != ca.sign(d))
        best = ca.if_else(ca.logic_and(across, s < best), s, best)
    return best


def _possible(node: BoolExpr, index: Mapping[int, int], may_true: list, may_false: list) -> tuple[ca.SX, ca.SX]:
    """(may hold, may fail) somewhere in the step, from the relations' own."""
    if isinstance(node, Relation):
        k = index[id(node)]
        return may_true[k], may_false[k]
    if isinstance(node, (And, Or)):
        parts = [_possible(item, index, may_true, may_false) for item in node.items]
        trues, falses = [p[0] for p in parts], [p[1] for p in parts]
        if isinstance(node, Or):
            trues, falses = falses, trues
        all_of, any_of = trues[0], falses[0]
        for a, b in zip(trues[1:], falses[1:]):
            all_of, any_of = ca.logic_and(all_of, a), ca.logic_or(any_of, b)
        return (all_of, any_of) if isinstance(node, And) else (any_of, all_of)
    if isinstance(node, Not):
        t, f = _possible(node.item, index, may_true, may_false)
        return f, t
    if isinstance(node, IfElse):
        ct, cf = _possible(node.cond, index, may_true, may_false)
        at, af = _possible(node.then, index, may_true, may_false)
        bt, bf = _possible(node.other, index, may_true, may_false)
        return (ca.logic_or(ca.logic_and(ct, at), ca.logic_and(cf, bt)),
                ca.logic_or(ca.logic_and(ct, af), ca.logic_and(cf, bf)))
    return ca.SX(float(node.value)), ca.SX(float(not node.value))


def step_check(rates: ca.Function, relations: Sequence[Relation], index: Mapping[int, int],
               guards: Sequence[BoolExpr], invariant: BoolExpr | None, nz: int, n_continuous: int) -> ca.Function:
    """See the module docstring.  A relation that may cross matters only if it
    can make a guard hold or the invariant fail (x <= 0 alone cannot fire the
    guard x <= 0 and v < 0 while v stays positive), so ``status`` is 1 only
    when some guard may hold, or the invariant may fail, within the step."""
    kinds = _Kinds([r.kind for r in relations])
    m = len(relations)
    z = ca.SX.sym("z", nz)
    prev = ca.SX.sym("prev", 2 + 2 * m)
    t_a, tol = prev[0], prev[1]
    g_a, r_a = prev[2:2 + m], prev[2 + m:]
    cur = rates(z)
    g_b, r_b = cur[:m], cur[m:]
    h = z[0] - t_a
    edge = kinds.edge(tol)
    d_a, d_b = g_a - edge, g_b - edge
    reach = 2.0 * h * ca.fmax(ca.fabs(r_a), ca.fabs(r_b)) + tol
    # Near its boundary, unless it moves away from it at both ends of the step.
    receding = ca.logic_and(d_a * r_a > 0, d_b * r_b > 0)
    near = ca.logic_and(ca.fmin(ca.fabs(d_a), ca.fabs(d_b)) <= reach, ca.logic_not(receding))
    hidden = _hidden(h, d_a, r_a, d_b, r_b) < 1.0
    moving = ca.logic_or(ca.logic_or(kinds.changed(g_a, g_b, tol), near), hidden)
    true_a, true_b = kinds.truth(g_a, tol), kinds.truth(g_b, tol)
    may_true = ca.logic_or(ca.logic_or(true_a, true_b), moving)
    may_false = ca.logic_or(ca.logic_or(ca.logic_not(true_a), ca.logic_not(true_b)), moving)
    may_true = [may_true[k] for k in range(m)]
    may_false = [may_false[k] for k in range(m)]
    status = ca.SX(0.0)
    for guard in guards:
        status = ca.logic_or(status, _possible(guard, index, may_true, may_false)[0])
    if invariant is not None:
        status = ca.logic_or(status, _possible(invariant, index, may_true, may_false)[1])
    # A finite sum of the step end's state and of cur says that all of them are finite
    # (inf - inf is nan), so the hot path tests one number for NaN and overflow.
    total = ca.sum1(cur) + ca.sum1(z[1:1 + n_continuous])
    return ca.Function("step_check", [z, prev], [cur, ca.vertcat(status, total)])


def step_scan(rates: ca.Function, kinds: Sequence[str], nz: int, points: int) -> ca.Function:
    kinds_ = _Kinds(kinds)
    m = len(kinds)
    Z = ca.SX.sym("Z", nz, points)
    tol = ca.SX.sym("tol")
    columns = [rates(Z[:, k]) for k in range(points)]
    edge = kinds_.edge(tol)
    changed, hidden = [], []
    for k in range(points - 1):
        a, b = columns[k], columns[k + 1]
        h = Z[0, k + 1] - Z[0, k]
        changed.append(kinds_.changed(a[:m], b[:m], tol))
        hidden.append(_hidden(h, a[:m] - edge, a[m:], b[:m] - edge, b[m:]))
    # Per interval: does anything need a closer look (a truth change or a hidden crossing)?
    flags = ca.horzcat(*[ca.logic_or(ca.mmax(c), ca.mmin(h) < 1.0) for c, h in zip(changed, hidden)])
    return ca.Function("step_scan", [Z, tol],
                       [ca.cse(ca.horzcat(*columns)), ca.cse(ca.horzcat(*changed)), ca.cse(ca.horzcat(*hidden)),
                        ca.cse(flags)])
