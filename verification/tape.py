"""The expression compiler shared by the prover and the certificate checker: a CasADi
expression becomes a *tape*, the flat list of elementary operations CasADi's own
virtual machine runs (``Function.instruction_*``), so an interval evaluator can walk it
operation by operation.  Nothing else is shared between the search
(:mod:`verification.intervals`) and the independent check (:mod:`verification.certificate`).

>>> import casadi as ca
>>> x, y = ca.SX.sym("x"), ca.SX.sym("y")
>>> tape = compile_tape([x, y], [x * y + ca.sin(x)])
>>> [OP_NAMES[op] for op, *_ in tape.ops]
['input', 'input', 'mul', 'sin', 'add', 'output']
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

#: CasADi operation codes by the name the evaluators use.
OPS: dict[str, int] = {
    "assign": ca.OP_ASSIGN, "add": ca.OP_ADD, "sub": ca.OP_SUB, "mul": ca.OP_MUL, "div": ca.OP_DIV,
    "neg": ca.OP_NEG, "exp": ca.OP_EXP, "log": ca.OP_LOG, "pow": ca.OP_POW, "constpow": ca.OP_CONSTPOW,
    "sqrt": ca.OP_SQRT, "sq": ca.OP_SQ, "twice": ca.OP_TWICE, "sin": ca.OP_SIN, "cos": ca.OP_COS,
    "tan": ca.OP_TAN, "asin": ca.OP_ASIN, "acos": ca.OP_ACOS, "atan": ca.OP_ATAN, "lt": ca.OP_LT,
    "le": ca.OP_LE, "eq": ca.OP_EQ, "ne": ca.OP_NE, "not": ca.OP_NOT, "and": ca.OP_AND, "or": ca.OP_OR,
    "floor": ca.OP_FLOOR, "ceil": ca.OP_CEIL, "fabs": ca.OP_FABS, "sign": ca.OP_SIGN,
    "if_else_zero": ca.OP_IF_ELSE_ZERO, "fmin": ca.OP_FMIN, "fmax": ca.OP_FMAX, "inv": ca.OP_INV,
    "sinh": ca.OP_SINH, "cosh": ca.OP_COSH, "tanh": ca.OP_TANH, "atan2": ca.OP_ATAN2, "hypot": ca.OP_HYPOT,
    "const": ca.OP_CONST, "input": ca.OP_INPUT, "output": ca.OP_OUTPUT,
}
#: Not a CasADi operation: the interval hull of its two arguments, written only by
#: verification.derivatives where a kink or a tie makes a derivative one of two values.
HULL = 1000
OPS["hull"] = HULL
OP_NAMES: dict[int, str] = {code: name for name, code in OPS.items()}

#: The operations the evaluators of floats and exact numbers (arb, mpmath.iv) compute with their own
#: numbers' operators (verification.intervals rounds its own)
ARITHMETIC = {ca.OP_ADD: operator.add, ca.OP_SUB: operator.sub, ca.OP_MUL: operator.mul}


class TapeError(ValueError):
    """An expression uses an operation no interval enclosure is written for."""


@dataclass(frozen=True)
class Tape:
    """``ops``: (op code, output register, first argument, second argument, constant); an
    ``input`` op reads element ``first`` of the input vector, an ``output`` op writes
    register ``first`` to output element ``out``.  ``n_work`` registers, ``n_in`` inputs,
    ``n_out`` outputs."""

    ops: tuple[tuple[int, int, int, int, float], ...]
    n_work: int
    n_in: int
    n_out: int


def compile_tape(inputs: Sequence[ca.SX] | ca.SX, outputs: Sequence[ca.SX] | ca.SX) -> Tape:
    """The tape of ``outputs`` (scalar SX expressions) as functions of ``inputs``
    (scalar SX symbols, in order).  Raises :class:`TapeError` naming an operation that
    has no enclosure."""
    x = ca.vertcat(*inputs) if not isinstance(inputs, ca.SX) else inputs
    out = ca.vertcat(*outputs) if not isinstance(outputs, ca.SX) else outputs
    fn = ca.Function("tape", [x], [ca.densify(out)])
    ops = []
    for k in range(fn.n_instructions()):
        code = fn.instruction_id(k)
        if code not in OP_NAMES or code == HULL:
            raise TapeError(f"operation {code} ({_casadi_name(code)}) has no interval enclosure")
        args = list(fn.instruction_input(k))
        res = list(fn.instruction_output(k))
        const = float(fn.instruction_constant(k)) if code == ca.OP_CONST else 0.0
        if code == ca.OP_INPUT:
            ops.append((code, res[0], args[1], 0, const))
        elif code == ca.OP_OUTPUT:
            ops.append((code, res[1], args[0], 0, const))
        else:
            first = args[0] if args else 0
            second = args[1] if len(args) > 1 else 0
            ops.append((code, res[0], first, second, const))
    return Tape(tuple(ops), fn.sz_w(), int(x.numel()), int(out.numel()))


def _casadi_name(code: int) -> str:
    for name in dir(ca):
        if name.startswith("OP_") and getattr(ca, name) == code:
            return name
    return "unknown"


#: Limits of the exact polynomial form (beyond them an expression is not expanded).
MAX_TERMS = 400
MAX_DEGREE = 16


def polynomial(tape: Tape, output: int = 0) -> dict | None:
    """The output as an exact polynomial in the inputs (monomial exponents -> rational
    coefficient), or None when it is not a polynomial (or too big to expand).  The tape's
    constants are doubles, so the coefficients are exact: terms that cancel in exact
    arithmetic (``g*x - g*x``) are gone, which no interval evaluation of the tape can see.

    >>> import casadi as ca
    >>> x, v = ca.SX.sym("x"), ca.SX.sym("v")
    >>> poly = polynomial(compile_tape([x, v], [9.81*x + (0.5*v)**2 - 9.81*x]))
    >>> {k: float(c) for k, c in poly.items()}
    {(0, 2): 0.25}
    """
    from fractions import Fraction

    n = tape.n_in
    work: list = [None] * tape.n_work
    zero = (0,) * n
    result = None
    for code, o, a, b, c in tape.ops:
        if code == ca.OP_INPUT:
            exps = [0] * n
            exps[a] = 1
            work[o] = {tuple(exps): Fraction(1)}
        elif code == ca.OP_CONST:
            if c != c or c in (float("inf"), float("-inf")):
                return None
            work[o] = {zero: Fraction(c)} if c != 0.0 else {}
        elif code == ca.OP_OUTPUT:
            if o == output:
                result = work[a]
        elif code in (ca.OP_ADD, ca.OP_SUB):
            sign = 1 if code == ca.OP_ADD else -1
            out = dict(work[a])
            for k, v in work[b].items():
                out[k] = out.get(k, 0) + sign * v
            work[o] = {k: v for k, v in out.items() if v != 0}
        elif code == ca.OP_NEG:
            work[o] = {k: -v for k, v in work[a].items()}
        elif code == ca.OP_TWICE:
            work[o] = {k: 2 * v for k, v in work[a].items()}
        elif code in (ca.OP_MUL, ca.OP_SQ):
            work[o] = _poly_mul(work[a], work[a] if code == ca.OP_SQ else work[b])
        elif code == ca.OP_DIV:
            divisor = work[b]
            if set(divisor) != {zero} and divisor:
                return None
            if not divisor:
                return None
            d = divisor[zero]
            work[o] = {k: v / d for k, v in work[a].items()}
        elif code in (ca.OP_CONSTPOW, ca.OP_POW):
            exponent = work[b]
            if set(exponent) - {zero}:
                return None
            e = exponent.get(zero, 0)
            if e.denominator != 1 or not 0 <= e <= MAX_DEGREE:
                return None
            out = {zero: Fraction(1)}
            for _ in range(int(e)):
                out = _poly_mul(out, work[a])
                if out is None:
                    return None
            work[o] = out
        elif code == ca.OP_ASSIGN:
            work[o] = work[a]
        else:
            return None
        if code != ca.OP_OUTPUT and (work[o] is None or len(work[o]) > MAX_TERMS
                                     or any(sum(k) > MAX_DEGREE for k in work[o])):
            return None
    return result if result is not None else {}


def _poly_mul(p: dict, q: dict) -> dict | None:
    out: dict = {}
    for kp, vp in p.items():
        for kq, vq in q.items():
            k = tuple(i + j for i, j in zip(kp, kq))
            out[k] = out.get(k, 0) + vp * vq
    return {k: v for k, v in out.items() if v != 0}


def derivative(poly: dict, d: int) -> dict:
    """The exact partial derivative in input ``d`` of a polynomial from :func:`polynomial`
    (rational coefficients: the search and the checker both use it, as they use the tape)."""
    out = {}
    for k, c in poly.items():
        if k[d]:
            nk = list(k)
            nk[d] -= 1
            out[tuple(nk)] = c * k[d]
    return out
