"""Printing CasADi expressions back to the DSL's text: the canonical text of an
expression given as text, number, bool or SX (model files store text, never SX)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .errors import ModelError

# ----------------------------------------------------------------- printing

_BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/",
           ca.OP_POW: "**", ca.OP_CONSTPOW: "**", ca.OP_LT: "<", ca.OP_LE: "<=",
           ca.OP_EQ: "==", ca.OP_NE: "!=", ca.OP_AND: "and", ca.OP_OR: "or"}
_CALLS = {ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_ASIN: "asin",
          ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh",
          ca.OP_TANH: "tanh", ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_SQRT: "sqrt",
          ca.OP_FABS: "abs", ca.OP_SIGN: "sign", ca.OP_FLOOR: "floor", ca.OP_CEIL: "ceil",
          ca.OP_FMIN: "min", ca.OP_FMAX: "max", ca.OP_ATAN2: "atan2", ca.OP_HYPOT: "hypot"}


# One-operand operations CasADi creates on its own (x*x becomes sq(x), x+x twice(x), ...).
_UNARY = {ca.OP_NEG: "(-{0})", ca.OP_SQ: "({0}**2)", ca.OP_TWICE: "(2*{0})", ca.OP_INV: "(1/{0})",
          ca.OP_NOT: "(not {0})", ca.OP_IF_ELSE_ZERO: "({1} if {0} else 0)"}
_SPACED = (ca.OP_AND, ca.OP_OR, ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE)
# A left operand of the same left-associative group needs no parentheses: a sum of 10,000
# terms prints as a chain that hybrid.grammar reads back, not as 10,000 nested parentheses.
_GROUP = {ca.OP_ADD: 1, ca.OP_SUB: 1, ca.OP_MUL: 2, ca.OP_DIV: 2}


def _leaf(expr: ca.SX) -> str:
    if expr.is_constant():
        value = float(ca.evalf(expr))
        if not math.isfinite(value):
            raise ModelError(f"expression contains the non-finite constant {value}")
        return repr(value) if value >= 0 else f"({value!r})"
    return expr.name()


def _node(expr: ca.SX, deps: list[str], chain: str | None) -> str:
    op = expr.op()
    if op in _BINARY:
        left = chain if chain is not None else deps[0]
        return f"({left} {_BINARY[op]} {deps[1]})" if op in _SPACED else f"({left}{_BINARY[op]}{deps[1]})"
    if op in _CALLS:
        return f"{_CALLS[op]}({', '.join(deps)})"
    if op in _UNARY:
        return _UNARY[op].format(*deps)
    raise ModelError(f"expression '{expr}' uses a CasADi operation (code {op}) that model files cannot express")


def _print_sx(root: ca.SX) -> str:
    """The text of an SX scalar, built without recursion (an expression may be 100,000
    operations deep), each shared node printed once."""
    memo: dict[int, str] = {}
    stack: list[tuple[ca.SX, bool]] = [(root, False)]
    while stack:
        expr, ready = stack.pop()
        key = expr.element_hash()
        if key in memo:
            continue
        if expr.is_constant() or expr.is_symbolic():
            memo[key] = _leaf(expr)
            continue
        deps = [expr.dep(i) for i in range(expr.n_dep())]
        if not ready:
            stack.append((expr, True))
            stack.extend((dep, False) for dep in deps if dep.element_hash() not in memo)
            continue
        texts = [memo[dep.element_hash()] for dep in deps]
        chain = None
        if _GROUP.get(deps[0].op() if deps else None, 0) == _GROUP.get(expr.op(), -1):
            chain = texts[0][1:-1]  # "(a + b)" as the left operand of "+ c": "(a + b + c)"
        memo[key] = _node(expr, texts, chain)
    return memo[root.element_hash()]


def to_text(value: object, where: str = "expression") -> str:
    """The canonical text of an expression given as text, number, bool or SX."""
    if isinstance(value, str):
        if not value.strip():
            raise ModelError(f"{where}: empty expression")
        return value.strip()
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, (int, float, np.integer, np.floating)):
        number = float(value)
        if not math.isfinite(number):
            raise ModelError(f"{where}: non-finite value {number}")
        return repr(number)
    if isinstance(value, (ca.SX, ca.SXElem)):
        sx = ca.SX(value)
        if not sx.is_scalar():
            raise ModelError(f"{where}: expected a scalar expression, got shape {sx.shape}")
        try:
            text = _print_sx(sx)
        except ModelError as exc:
            raise ModelError(f"{where}: {exc}") from None
        return text[1:-1] if text.startswith("(") and _balanced(text[1:-1]) else text
    raise ModelError(f"{where}: cannot use a {type(value).__name__} as an expression "
                     "(give text, a number or a CasADi SX)")


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += ch == "("
        depth -= ch == ")"
        if depth < 0:
            return False
    return depth == 0
