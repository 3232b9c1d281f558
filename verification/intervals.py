"""Rigorous interval evaluation of a tape (the prover's arithmetic).

An interval is a pair of floats ``(lo, hi)`` with ``lo <= hi``; every result encloses
the exact image of its arguments' intervals:

* ``+ - * /`` and ``sqrt`` are IEEE-754 operations, correctly rounded to nearest, so
  moving each endpoint one float outward (:func:`math.nextafter`) encloses the exact
  result; results known to be exact (a zero operand, a power-of-two factor, an
  error-free sum) are not widened, so identities such as ``g - g = 0`` stay exact.
* every other elementary function (exp, log, sin, atan2, powers, hyperbolic...) is
  enclosed by python-flint's arb ball arithmetic (rigorous error bounds), and the ball's
  ends are rounded outward to floats.
* a value that is undefined somewhere in the box (a square root or log of a negative
  number, a division by an interval holding 0, an overflow) is NaN: the box cannot be
  certified, which is what the plain float evaluation (NaN there) would say too.

Operations that jump (comparisons, ``if_else``, sign, floor, ceil, the atan2 branch
cut) set ``jumpy`` when their outcome is not decided on the box: the mean-value form is
valid only where the expression is continuous, so the prover falls back to the natural
enclosure there.

>>> import casadi as ca
>>> from verification.tape import compile_tape
>>> x = ca.SX.sym("x")
>>> lo, hi, jumpy = evaluate(compile_tape([x], [x**2 - 2*x]), [0.0], [3.0])
>>> lo[0] <= -6.0 and hi[0] >= 9.0   # x**2 and 2*x enclosed separately: [0, 9] - [0, 6]
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
from flint import arb

from .tape import HULL, Tape

NAN = math.nan
INF = math.inf
_down = math.nextafter


def _dn(v: float) -> float:
    return _down(v, -INF)


def _up(v: float) -> float:
    return _down(v, INF)


def _exact_sum(a: float, b: float, s: float) -> bool:
    """Knuth's TwoSum: is the rounded sum s = a + b exact?"""
    if a == 0.0 or b == 0.0 or s == 0.0:
        return True
    if not math.isfinite(s):
        return False
    bb = s - a
    return (a - (s - bb)) + (b - bb) == 0.0


_MIN_NORMAL = 2.2250738585072014e-308


def _exact_product(a: float, b: float) -> bool:
    """Is a * b exact in floats?  A zero factor, or a power-of-two factor when the product
    neither underflows nor overflows (a subnormal or infinite result is rounded)."""
    if a == 0.0 or b == 0.0:
        return True
    if not (math.frexp(a)[0] in (0.5, -0.5) or math.frexp(b)[0] in (0.5, -0.5)):
        return False
    p = abs(a * b)
    return _MIN_NORMAL <= p < INF


def _add(al, ah, bl, bh):
    lo, hi = al + bl, ah + bh
    if not _exact_sum(al, bl, lo):
        lo = _dn(lo)
    if not _exact_sum(ah, bh, hi):
        hi = _up(hi)
    return lo, hi


def _sub(al, ah, bl, bh):
    return _add(al, ah, -bh, -bl)


def _mul(al, ah, bl, bh):
    if al >= 0.0 and bl >= 0.0:
        pairs = ((al, bl), (ah, bh))
    else:
        pairs = ((al, bl), (al, bh), (ah, bl), (ah, bh))
    lo, hi, lo_pair, hi_pair = INF, -INF, None, None
    for a, b in pairs:
        p = a * b
        if p != p:  # 0 * inf: not a number anywhere the float evaluation would agree on
            return NAN, NAN
        if p < lo:
            lo, lo_pair = p, (a, b)
        if p > hi:
            hi, hi_pair = p, (a, b)
    if not _exact_product(*lo_pair):
        lo = _dn(lo)
    if not _exact_product(*hi_pair):
        hi = _up(hi)
    return lo, hi


def _div(al, ah, bl, bh):
    if bl <= 0.0 <= bh:
        return NAN, NAN
    qs = (al / bl, al / bh, ah / bl, ah / bh)
    lo, hi = min(qs), max(qs)
    return (lo if al == 0.0 == ah else _dn(lo)), (hi if al == 0.0 == ah else _up(hi))


def _abs_range(lo, hi):
    if lo >= 0.0:
        return lo, hi
    if hi <= 0.0:
        return -hi, -lo
    return 0.0, max(-lo, hi)


