"""Crossing detection as compiled CasADi functions, so a solver step costs
one or two buffer calls rather than dozens of small numpy operations.

Every point carries, per relation ``g`` of a mode (kinds le/lt/eq/ne, see
:mod:`hybrid.conditions`), its *relation state* ``R = [g; r; c; j; s; n; truth]``:
the value, its first, second and third time derivatives along the flow
(``r = dg/dt``, ``c``, ``j``: CasADi Jacobian-vector products), its scale
``s = |a| + |b|`` (for the comparison of ``a`` with ``b``), its noise
``n = rtol s + atol |dg/dx|_1`` (how well the solver's state determines it), and its truth
with the tolerance ``tol = event_tol * (s + |r| |t|)``: the rounding level
of g itself and of g over a few ulps of t (docs/semantics.md).

Between two points a and b, h apart, a relation is tested three ways:

* **changed**: its truth differs at a and b (for eq/ne: or its sign does);
* **hidden**: the cubic Hermite fit ``p(s)`` (values and first derivatives at
  both ends, s in [0, 1]) has an extremum across the boundary while both
  ends lie on one side: two crossings between two points;
* **uncertified**: the fit does not keep its distance from the boundary by
  more than a bound on how far the relation may stray from it.  The quintic
  Hermite fit q (values, first *and second* derivatives at both ends)
  differs from p by ``s^2 (1-s)^2 (d0 (1-s) + d1 s) / 2``, with d0, d1 the
  mismatches of the second derivatives (in units of s); so
  ``|q - p| <= max(|d0|, |d1|) / 32``.  A relation is *certified* crossing-free
  on the interval when ``min |p - edge|`` over [0, 1] exceeds twice that
  bound: then q cannot reach the boundary either.  This is exact for
  relations that are polynomials of degree <= 5 in t along the flow and
  otherwise holds as far as q models the relation; an interval left
  uncertified is scanned at more points (hybrid.locate), where the bound
  shrinks like h^4, until it is certified or reaches the resolution limit.

* ``step_check(z, prev) -> (cur, [status, total, ...])``: ``cur`` is R at the
  step end ``z``, ``prev = [t_a, event_tol, rtol, atol, R_a]`` at the step start;
  ``total`` the sum of ``cur`` and of the continuous states (finite exactly
  when all of them are, barring overflow).  ``status`` is 1 when some guard
  may hold, the invariant may fail, or an event may cross, given the three
  tests (three-valued evaluation of the conditions), where over a whole step
  only certification counts (a relation merely *resolved* may still alias);
  0 means the step needs no closer look.  The whole test also gives ``direct``, 1 when every
  relation that may move is an inequality crossing its boundary exactly once (located on the
  whole step, without a scan), and ``uncertain``, 1 when some relation is uncertified over the
  whole step.  In a mode of many relations (:func:`split`) ``step_check`` decides with the
  Taylor reach test alone (cheap: every step pays it), and a step it flags is decided again by
  ``step_flagged(prev, cur, z) -> [status, direct, uncertain]``, the whole test.
* ``step_scan(Z, [event_tol, rtol, atol]) -> (R, changed, hidden, uncertified, status)`` on
  P points (columns of Z): R at every point, and per interval and relation
  the three tests (``hidden`` as the position s in (0, 1) of the extremum, 2
  where there is none), and per interval the status as above.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca

from .conditions import And, BoolExpr, IfElse, Not, Or, Relation

EPS = 2.0 ** -52
# Up to this many relations in a mode, step_check makes the whole per-step test at once; above,
# it makes the cheap Taylor half only and step_flagged the rest, on the few steps it flags: a
# second call costs more than the one-parabola test on a handful of relations (the ball, the
# thermostat), less than that test on dozens at every step (navigation: 24 and more).
SPLIT_RELATIONS = 8
# Above this many relations, the tests of the per-step check get no common-subexpression pass.
CSE_RELATIONS = 500
#: Up to this many relations a mode's relation state gets one common-subexpression pass as a
#: whole; beyond, only its per-step part (hybrid.compile: the build is then half as long).
FULL_CSE_RELATIONS = 100


class _Kinds:
    """0/1 masks of the relation kinds, so that every test below is built with a
    handful of vector operations whatever the number of relations (CasADi drops
    the terms a zero mask multiplies)."""

    def __init__(self, kinds: Sequence[str], affine: Sequence[bool] | None = None) -> None:
        def mask(kind: str) -> ca.DM:
            return ca.DM([1.0 if k == kind else 0.0 for k in kinds])

        self.le, self.lt, self.eq, self.ne = (mask(k) for k in ("le", "lt", "eq", "ne"))
        self.band = self.eq + self.ne
        self.m = len(kinds)
        # Relations affine in time and the continuous states (:func:`affine`); none where only the
        # truth is wanted
        self.affine = ca.DM([1.0 if a else 0.0 for a in (affine if affine is not None else [False] * len(kinds))])

    def truth(self, g: ca.SX, tol: ca.SX) -> ca.SX:
        return (self.le * (g <= tol) + self.lt * (g < -tol)
                + self.eq * (ca.fabs(g) <= tol) + self.ne * (ca.fabs(g) > tol))

    def blocks(self, R: ca.SX) -> dict[str, ca.SX]:
        """The blocks of a relation state: full [g; r; c; j; s; n; truth] (7m) or, for
        the per-step check, reduced [g; r; c; s; truth] (5m)."""
        m = self.m
        names = "grcjsn" if R.shape[0] == 7 * m else "grcs"
        return {name: R[k * m:(k + 1) * m] for k, name in enumerate(names)}

    def tolerance(self, t: ca.SX, R: ca.SX, event_tol: ca.SX) -> ca.SX:
        blocks = self.blocks(R)
        return tolerance(t, blocks["r"], blocks["s"], event_tol)

    def _ends(self, h, t_a, R_a, t_b, R_b, event_tol):
        """What both interval tests start from: the ends' blocks, the truth change, the
        tolerance, the end values measured from the truth's edge (d, e), and the end rates
        and curvatures scaled to the interval (C, D; curve_a, curve_b, in units of s)."""
        a, b = self.blocks(R_a), self.blocks(R_b)
        tol_a, tol_b = self.tolerance(t_a, R_a, event_tol), self.tolerance(t_b, R_b, event_tol)
        flip = self.truth(a["g"], tol_a) != self.truth(b["g"], tol_b)
        changed = ca.logic_or(flip, self.band * (ca.sign(a["g"]) != ca.sign(b["g"])))
        tol = ca.fmax(tol_a, tol_b)
        edge = (self.le - self.lt) * tol
        return (a, b, changed, tol, a["g"] - edge, b["g"] - edge, h * a["r"], h * b["r"],
                h * h * a["c"], h * h * b["c"])

    @staticmethod
    def _cubic_curvature(d, e, C, D, curve_a, curve_b):
        """The cubic Hermite fit p(s) = A s^3 + B s^2 + C s + d, and how far its second
        derivatives at the ends are from the relation's (and their scale)."""
        B = 3.0 * (e - d) - 2.0 * C - D
        A = 2.0 * (d - e) + C + D
        fit_a, fit_b = 2.0 * B, 6.0 * A + 2.0 * B
        mismatch = ca.fmax(ca.fabs(curve_a - fit_a), ca.fabs(curve_b - fit_b))
        size = ca.fabs(curve_a) + ca.fabs(curve_b) + ca.fabs(fit_a) + ca.fabs(fit_b)
        return A, B, mismatch, size

    def _far(self, tol, d, e, C, D, curve_a, curve_b):
        """(same side at both ends, farther from the boundary than ``2 h |r| + h^2 |c|``)."""
        span = 2.0 * ca.fmax(ca.fabs(C), ca.fabs(D)) + ca.fmax(ca.fabs(curve_a), ca.fabs(curve_b)) + tol
        same = ca.sign(d) == ca.sign(e)
        return same, ca.logic_and(same, ca.fmin(ca.fabs(d), ca.fabs(e)) > span + self.band * tol)

    def far(self, h: ca.SX, t_a: ca.SX, R_a: ca.SX, t_b: ca.SX, R_b: ca.SX, tols: ca.SX) -> tuple[ca.SX, ca.SX]:
        """(changed, far): the first, cheap half of :meth:`reach`, which every step pays; the
        one-parabola half is computed only where this one leaves a condition undecided."""
        _, _, changed, tol, d, e, C, D, curve_a, curve_b = self._ends(h, t_a, R_a, t_b, R_b, tols[0])
        return changed, self._far(tol, d, e, C, D, curve_a, curve_b)[1]

    def reach(self, h: ca.SX, t_a: ca.SX, R_a: ca.SX, t_b: ca.SX, R_b: ca.SX,
              tols: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """The per-step tests, on reduced states: (changed, cannot reach, resolved, once).  A
        relation *cannot reach* its boundary within the step when, at both ends, it is
        farther from it than twice its rate and once its curvature could carry it
        (``2 h |r| + h^2 |c|``, the larger end values): a Taylor bound that no cubic
        fitting is needed for, and that is not fooled by a relation lying flat at both
        ends of a long step (the curvature term); or when the step's ends are those of
        one parabola (the second-order expansion from the start predicts the end's value
        and rate, and the curvature is the same at both ends, each to 10 %) and, over each
        half of the step, the parabola of the nearer end stays on the relation's side by
        more than the mismatch the ends show (none at the end itself): exact for relations
        quadratic in t along the flow (the bouncing ball), and an aliasing relation
        would have to match five end conditions by coincidence.  ``resolved``: the
        cubic fit's second derivatives match the relation's (a hint for the scan,
        hybrid.locate).  ``once``: an inequality affine in time and the continuous states
        (``affine``) that crosses its boundary exactly once within the step (the flip can be
        located on the whole step, without a scan)."""
        a, b, changed, tol, d, e, C, D, curve_a, curve_b = self._ends(h, t_a, R_a, t_b, R_b, tols[0])
        same, far = self._far(tol, d, e, C, D, curve_a, curve_b)
        floor = 64.0 * EPS * (ca.fabs(d) + ca.fabs(e) + ca.fabs(C) + ca.fabs(D)) + 4.0 * tol \
            + 8.0 * tols[1] * (a["s"] + b["s"])
        off_value, off_rate = ca.fabs(d + C + 0.5 * curve_a - e), ca.fabs(C + curve_a - D)
        # Each prediction to 10 % of what it predicts (the end's value, the end's rate), not of
        # the terms it sums: where the rate and curvature terms nearly cancel (a relation
        # oscillating several times within the step, its ends at matching phases) a tolerance
        # on the terms would accept any end value.
        one_parabola = ca.logic_and(
            ca.logic_and(off_value <= 0.1 * (ca.fabs(d) + ca.fabs(e)) + floor,
                         off_rate <= 0.1 * (ca.fabs(C) + ca.fabs(D)) + floor),
            ca.fabs(curve_a - curve_b) <= 0.1 * (ca.fabs(curve_a) + ca.fabs(curve_b)) + floor)
        side, side_e = ca.sign(d), ca.sign(e)
        # How far the relation may be from the parabola of the nearer end: what the ends show
        # of the mismatch, growing linearly from none at that end (the relation's own value
        # there) to all of it in the middle of the step.  Each parabola covers its half; a
        # uniform cushion over the whole step would leave unproved every step that starts on a
        # boundary (the first step after a jump), however fast it moves away.
        cushion = 0.5 * ca.fabs(curve_b - curve_a) + off_value + off_rate + floor + self.band * tol
        # The lowest the relation may come, on the side of each end, over that end's half.
        low_a = _parabola_low(side * d, 0.5 * (side * C - 2.0 * cushion), 0.25 * side * curve_a)
        low_b = _parabola_low(side_e * e, 0.5 * (-side_e * D - 2.0 * cushion), 0.25 * side_e * curve_b)
        cannot = ca.logic_or(far, ca.logic_and(ca.logic_and(same, one_parabola), ca.fmin(low_a, low_b) > 0.0))
        # Crosses exactly once: an inequality whose ends are those of one parabola on either
        # side of its boundary, moving towards the far side faster than the mismatch could
        # turn it (a parabola with ends of opposite signs has one root between them; monotone,
        # the relation near it has one too): over the whole step, at both ends; or within one
        # half (:func:`_crosses_half`), while over the other half the relation stays on its
        # end's side, as `cannot` proves it (a ball's flight over the top of its bounce and down
        # through the floor, within one step).
        whole = ca.logic_and(ca.logic_and(ca.sign(C) == side_e, ca.sign(D) == side_e),
                             ca.fmin(ca.fabs(C), ca.fabs(D)) > 4.0 * cushion)
        first = ca.logic_and(_crosses_half(side * d, side * C, side * curve_a, cushion), low_b > 0.0)
        second = ca.logic_and(_crosses_half(side_e * e, -side_e * D, side_e * curve_b, cushion), low_a > 0.0)
        once = ca.logic_and(ca.logic_and(one_parabola, side * side_e < 0),
                            ca.logic_or(whole, ca.logic_or(first, second)))
        # Only for inequalities affine in time and the continuous states (:func:`affine`): along
        # the step such a relation follows the state's own path.  A nonlinear one can have
        # a feature narrower than the step that vanishes at both ends (a bump of the ground a
        # ball flies over, which its flow knows nothing of): the ends' data are the same with it
        # or without, and the step must be scanned (found by a review: the ball hit the floor
        # behind the bump).
        once = ca.logic_and(once, (self.le + self.lt) * self.affine)
        _, _, mismatch, size = self._cubic_curvature(d, e, C, D, curve_a, curve_b)
        return changed, cannot, mismatch <= 0.1 * size + floor, once

    def tests(self, h: ca.SX, t_a: ca.SX, R_a: ca.SX, t_b: ca.SX, R_b: ca.SX,
              tols: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(changed, hidden position, uncertified) of every relation over one scanned
        interval (full relation states)."""
        a, b, changed, tol, d, e, C, D, curve_a, curve_b = self._ends(h, t_a, R_a, t_b, R_b, tols[0])
        A, B, mismatch, size = self._cubic_curvature(d, e, C, D, curve_a, curve_b)
        hidden, nearest = _extrema(A, B, C, d, e)
        margin = mismatch / 16.0 + self.band * tol
        same_side = ca.sign(d) == ca.sign(e)
        # Resolved: the cubic's second and third derivatives are those of the relation at
        # both ends to 10 % (plus the rounding level of the fit's coefficients, where they are
        # ~0, g's own tolerance, and the noise: values and slopes come from the solver, good
        # to its rtol and atol), so that its crossings (and hidden pairs) are the relation's.
        # Matching four derivatives at both ends makes aliasing (a relation oscillating
        # between the ends yet matching them) a contrived coincidence.
        floor = 64.0 * EPS * (ca.fabs(d) + ca.fabs(e) + ca.fabs(C) + ca.fabs(D)) + 4.0 * tol \
            + 8.0 * (a["n"] + b["n"])
        jerk_a, jerk_b, fit_j = h * h * h * a["j"], h * h * h * b["j"], 6.0 * A
        resolved = ca.logic_and(mismatch <= 0.1 * size + floor,
                                ca.fmax(ca.fabs(jerk_a - fit_j), ca.fabs(jerk_b - fit_j))
                                <= 0.1 * (ca.fabs(jerk_a) + ca.fabs(jerk_b) + 2.0 * ca.fabs(fit_j)) + floor)
        # Certified crossing-free: the cubic keeps away from the boundary by more than the
        # quintic bound, for a resolved relation or one that could not reach the boundary
        # even moving at twice its larger end rate.
        unreachable = nearest > 2.0 * ca.fmax(ca.fabs(C), ca.fabs(D)) + margin
        quintic = ca.logic_and(ca.logic_and(same_side, hidden >= 1.0), nearest > margin)
        free = ca.logic_and(quintic, ca.logic_or(resolved, unreachable))
        return changed, hidden, ca.logic_not(ca.logic_or(free, resolved))


def _parabola_low(p0, p1, p2):
    """min over s in [0, 1] of p0 + p1 s + p2 s^2 / 2 (elementwise)."""
    end = p0 + p1 + 0.5 * p2
    safe = ca.if_else(p2 == 0, 1.0, p2)
    vertex = -p1 / safe
    inside = ca.logic_and(ca.logic_and(p2 > 0, vertex > 0), vertex < 1)
    low = ca.fmin(p0, end)
    return ca.if_else(inside, ca.fmin(low, p0 - 0.5 * p1 * p1 / safe), low)


def _crosses_half(value, rate, curve, cushion):
    """Over the half of a step next to one of its ends, the parabola of that end (``value``
    > 0 there, ``rate`` and ``curve`` in units of the step, all towards the middle and with the
    end's side positive) comes down through the boundary once, as the relation near it does:
    it is steep (its rate below minus four cushions) at the middle, and until it becomes steep
    it stays above the cushion, which grows from nothing at the end as in ``reach``: that
    parabola less the cushion is concave there, so its ends bound it (elementwise)."""
    steep = 4.0 * cushion
    # where the rate, linear along the half, reaches -steep (0: already at the end)
    turning = ca.if_else(curve < 0.0, curve, -1.0)
    w = ca.fmax(0.0, (rate + steep) / -turning)
    lowest = value + rate * w + 0.5 * curve * w * w - 2.0 * cushion * w
    return ca.logic_and(ca.logic_and(rate + 0.5 * curve < -steep, value > 0.0), lowest > 0.0)


def tolerance(t: ca.SX, rate: ca.SX, scale: ca.SX, event_tol: ca.SX) -> ca.SX:
    """event_tol * (scale + |dg/dt| |t|): the rounding level of g, and of g over a few ulps of t."""
    return event_tol * (scale + ca.fabs(rate) * ca.fabs(t))


def _extrema(A, B, C, d, e) -> tuple[ca.SX, ca.SX]:
    """For p(s) = A s^3 + B s^2 + C s + d on [0, 1] (elementwise; e = p(1)):
    the position in (0, 1) of an extremum on the other side of 0 from both ends
    (2 where there is none), and min |p| over the ends and the interior extrema."""
    disc = B * B - 3.0 * A * C
    root = ca.sqrt(ca.fmax(disc, 0.0))
    cubic = ca.fabs(A) > 1e-12 * (ca.fabs(B) + ca.fabs(C) + 1e-300)
    same_side = ca.sign(d) == ca.sign(e)
    safe_a = ca.if_else(cubic, 3.0 * A, 1.0)
    safe_b = ca.if_else(B == 0, 1.0, 2.0 * B)
    linear = ca.if_else(B == 0, 2.0, -C / safe_b)
    best = 2.0 * ca.SX.ones(d.shape)
    nearest = ca.fmin(ca.fabs(d), ca.fabs(e))
    for sign in (1.0, -1.0):
        s = ca.if_else(cubic, (-B + sign * root) / safe_a, linear)
        p = ((A * s + B) * s + C) * s + d
        inside = ca.logic_and(ca.logic_and(disc >= 0, s > 0), s < 1)
        across = ca.logic_and(ca.logic_and(inside, same_side), ca.sign(p) != ca.sign(d))
        best = ca.if_else(ca.logic_and(across, s < best), s, best)
        nearest = ca.if_else(inside, ca.fmin(nearest, ca.fabs(p)), nearest)
    return best, nearest


def _possible(node: BoolExpr, index: Mapping[int, int], may_true: list, may_false: list) -> tuple[ca.SX, ca.SX]:
    """(may hold, may fail) somewhere in the interval, from the relations' own."""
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


class Conditions:
    """What a mode's relations decide: its guards, its invariant, and the relations
    that are record-only events (their crossings matter whatever the guards)."""

    def __init__(self, relations: Sequence[Relation], index: Mapping[int, int], guards: Sequence[BoolExpr],
                 invariant: BoolExpr | None, events: Sequence[int], affine: Sequence[bool]) -> None:
        self.kinds = _Kinds([r.kind for r in relations], affine)
        self.index, self.guards, self.invariant, self.events = index, list(guards), invariant, list(events)

    def status(self, g_a: ca.SX, g_b: ca.SX, tol_a: ca.SX, tol_b: ca.SX, moving: ca.SX) -> ca.SX:
        """1 when, with the relations that may move, some guard may hold, the invariant
        may fail, or an event may cross within the interval."""
        kinds, m = self.kinds, self.kinds.m
        true_a, true_b = kinds.truth(g_a, tol_a), kinds.truth(g_b, tol_b)
        may_true = ca.logic_or(ca.logic_or(true_a, true_b), moving)
        may_false = ca.logic_or(ca.logic_or(ca.logic_not(true_a), ca.logic_not(true_b)), moving)
        may_true = [may_true[k] for k in range(m)]
        may_false = [may_false[k] for k in range(m)]
        status = ca.SX(0.0)
        for guard in self.guards:
            status = ca.logic_or(status, _possible(guard, self.index, may_true, may_false)[0])
        if self.invariant is not None:
            status = ca.logic_or(status, _possible(self.invariant, self.index, may_true, may_false)[1])
        for k in self.events:
            status = ca.logic_or(status, moving[k])
        return status

    def step(self, t_a, R_a, t_b, R_b, tols):
        """The status of a whole solver step from its ends (reduced states) by the Taylor
        reach test alone: a relation counts as possibly moving unless it is far from its
        boundary.  Cheap, and every step pays it; a step it flags is looked at again by
        :meth:`flagged`."""
        kinds, m = self.kinds, self.kinds.m
        changed, far = kinds.far(t_b - t_a, t_a, R_a, t_b, R_b, tols)
        return self.status(R_a[:m], R_b[:m], kinds.tolerance(t_a, R_a, tols[0]),
                           kinds.tolerance(t_b, R_b, tols[0]), ca.logic_or(changed, ca.logic_not(far)))

    def flagged(self, t_a, R_a, t_b, R_b, tols):
        """For a step :meth:`step` flags: (status, direct, uncertain).  ``status``: the step's
        status with the whole per-step test (a relation counts as possibly moving unless it
        cannot reach its boundary, ``reach``); ``direct``: every relation that may move
        within the step is an inequality crossing its boundary exactly once (``reach``'s
        ``once``), so the step needs no scan; ``uncertain``: some relation is not resolved
        over the whole step (a hint for the scan)."""
        kinds, m = self.kinds, self.kinds.m
        changed, cannot, resolved, once = kinds.reach(t_b - t_a, t_a, R_a, t_b, R_b, tols)
        moving = ca.logic_or(changed, ca.logic_not(cannot))
        status = self.status(R_a[:m], R_b[:m], kinds.tolerance(t_a, R_a, tols[0]),
                             kinds.tolerance(t_b, R_b, tols[0]), moving)
        direct = ca.logic_and(ca.mmax(once), ca.mmin(ca.logic_or(once, ca.logic_not(moving))))
        return status, direct, ca.mmax(ca.logic_not(resolved))

    def interval(self, t_a, R_a, t_b, R_b, tols):
        """The tests over one scanned interval (full states), and its status."""
        kinds, m = self.kinds, self.kinds.m
        changed, hidden, uncertified = kinds.tests(t_b - t_a, t_a, R_a, t_b, R_b, tols)
        event_tol = tols[0]
        moving = ca.logic_or(ca.logic_or(changed, hidden < 1.0), uncertified)
        status = self.status(R_a[:m], R_b[:m], kinds.tolerance(t_a, R_a, event_tol),
                             kinds.tolerance(t_b, R_b, event_tol), moving)
        return changed, hidden, uncertified, status


#: CasADi operations whose derivative is 0 or undefined where they jump, so that a relation
#: built with them looks affine to its Hessian's structure while it is not (a floor of x, a
#: comparison, an if_else between constants: a wall the flow knows nothing of).
_NON_SMOOTH = {getattr(ca, f"OP_{name}") for name in (
    "FLOOR", "CEIL", "SIGN", "FABS", "FMIN", "FMAX", "IF_ELSE_ZERO", "LT", "LE", "EQ", "NE", "NOT", "AND", "OR",
    "FMOD", "COPYSIGN", "REMAINDER") if hasattr(ca, f"OP_{name}")}


def affine(relations: ca.SX, z: ca.SX, moving: ca.SX) -> list[bool]:
    """Per relation (the entries of ``relations``, expressions in ``z``): whether it is affine in
    ``moving`` (time and the continuous states), with no non-smooth operation anywhere in it
    (conservative: a floor of a parameter counts too).  Only such a relation is located on a
    whole step without a scan (``once`` in :meth:`_Kinds.reach`)."""
    out = [not curved for curved in ca.which_depends(relations, moving, 2, True)]
    candidates = [k for k, straight in enumerate(out) if straight]
    if candidates:
        # One pass over the candidates' instructions, marking every value a non-smooth
        # operation reaches (CasADi reuses work registers: each assignment sets the mark anew).
        graph = ca.Function("relations", [z], [ca.densify(ca.vertcat(*[relations[k] for k in candidates]))])
        marked: dict[int, bool] = {}
        for i in range(graph.n_instructions()):
            op, inputs, outputs = graph.instruction_id(i), graph.instruction_input(i), graph.instruction_output(i)
            if op == ca.OP_OUTPUT:
                if marked[inputs[0]]:
                    out[candidates[outputs[1]]] = False
            elif op in (ca.OP_INPUT, ca.OP_CONST):
                marked[outputs[0]] = False
            else:
                marked[outputs[0]] = op in _NON_SMOOTH or any(marked[w] for w in inputs)
    return out


def split(m: int) -> bool:
    """Whether a mode with m relations checks its steps in two tiers (SPLIT_RELATIONS)."""
    return m > SPLIT_RELATIONS


def step_check(state: ca.Function, conditions: Conditions, nz: int, n_continuous: int) -> ca.Function:
    """See the module docstring: ``[status, total]`` in two tiers (:func:`split`), else
    ``[status, total, direct, uncertain]``, the whole test at once."""
    m = conditions.kinds.m
    z = ca.SX.sym("z", nz)
    prev = ca.SX.sym("prev", 4 + 5 * m)
    t_a, tols, R_a = prev[0], prev[1:4], prev[4:]
    cur = state(z, tols)
    # A finite sum of the step end's state and of cur says that all of them are finite
    # (inf - inf is nan), so the hot path tests one number for NaN and overflow.
    total = ca.sum1(cur) + ca.sum1(z[1:1 + n_continuous])
    if split(m):
        outputs = [cur, ca.vertcat(conditions.step(t_a, R_a, z[0], cur, tols), total)]
        # cur is step_state inlined, already without common subexpressions; a pass over the
        # tests too saves 8 % of the instructions (navigation) but grows faster than linearly
        # with the relations (3 s of a 3,000-transition family's build).
        if m <= CSE_RELATIONS:
            outputs = ca.cse(outputs)
    else:
        status, direct, uncertain = conditions.flagged(t_a, R_a, z[0], cur, tols)
        outputs = ca.cse([cur, ca.vertcat(status, total, direct, uncertain)])
    return ca.Function("step_check", [z, prev], outputs)


def step_flagged(conditions: Conditions, nz: int) -> ca.Function:
    """``step_flagged(prev, cur, z) -> [status, direct, uncertain]`` (``Conditions.flagged``)
    on the buffers of ``step_check`` (its input ``prev``, its output ``cur`` and the step end
    ``z``): called only on the steps ``step_check`` flags, so that these tests cost the
    other steps nothing."""
    m = conditions.kinds.m
    prev, cur, z = ca.SX.sym("prev", 4 + 5 * m), ca.SX.sym("cur", 5 * m), ca.SX.sym("z", nz)
    t_a, tols, R_a = prev[0], prev[1:4], prev[4:]
    outputs = ca.vertcat(*conditions.flagged(t_a, R_a, z[0], cur, tols))
    return ca.Function("step_flagged", [prev, cur, z], [outputs])


def scan_interval(state: ca.Function, conditions: Conditions) -> ca.Function:
    """One interval's tests of a mode of many relations (:func:`split`), on its ends' relation
    states: what :func:`step_scan` maps over the intervals."""
    n_state = state.size1_out(0)
    t_a, t_b, tols = ca.SX.sym("t_a"), ca.SX.sym("t_b"), ca.SX.sym("tols", 3)
    R_a, R_b = ca.SX.sym("R_a", n_state), ca.SX.sym("R_b", n_state)
    return ca.Function("scan_interval", [t_a, R_a, t_b, R_b, tols], list(conditions.interval(t_a, R_a, t_b, R_b, tols)))


def step_scan(state: ca.Function, conditions: Conditions, nz: int, points: int,
              interval: ca.Function | None = None) -> ca.Function:
    """See the module docstring.  A mode of many relations (:func:`split`) gets one
    interval's tests ``map``-ped over the intervals, on the relation state ``map``-ped over
    the points, without a common-subexpression pass: a pass over all points at once grows
    faster than linearly with the relations (4.4 s of a 300-transition family's 5.9 s
    build), and the tests share little (their inputs are the states).  A small mode gets one
    flat function, cheaper to call (12 µs against 35 µs on the ball).  ``interval``: the
    tests of one interval (:func:`scan_interval`), for a mode of many relations."""
    if split(conditions.kinds.m):
        # (``state`` and ``interval`` may be compiled functions: hybrid.native.NativeView)
        interval = interval or scan_interval(state, conditions)
        Z, tol = ca.MX.sym("Z", nz, points), ca.MX.sym("tols", 3)
        R = state.map(points)(Z, ca.repmat(tol, 1, points))
        tests = interval.map(points - 1)(Z[0, :-1], R[:, :-1], Z[0, 1:], R[:, 1:], ca.repmat(tol, 1, points - 1))
        return ca.Function("step_scan", [Z, tol], [R, *tests])
    Z = ca.SX.sym("Z", nz, points)
    tols = ca.SX.sym("tols", 3)
    columns = [state(Z[:, k], tols) for k in range(points)]
    changed, hidden, uncertified, status = [], [], [], []
    for k in range(points - 1):
        parts = conditions.interval(Z[0, k], columns[k], Z[0, k + 1], columns[k + 1], tols)
        for out, part in zip((changed, hidden, uncertified, status), parts):
            out.append(part)
    # One common-subexpression pass over all outputs: the tests share the points' values.
    outputs = ca.cse([ca.horzcat(*columns), ca.horzcat(*changed), ca.horzcat(*hidden), ca.horzcat(*uncertified),
                      ca.horzcat(*status)])
    return ca.Function("step_scan", [Z, tols], outputs)
