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


def _print_sx(expr: ca.SX, memo: dict[int, str]) -> str:
    key = expr.element_hash()
    if key in memo:
        return memo[key]
    if expr.is_constant():
        value = float(ca.evalf(expr))
        if not math.isfinite(value):
            raise ModelError(f"expression contains the non-finite constant {value}")
        out = repr(value) if value >= 0 else f"({value!r})"
    elif expr.is_symbolic():
        out = expr.name()
    else:
        op = expr.op()
        deps = [_print_sx(expr.dep(i), memo) for i in range(expr.n_dep())]
        if op in _BINARY:
            out = f"({deps[0]} {_BINARY[op]} {deps[1]})" if op in (ca.OP_AND, ca.OP_OR, ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE) \
                else f"({deps[0]}{_BINARY[op]}{deps[1]})"
        elif op in _CALLS:
            out = f"{_CALLS[op]}({', '.join(deps)})"
        elif op == ca.OP_NEG:
            out = f"(-{deps[0]})"
        elif op == ca.OP_SQ:
            out = f"({deps[0]}**2)"
        elif op == ca.OP_TWICE:
            out = f"(2*{deps[0]})"
        elif op == ca.OP_INV:
            out = f"(1/{deps[0]})"
        elif op == ca.OP_NOT:
            out = f"(not {deps[0]})"
        elif op == ca.OP_IF_ELSE_ZERO:
            out = f"({deps[1]} if {deps[0]} else 0)"
        else:
            raise ModelError(f"expression '{expr}' uses a CasADi operation (code {op}) "
                             "that model files cannot express")
    memo[key] = out
    return out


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
            text = _print_sx(sx, {})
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