def _sq(lo, hi):
    m, big = _abs_range(lo, hi)
    low, high = m * m, big * big
    return (max(0.0, low if _exact_product(m, m) else _dn(low)),
            high if _exact_product(big, big) else _up(high))


def _ball(lo, hi) -> arb:
    return arb(lo) if lo == hi else arb(lo).union(arb(hi))


def _ends(ball: arb) -> tuple[float, float]:
    if not ball.is_finite():
        return NAN, NAN
    lo, hi = _dn(float(ball.lower())), _up(float(ball.upper()))
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return NAN, NAN
    return lo, hi


def _increasing(method: str, lo: float, hi: float, domain=(-INF, INF)):
    if lo < domain[0] or hi > domain[1]:
        return NAN, NAN
    return _ends(getattr(arb(lo), method)())[0], _ends(getattr(arb(hi), method)())[1]


def _exp(lo, hi):
    low, high = _increasing("exp", lo, hi)
    return (max(0.0, low) if low == low else low), high


def _log(lo, hi):
    if lo <= 0.0:
        return NAN, NAN
    return _increasing("log", lo, hi)


def _sqrt(lo, hi):
    if lo < 0.0:
        return NAN, NAN
    # Correctly rounded, so one float outward encloses the root (a float test of
    # low * low == lo would itself be rounded, and was wrong for 17).
    low, high = math.sqrt(lo), math.sqrt(hi)
    return (0.0 if lo == 0.0 else max(0.0, _dn(low))), (0.0 if hi == 0.0 else _up(high))


def _periodic(method, lo, hi):
    if method in ("sin", "cos") and hi - lo >= 7.0:
        return -1.0, 1.0
    low, high = _ends(getattr(_ball(lo, hi), method)())
    if method in ("sin", "cos") and low == low:
        return max(-1.0, low), min(1.0, high)
    return low, high


def _decreasing(method, lo, hi, domain):
    if lo < domain[0] or hi > domain[1]:
        return NAN, NAN
    return _ends(getattr(arb(hi), method)())[0], _ends(getattr(arb(lo), method)())[1]


def _cosh(lo, hi):
    m, big = _abs_range(lo, hi)
    return max(1.0, _ends(arb(m).cosh())[0]), _ends(arb(big).cosh())[1]


def _int_power(lo, hi, n: int):
    """x**n for an integer n, with outward rounding at every product."""
    if n == 0:
        return 1.0, 1.0
    if n < 0:
        p = _int_power(lo, hi, -n)
        return _div(1.0, 1.0, *p)
    if n % 2 == 0:
        m, big = _abs_range(lo, hi)
        return _pow_nonneg(m, n, down=True), _pow_nonneg(big, n, down=False)
    low = -_pow_nonneg(-lo, n, down=False) if lo < 0 else _pow_nonneg(lo, n, down=True)
    high = -_pow_nonneg(-hi, n, down=True) if hi < 0 else _pow_nonneg(hi, n, down=False)
    return low, high


def _pow_nonneg(a: float, n: int, down: bool) -> float:
    out = a
    for _ in range(n - 1):
        p = out * a
        out = p if _exact_product(out, a) else (max(0.0, _dn(p)) if down else _up(p))
    return out


def _real_power(lo, hi, c: float):
    if c == int(c) and abs(c) <= 64:
        return _int_power(lo, hi, int(c))
    if lo < 0.0 or (lo == 0.0 and c < 0):
        return NAN, NAN
    e = arb(c)
    a, b = _ends(arb(lo) ** e), _ends(arb(hi) ** e)
    if c > 0:
        return max(0.0, a[0]), b[1]
    return max(0.0, b[0]), a[1]


def _pow(al, ah, bl, bh):
    if bl == bh:
        return _real_power(al, ah, bl)
    if al <= 0.0:
        return NAN, NAN
    return _exp(*_mul(bl, bh, *_log(al, ah)))


def _atan2(yl, yh, xl, xh):
    return _ends(arb.atan2(_ball(yl, yh), _ball(xl, xh)))


def _hypot(al, ah, bl, bh):
    am, aM = _abs_range(al, ah)
    bm, bM = _abs_range(bl, bh)
    low = _ends((arb(am) ** 2 + arb(bm) ** 2).sqrt())[0]
    high = _ends((arb(aM) ** 2 + arb(bM) ** 2).sqrt())[1]
    return max(0.0, low), high


