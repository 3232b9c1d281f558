"""Exact derivatives of a tape, written as another tape (forward-mode differentiation by
source transformation).

CasADi's symbolic derivatives fold their constants to doubles: ``d(x/3)/dx`` becomes the
double nearest 1/3, so a derivative built by ``ca.jacobian`` is the derivative of a
function within rounding of the one being proved, and a mean-value bound built on it
can "prove" a margin that is +1e-17 somewhere.  Here the derivative is built from the
margin's own tape, operation by operation, with the chain rule: every constant the
transformation adds is a small integer (exact in floats), and every value the rules need
(1/3, cos x, ...) is an operation of the new tape, so an interval evaluator encloses the
exact derivative.  Parameters and states held fixed enter a tape as constants the same
way (:meth:`TapeBuilder.const`), never folded into other constants.

Where an operation is not differentiable (|x| at 0, min at a tie, sqrt at 0) the rule
gives the hull of the one-sided derivatives (a sign over an interval holding 0) or a
division by an interval holding 0 (NaN: no bound).  For a margin that is continuous on a
box this still encloses its derivative wherever it exists, which is what the mean-value
form needs along a segment; a margin that jumps is flagged by the evaluators and no
derivative-based bound is used there.

>>> import casadi as ca
>>> from verification.intervals import evaluate
>>> from verification.tape import compile_tape
>>> x = ca.SX.sym("x")
>>> slope = jacobian_tape(compile_tape([x], [x / 3 - 0.3333333333333333 * x]))
>>> lo, hi, _ = evaluate(slope, [0.5], [0.5])
>>> from fractions import Fraction
>>> lo[0] < Fraction(1, 3) - Fraction(0.3333333333333333) < hi[0]   # 1.85e-17; ca.jacobian gives 0
True
>>> float(ca.Function("d", [x], [ca.jacobian(x / 3 - 0.3333333333333333 * x, x)])(0.5))
0.0
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import casadi as ca

from .tape import HULL, Tape

_CONST, _INPUT, _OUTPUT = ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT
#: Operations whose derivative is zero wherever it exists (they jump, or are constant).
_FLAT = frozenset({ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR,
                   ca.OP_SIGN, ca.OP_FLOOR, ca.OP_CEIL})
_BINARY = frozenset({ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_POW, ca.OP_CONSTPOW, ca.OP_ATAN2,
                     ca.OP_HYPOT, ca.OP_FMIN, ca.OP_FMAX, ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_AND,
                     ca.OP_OR, ca.OP_IF_ELSE_ZERO, HULL})
_COMPARISONS = frozenset({ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE})
_LOGIC = frozenset({ca.OP_AND, ca.OP_OR, ca.OP_NOT})


class TapeBuilder:
    """Writes a tape in single-assignment form (one register per value, common
    operations shared).  ``n_in`` inputs, read with :meth:`input`."""

    def __init__(self, n_in: int) -> None:
        self.n_in = n_in
        self.ops: list[tuple[int, int, int, int, float]] = []
        self._seen: dict[tuple, int] = {}
        self._constants: dict[int, float] = {}

    def _emit(self, code: int, a: int = 0, b: int = 0, c: float = 0.0) -> int:
        key = (code, a, b, c.hex() if code == _CONST else None)
        if key in self._seen:
            return self._seen[key]
        register = len(self.ops)
        self.ops.append((code, register, a, b, c))
        self._seen[key] = register
        if code == _CONST:
            self._constants[register] = c
        return register

    def input(self, k: int) -> int:
        if not 0 <= k < self.n_in:
            raise IndexError(f"input {k} of a tape with {self.n_in} inputs")
        return self._emit(_INPUT, k)

    def const(self, value: float) -> int:
        return self._emit(_CONST, c=float(value))

    def op(self, code: int, a: int, b: int = 0) -> int:
        return self._emit(code, a, b)

    def constant_value(self, register: int) -> float | None:
        return self._constants.get(register)

    # ---- arithmetic on registers, None standing for a structural zero
    def add(self, a, b):
        if a is None:
            return b
        if b is None:
            return a
        return self.op(ca.OP_ADD, a, b)

    def sub(self, a, b):
        if b is None:
            return a
        if a is None:
            return self.op(ca.OP_NEG, b)
        return self.op(ca.OP_SUB, a, b)

    def mul(self, a, b):
        if a is None or b is None:
            return None
        if self.constant_value(a) == 1.0:
            return b
        if self.constant_value(b) == 1.0:
            return a
        return self.op(ca.OP_MUL, a, b)

    def div(self, a, b):
        return None if a is None else self.op(ca.OP_DIV, a, b)

    def neg(self, a):
        return None if a is None else self.op(ca.OP_NEG, a)

    # ---- whole tapes
    def inline(self, tape: Tape, args: Sequence[int]) -> list[int]:
        """The registers of ``tape``'s outputs, its inputs read from ``args``."""
        return self.jvp(tape, args, [None] * tape.n_in)[0]

    def jvp(self, tape: Tape, args: Sequence[int], seeds: Sequence[int | None]) -> tuple[list[int], list[int | None]]:
        """``tape``'s outputs and their derivatives along the direction whose component
        for input k is the register ``seeds[k]`` (None: 0), inputs read from ``args``."""
        if len(args) != tape.n_in or len(seeds) != tape.n_in:
            raise ValueError(f"a tape with {tape.n_in} inputs given {len(args)} arguments and {len(seeds)} seeds")
        value: dict[int, int] = {}
        tangent: dict[int, int | None] = {}
        # where a comparison (and what is built of it with and/or/not) sits exactly on its
        # boundary: an if-else there takes one branch, while the rate along a direction may be
        # the other's (a review found V' < 0 "proved" on a slice x = 0 through |x|)
        tie: dict[int, int | None] = {}
        outs: list[int] = [0] * tape.n_out
        touts: list[int | None] = [None] * tape.n_out
        for code, o, a, b, c in tape.ops:
            if code == _INPUT:
                value[o], tangent[o] = args[a], seeds[a]
                continue
            if code == _CONST:
                value[o], tangent[o] = self.const(c), None
                continue
            if code == _OUTPUT:
                outs[o], touts[o] = value[a], tangent[a]
                continue
            va, ta = value[a], tangent[a]
            vb, tb = (value[b], tangent[b]) if code in _BINARY else (0, None)
            r = self.op(code, va, vb if code in _BINARY else 0)
            value[o] = r
            if code in _COMPARISONS:
                tie[o] = self.op(ca.OP_EQ, va, vb)
            elif code in _LOGIC:
                ties = [t for t in (tie.get(a), tie.get(b) if code != ca.OP_NOT else None) if t is not None]
                tie[o] = ties[0] if len(ties) == 1 else self.op(ca.OP_OR, *ties) if ties else None
            if ta is None and tb is None:
                tangent[o] = None
            elif code == ca.OP_IF_ELSE_ZERO:
                tangent[o] = self._if_else_rule(va, tie.get(a), tb)
            elif code in _FLAT:
                tangent[o] = self._jump_rule(code, r, va, vb)
            else:
                tangent[o] = self._rule(code, r, va, ta, vb, tb)
        return outs, touts

    def _rule(self, code, r, va, ta, vb, tb):
        """The derivative of ``r = op(a, b)`` from a's and b's values and derivatives."""
        mul, add, sub, div, neg, op = self.mul, self.add, self.sub, self.div, self.neg, self.op
        one = self.const(1.0)
        if code == ca.OP_ADD:
            return add(ta, tb)
        if code == ca.OP_SUB:
            return sub(ta, tb)
        if code == ca.OP_NEG:
            return neg(ta)
        if code == ca.OP_TWICE:
            return op(ca.OP_TWICE, ta)
        if code == ca.OP_ASSIGN:
            return ta
        if code == ca.OP_MUL:
            return add(mul(va, tb), mul(ta, vb))
        if code == ca.OP_DIV:  # (a' - r b') / b
            return div(sub(ta, mul(r, tb)), vb) if ta is not None else neg(div(mul(r, tb), vb))
        if code == ca.OP_INV:  # -r^2 a'
            return neg(mul(op(ca.OP_SQ, r), ta))
        if code == ca.OP_SQ:
            return op(ca.OP_TWICE, mul(va, ta))
        if code == ca.OP_SQRT:
            return div(ta, op(ca.OP_TWICE, r))
        if code == ca.OP_EXP:
            return mul(r, ta)
        if code == ca.OP_LOG:
            return div(ta, va)
        if code == ca.OP_SIN:
            return mul(op(ca.OP_COS, va), ta)
        if code == ca.OP_COS:
            return neg(mul(op(ca.OP_SIN, va), ta))
        if code == ca.OP_TAN:
            return mul(add(one, op(ca.OP_SQ, r)), ta)
        if code in (ca.OP_ASIN, ca.OP_ACOS):
            slope = div(ta, op(ca.OP_SQRT, sub(one, op(ca.OP_SQ, va))))
            return slope if code == ca.OP_ASIN else neg(slope)
        if code == ca.OP_ATAN:
            return div(ta, add(one, op(ca.OP_SQ, va)))
        if code == ca.OP_SINH:
            return mul(op(ca.OP_COSH, va), ta)
        if code == ca.OP_COSH:
            return mul(op(ca.OP_SINH, va), ta)
        if code == ca.OP_TANH:
            return mul(sub(one, op(ca.OP_SQ, r)), ta)
        if code in (ca.OP_POW, ca.OP_CONSTPOW):
            if tb is None:  # a constant exponent c: c a^(c-1) a'
                c = self.constant_value(vb)
                if c == 0.0:
                    return None
                lowered = self._minus_one(vb, c)
                return mul(mul(vb, op(ca.OP_POW, va, lowered)), ta)
            # r (b' log a + b a' / a)
            return mul(r, add(mul(tb, op(ca.OP_LOG, va)), div(mul(vb, ta), va)))
        if code == ca.OP_ATAN2:  # atan2(a, b): (b a' - a b') / (a^2 + b^2)
            return div(sub(mul(vb, ta), mul(va, tb)), add(op(ca.OP_SQ, va), op(ca.OP_SQ, vb)))
        if code == ca.OP_HYPOT:
            return div(add(mul(va, ta), mul(vb, tb)), r)
        if code == ca.OP_FABS:  # sign(a) a', and at a = 0 the hull of a' and -a'
            zero = self.const(0.0)
            up = op(ca.OP_IF_ELSE_ZERO, op(ca.OP_LT, zero, va), ta)
            down = op(ca.OP_IF_ELSE_ZERO, op(ca.OP_LT, va, zero), ta)
            at_tie = op(ca.OP_IF_ELSE_ZERO, op(ca.OP_EQ, va, zero), op(HULL, ta, neg(ta)))
            return add(sub(up, down), at_tie)
        if code in (ca.OP_FMIN, ca.OP_FMAX):  # the smaller (larger) one's, at a tie the hull of both
            zero = self.const(0.0)
            a_wins = op(ca.OP_LT, va, vb) if code == ca.OP_FMIN else op(ca.OP_LT, vb, va)
            b_wins = op(ca.OP_LT, vb, va) if code == ca.OP_FMIN else op(ca.OP_LT, va, vb)
            pick_a = None if ta is None else op(ca.OP_IF_ELSE_ZERO, a_wins, ta)
            pick_b = None if tb is None else op(ca.OP_IF_ELSE_ZERO, b_wins, tb)
            at_tie = op(ca.OP_IF_ELSE_ZERO, op(ca.OP_EQ, va, vb), op(HULL, zero if ta is None else ta,
                                                                         zero if tb is None else tb))
            return add(add(pick_a, pick_b), at_tie)
        if code == HULL:
            zero = self.const(0.0)
            return op(HULL, zero if ta is None else ta, zero if tb is None else tb)
        raise ValueError(f"no derivative rule for operation {code}")

    def _if_else_rule(self, condition: int, condition_tie: int | None, tx: int | None) -> int | None:
        """The derivative of ``c ? x : 0``: x' where c holds, 0 where it does not; where c is
        exactly on its boundary (a comparison tied, or a numeric condition at 0) the hull of x'
        and 0, so that CasADi's if_else(c, a, b) = (c ? a : 0) + (!c ? b : 0) encloses both
        branches' rates."""
        if tx is None:
            return None
        op = self.op
        boundary = condition_tie if condition_tie is not None else op(ca.OP_EQ, condition, self.const(0.0))
        inside = op(ca.OP_IF_ELSE_ZERO, op(ca.OP_NOT, boundary), op(ca.OP_IF_ELSE_ZERO, condition, tx))
        return self.add(inside, op(ca.OP_IF_ELSE_ZERO, boundary, op(HULL, tx, self.const(0.0))))

    def _jump_rule(self, code: int, r: int, va: int, vb: int) -> int | None:
        """Comparisons, sign, floor and ceil used as values: 0 where they are constant,
        undefined (NaN: no bound is certified) exactly where they jump."""
        op, nan = self.op, self.const(float("nan"))
        if code in _COMPARISONS:
            at_jump = op(ca.OP_EQ, va, vb)
        elif code == ca.OP_SIGN:
            at_jump = op(ca.OP_EQ, va, self.const(0.0))
        elif code in (ca.OP_FLOOR, ca.OP_CEIL):
            at_jump = op(ca.OP_EQ, va, r)
        else:
            return None  # and/or/not of comparisons: their jumps are the comparisons'
        return op(ca.OP_IF_ELSE_ZERO, at_jump, nan)

    def _minus_one(self, exponent: int, c: float | None) -> int:
        """A register holding the exponent minus 1: a constant where c - 1 is exact in
        floats, else the subtraction itself (evaluated with outward rounding)."""
        if c is not None and c == c and abs(c) != float("inf") and Fraction(c - 1.0) == Fraction(c) - 1:
            return self.const(c - 1.0)
        return self.op(ca.OP_SUB, exponent, self.const(1.0))

    def finish(self, outputs: Sequence[int | None]) -> Tape:
        """The tape computing ``outputs`` (None: 0), with the operations they do not use
        removed and the registers renumbered."""
        regs = [self.const(0.0) if r is None else r for r in outputs]
        needed = set(regs)
        for code, o, a, b, _ in reversed(self.ops):
            if o in needed and code not in (_INPUT, _CONST):
                needed.add(a)
                if code in _BINARY:
                    needed.add(b)
        number: dict[int, int] = {}
        ops = []
        for code, o, a, b, c in self.ops:
            if o not in needed:
                continue
            number[o] = len(number)
            if code == _INPUT:
                ops.append((code, number[o], a, 0, c))
            elif code == _CONST:
                ops.append((code, number[o], 0, 0, c))
            else:
                ops.append((code, number[o], number[a], number[b] if code in _BINARY else 0, c))
        for k, r in enumerate(regs):
            ops.append((_OUTPUT, k, number[r], 0, 0.0))
        return Tape(tuple(ops), max(len(number), 1), self.n_in, len(regs))