def _compare(kind, al, ah, bl, bh):
    if kind == "lt":
        return (1.0, 1.0) if ah < bl else (0.0, 0.0) if al >= bh else (0.0, 1.0)
    if kind == "le":
        return (1.0, 1.0) if ah <= bl else (0.0, 0.0) if al > bh else (0.0, 1.0)
    if kind == "eq":
        if al == ah == bl == bh:
            return 1.0, 1.0
        return (0.0, 0.0) if ah < bl or bh < al else (0.0, 1.0)
    lo, hi = _compare("eq", al, ah, bl, bh)
    return 1.0 - hi, 1.0 - lo


def _truth(lo, hi):
    """True, False or None (undecided) for a number used as a condition (nonzero = true)."""
    if lo == 0.0 == hi:
        return False
    if lo > 0.0 or hi < 0.0:
        return True
    return None


def _logic(kind, al, ah, bl, bh):
    a, b = _truth(al, ah), _truth(bl, bh)
    if kind == "and":
        value = False if (a is False or b is False) else True if (a and b) else None
    else:
        value = True if (a is True or b is True) else False if (a is False and b is False) else None
    return (0.0, 1.0) if value is None else (1.0, 1.0) if value else (0.0, 0.0)


def _floor_like(f, lo, hi):
    return float(f(lo)), float(f(hi))


def _sign(lo, hi):
    def s(v):
        return 1.0 if v > 0 else -1.0 if v < 0 else 0.0
    return s(lo), s(hi)


_UNARY = {
    ca.OP_NEG: lambda lo, hi: (-hi, -lo),
    ca.OP_TWICE: lambda lo, hi: (2.0 * lo, 2.0 * hi),
    ca.OP_SQ: _sq,
    ca.OP_SQRT: _sqrt,
    ca.OP_EXP: _exp,
    ca.OP_LOG: _log,
    ca.OP_SIN: lambda lo, hi: _periodic("sin", lo, hi),
    ca.OP_COS: lambda lo, hi: _periodic("cos", lo, hi),
    ca.OP_TAN: lambda lo, hi: _periodic("tan", lo, hi),
    ca.OP_ASIN: lambda lo, hi: _increasing("asin", lo, hi, (-1.0, 1.0)),
    ca.OP_ACOS: lambda lo, hi: _decreasing("acos", lo, hi, (-1.0, 1.0)),
    ca.OP_ATAN: lambda lo, hi: _increasing("atan", lo, hi),
    ca.OP_SINH: lambda lo, hi: _increasing("sinh", lo, hi),
    ca.OP_COSH: _cosh,
    ca.OP_TANH: lambda lo, hi: _increasing("tanh", lo, hi),
    ca.OP_FABS: _abs_range,
    ca.OP_INV: lambda lo, hi: _div(1.0, 1.0, lo, hi),
    ca.OP_SIGN: _sign,
    ca.OP_FLOOR: lambda lo, hi: _floor_like(math.floor, lo, hi),
    ca.OP_CEIL: lambda lo, hi: _floor_like(math.ceil, lo, hi),
    ca.OP_NOT: lambda lo, hi: _compare("eq", lo, hi, 0.0, 0.0),
    ca.OP_ASSIGN: lambda lo, hi: (lo, hi),
}
_BINARY = {
    ca.OP_ADD: _add,
    ca.OP_SUB: _sub,
    ca.OP_MUL: _mul,
    ca.OP_DIV: _div,
    ca.OP_POW: _pow,
    ca.OP_CONSTPOW: _pow,
    ca.OP_ATAN2: _atan2,
    ca.OP_HYPOT: _hypot,
    ca.OP_FMIN: lambda al, ah, bl, bh: (min(al, bl), min(ah, bh)),
    ca.OP_FMAX: lambda al, ah, bl, bh: (max(al, bl), max(ah, bh)),
    ca.OP_LT: lambda al, ah, bl, bh: _compare("lt", al, ah, bl, bh),
    ca.OP_LE: lambda al, ah, bl, bh: _compare("le", al, ah, bl, bh),
    ca.OP_EQ: lambda al, ah, bl, bh: _compare("eq", al, ah, bl, bh),
    ca.OP_NE: lambda al, ah, bl, bh: _compare("ne", al, ah, bl, bh),
    ca.OP_AND: lambda al, ah, bl, bh: _logic("and", al, ah, bl, bh),
    ca.OP_OR: lambda al, ah, bl, bh: _logic("or", al, ah, bl, bh),
    HULL: lambda al, ah, bl, bh: (min(al, bl), max(ah, bh)),
}
#: Operations whose result jumps where their outcome changes.
_JUMPS = frozenset({ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR,
                    ca.OP_SIGN, ca.OP_FLOOR, ca.OP_CEIL})