def jacobian_tape(tape: Tape) -> Tape:
    """The tape of d output_i / d input_j, output i * n_in + j (row-major)."""
    builder = TapeBuilder(tape.n_in)
    args = [builder.input(k) for k in range(tape.n_in)]
    one = builder.const(1.0)
    columns = []
    for j in range(tape.n_in):
        seeds = [one if k == j else None for k in range(tape.n_in)]
        columns.append(builder.jvp(tape, args, seeds)[1])
    return builder.finish([columns[j][i] for i in range(tape.n_out) for j in range(tape.n_in)])


def to_casadi(tape: Tape, inputs: ca.SX) -> list[ca.SX]:
    """The tape's outputs as CasADi expressions of ``inputs`` (for plain floating-point
    evaluation of exactly what the tape computes)."""
    work: list = [None] * tape.n_work
    outs: list = [ca.SX(0)] * tape.n_out
    for code, o, a, b, c in tape.ops:
        if code == _INPUT:
            work[o] = inputs[a]
        elif code == _CONST:
            work[o] = ca.SX(c)
        elif code == _OUTPUT:
            outs[o] = work[a]
        elif code == HULL:
            # one of two one-sided values; plain floats take the larger (falsification checks it)
            work[o] = ca.fmax(work[a], work[b])
        elif code in _BINARY:
            work[o] = ca.SX.binary(code, work[a], work[b])
        else:
            work[o] = ca.SX.unary(code, work[a])
    return outs