def evaluate(tape: Tape, lower: Sequence[float], upper: Sequence[float]) -> tuple[list[float], list[float], bool]:
    """Enclosures (lo, hi per output) of the tape's outputs over the box
    ``[lower, upper]``, and whether a jumping operation was undecided on it."""
    lo = [0.0] * tape.n_work
    hi = [0.0] * tape.n_work
    out_lo = [0.0] * tape.n_out
    out_hi = [0.0] * tape.n_out
    jumpy = False
    unary, binary = _UNARY, _BINARY
    for code, o, a, b, c in tape.ops:
        f = binary.get(code)
        if f is not None:
            al, ah, bl, bh = lo[a], hi[a], lo[b], hi[b]
            if al != al or bl != bl:
                # Undefined somewhere on the box: whatever follows may jump there too.
                lo[o] = hi[o] = NAN
                jumpy = True
                continue
            if code == ca.OP_ATAN2 and xl_cut(bl, bh, al, ah):
                jumpy = True
            if code == HULL and (al != bl or ah != bh):
                jumpy = True  # one of two values (a kink's sides): nothing continuous to expand
            rl, rh = f(al, ah, bl, bh)
        elif code == ca.OP_INPUT:
            rl, rh = lower[a], upper[a]
        elif code == ca.OP_CONST:
            rl = rh = c
        elif code == ca.OP_OUTPUT:
            out_lo[o], out_hi[o] = lo[a], hi[a]
            continue
        elif code == ca.OP_IF_ELSE_ZERO:
            cond = _truth(lo[a], hi[a]) if lo[a] == lo[a] else None
            if cond is False:
                rl = rh = 0.0
            elif lo[b] != lo[b] or lo[a] != lo[a]:
                rl = rh = NAN
            elif cond:
                rl, rh = lo[b], hi[b]
            else:
                jumpy = True
                rl, rh = min(0.0, lo[b]), max(0.0, hi[b])
        else:
            al, ah = lo[a], hi[a]
            if al != al:
                lo[o] = hi[o] = NAN
                jumpy = True
                continue
            rl, rh = unary[code](al, ah)
        if code in _JUMPS and rl != rh:
            jumpy = True
        if rl != rl or rh != rh or rl == INF or rh == -INF:
            rl = rh = NAN
            jumpy = True
        lo[o], hi[o] = rl, rh
    return out_lo, out_hi, jumpy


def xl_cut(xl: float, xh: float, yl: float, yh: float) -> bool:
    """Does the box meet atan2's branch cut (x <= 0, y = 0), where it jumps by 2 pi?"""
    return xl <= 0.0 and yl <= 0.0 <= yh


def float_enclosure(value) -> tuple[float, float]:
    """The two floats around an exact rational (equal when it is a float)."""
    f = float(value)
    if type(value)(f) == value:
        return f, f
    return _dn(f), _up(f)


def polynomial_terms(poly: dict) -> list[tuple[float, float, tuple[int, ...]]]:
    """An exact polynomial as terms (coefficient low, high, exponents) for :func:`poly_enclosure`."""
    return [(*float_enclosure(c), k) for k, c in sorted(poly.items())]


def poly_enclosure(terms, lower, upper) -> tuple[float, float]:
    """Enclosure of sum c_k x^k over the box, each monomial enclosed on its own (even
    powers are >= 0), coefficients and sums rounded outward."""
    total_lo = total_hi = 0.0
    for c_lo, c_hi, exps in terms:
        t_lo, t_hi = c_lo, c_hi
        for d, e in enumerate(exps):
            if e:
                p_lo, p_hi = _int_power(lower[d], upper[d], e)
                t_lo, t_hi = _mul(t_lo, t_hi, p_lo, p_hi)
                if t_lo != t_lo:
                    return NAN, NAN
        total_lo, total_hi = _add(total_lo, total_hi, t_lo, t_hi)
    return total_lo, total_hi
