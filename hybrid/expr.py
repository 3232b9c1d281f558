"""Expressions: whitelisted parsing of text into CasADi SX, and SX back to text.

CasADi SX is the one symbolic representation of the library.  A model keeps
each expression as *text* (that is what a model file holds and what makes the
TOML/JSON round trip exact); expressions built from CasADi symbols in Python
are printed to the same text grammar.  Text is parsed with :mod:`ast` and a
whitelist; nothing is ever evaluated by Python.

Numeric expressions become ``casadi.SX`` scalars.  Boolean conditions (guards
and invariants) become a small tree of relation atoms joined by
``and``/``or``/``not`` (hybrid.conditions), which the simulator needs in that
form: every relation is one zero-crossing function.

>>> import casadi as ca
>>> x, v = symbols("x v")
>>> to_text(-0.8 * v)
'(-0.8)*v'
>>> scope = Scope(names={"x": x, "v": v})
>>> cond = parse("x <= 0 and v < 0", scope, where="guard")
>>> from hybrid.conditions import relations
>>> [str(r.g) for r in relations(cond)]
['x', 'v']
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Union

import casadi as ca
import numpy as np

from . import tables
from .errors import ModelError
from .grammar import parse_expression
from .limits import MAX_EXPRESSION_CHARS, MAX_NUMBER, excerpt, shown
from .conditions import And, BoolExpr, Const, IfElse, Not, Or, Relation, is_bool
from .printing import to_text  # noqa: F401  (part of this module's interface: SX back to text)

#: Functions a model expression may call, with their arity (None: two or more).
FUNCTIONS: dict[str, int | None] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1,
    "atan2": 2, "sinh": 1, "cosh": 1, "tanh": 1, "exp": 1, "log": 1,
    "sqrt": 1, "abs": 1, "sign": 1, "floor": 1, "ceil": 1,
    "min": None, "max": None, "hypot": 2,
    # Reductions over an array (a parameter array or an output family):
    "sum": 1, "argmin": 1, "argmax": 1,
    # Lookup tables, linear (CasADi's interpolant): interp(grid, values, x) and
    # interp2(grid_x, grid_y, values, x, y), the grids and values arrays.
    **tables.ARITY,
}
REDUCTIONS = frozenset({"min", "max", "sum", "argmin", "argmax"})
#: Names with a fixed meaning in every expression.
CONSTANTS: dict[str, float] = {"pi": math.pi}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | {"t", "True", "False", "and", "or", "not", "if", "else"}

_UNARY_SX: dict[str, Callable[[ca.SX], ca.SX]] = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin,
    "acos": ca.acos, "atan": ca.atan, "sinh": ca.sinh, "cosh": ca.cosh,
    "tanh": ca.tanh, "exp": ca.exp, "log": ca.log, "sqrt": ca.sqrt,
    "abs": ca.fabs, "sign": ca.sign, "floor": ca.floor, "ceil": ca.ceil,
}


def symbols(names: str | Sequence[str]) -> tuple[ca.SX, ...]:
    """CasADi symbols to build expressions in Python.

    >>> x, v = symbols("x v")
    >>> str(x * v)
    '(x*v)'
    """
    if isinstance(names, str):
        names = names.replace(",", " ").split()
    return tuple(ca.SX.sym(name) for name in names)


# ------------------------------------------------------------------ parsing

#: What :func:`parse` gives: a number (SX) or a condition.
Parsed = Union[ca.SX, Relation, And, Or, Not, Const, IfElse]


@dataclass
class Scope:
    """What the names of an expression mean.

    ``names`` maps a scalar name to its SX (states, scalar parameters, ``t``,
    outputs, family indices); ``arrays`` maps a parameter-array name to its
    element symbols, which expressions index as ``name[expr]``.
    """

    names: Mapping[str, ca.SX]
    arrays: Mapping[str, Sequence[ca.SX]] = field(default_factory=dict)
    #: the arrays read as lookup-table grids (hybrid.tables), collected while parsing
    grids: set = field(default_factory=set)
    # Cache so that `h[i]` written many times is one shared SX node.
    _selects: dict[tuple[str, str], ca.SX] = field(default_factory=dict)


class _Parser:
    def __init__(self, text: str, scope: Scope, where: str) -> None:
        self.text = text
        self.scope = scope
        self.where = where

    def fail(self, node: ast.AST | None, problem: str) -> ModelError:
        if node is not None and hasattr(node, "col_offset"):
            # the nodes come from hybrid.grammar: offsets into the one-line text (ast's own
            # get_source_segment is quadratic in the line's length)
            piece = self.text[node.col_offset:getattr(node, "end_col_offset", None) or len(self.text)]
            return ModelError(
                f"{self.where}: {problem}: '{shown(piece)}' at column {node.col_offset + 1} "
                f"of expression '{excerpt(self.text, node.col_offset + 1)}'"
            )
        return ModelError(f"{self.where}: {problem} in expression '{excerpt(self.text, 1)}'")

    def numeric(self, node: ast.AST, what: str = "a number") -> ca.SX:
        value = self.visit(node)
        if is_bool(value):
            raise self.fail(node, f"a condition is used where {what} is expected "
                                  "(write 'a if condition else b')")
        return value

    def boolean(self, node: ast.AST) -> BoolExpr:
        value = self.visit(node)
        if not is_bool(value):
            raise self.fail(node, "a number is used where a condition is expected")
        return value

    def visit(self, node: ast.AST) -> Parsed:
        if isinstance(node, ast.Expression):
            return self.visit(node.body)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool):
                return Const(node.value)
            if isinstance(node.value, (int, float)):
                if isinstance(node.value, int) and abs(node.value) > MAX_NUMBER:
                    raise self.fail(node, "a number too large for a float")
                if not math.isfinite(float(node.value)):
                    raise self.fail(node, "non-finite constant")
                return ca.SX(float(node.value))
            raise self.fail(node, f"constants of type {type(node.value).__name__} are not allowed")
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            # a + b + ... + z is a left-nested chain as long as the sum: walk it in a loop
            chain = []
            while isinstance(node, ast.BinOp):
                chain.append(node)
                node = node.left
            value = self.numeric(node)
            for link in reversed(chain):
                value = self.binary(link, value, self.numeric(link.right))
            return value
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                return Not(self.boolean(node.operand))
            if isinstance(node.op, ast.USub):
                return -self.numeric(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self.numeric(node.operand)
            raise self.fail(node, "operator '~' is not allowed")
        if isinstance(node, ast.BoolOp):
            items = tuple(self.boolean(v) for v in node.values)
            return And(items) if isinstance(node.op, ast.And) else Or(items)
        if isinstance(node, ast.Compare):
            return self.compare(node)
        if isinstance(node, ast.IfExp):
            cond = self.boolean(node.test)
            then = self.visit(node.body)
            other = self.visit(node.orelse)
            if is_bool(then) and is_bool(other):
                return IfElse(cond, then, other)
            if is_bool(then) or is_bool(other):
                raise self.fail(node, "both branches of 'a if c else b' must be numbers, or both conditions")
            return ca.if_else(cond.to_sx(), then, other)
        if isinstance(node, ast.Call):
            return self.call(node)
        if isinstance(node, ast.Subscript):
            return self.subscript(node)
        if isinstance(node, ast.Attribute):
            raise self.fail(node, "attribute access is not allowed")
        if isinstance(node, ast.Lambda):
            raise self.fail(node, "lambda is not allowed")
        raise self.fail(node, f"{type(node).__name__} is not allowed")

    def binary(self, node: ast.BinOp, left: ca.SX, right: ca.SX) -> ca.SX:
        op = type(node.op)
        if op is ast.Add:
            return left + right
        if op is ast.Sub:
            return left - right
        if op is ast.Mult:
            return left * right
        if op is ast.Div:
            return left / right
        if op is ast.Pow:
            return left ** right
        raise self.fail(node, f"operator '{_OP_NAMES.get(op, op.__name__)}' is not allowed")

    def name(self, node: ast.Name) -> ca.SX:
        key = node.id
        if key in self.scope.names:
            return self.scope.names[key]
        if key in CONSTANTS:
            return ca.SX(CONSTANTS[key])
        if key in self.scope.arrays:
            raise self.fail(node, f"array '{key}' must be indexed, as {key}[i], or reduced, as min({key})")
        if key in FUNCTIONS:
            raise self.fail(node, f"function '{key}' must be called")
        raise self.fail(node, "unknown name")

    def compare(self, node: ast.Compare) -> BoolExpr:
        parts: list[BoolExpr] = []
        left_node = node.left
        left = self.numeric(left_node, "a number on each side of a comparison")
        for op, right_node in zip(node.ops, node.comparators):
            right = self.numeric(right_node, "a number on each side of a comparison")
            text = self.text[node.col_offset:node.end_col_offset] or self.text
            magnitude = ca.fabs(left) + ca.fabs(right)
            if isinstance(op, ast.Lt):
                parts.append(Relation(left - right, "lt", text, left < right, magnitude))
            elif isinstance(op, ast.LtE):
                parts.append(Relation(left - right, "le", text, left <= right, magnitude))
            elif isinstance(op, ast.Gt):
                parts.append(Relation(right - left, "lt", text, left > right, magnitude))
            elif isinstance(op, ast.GtE):
                parts.append(Relation(right - left, "le", text, left >= right, magnitude))
            elif isinstance(op, ast.Eq):
                parts.append(Relation(left - right, "eq", text, left == right, magnitude))
            elif isinstance(op, ast.NotEq):
                parts.append(Relation(left - right, "ne", text, left != right, magnitude))
            else:
                raise self.fail(node, f"comparison '{type(op).__name__}' is not allowed")
            left = right
        return parts[0] if len(parts) == 1 else And(tuple(parts))

    def call(self, node: ast.Call) -> ca.SX:
        if not isinstance(node.func, ast.Name):
            raise self.fail(node.func, "only the whitelisted functions may be called")
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise self.fail(node.func, f"call of '{fname}' is not allowed (allowed: {', '.join(sorted(FUNCTIONS))})")
        if node.keywords:
            raise self.fail(node, "keyword arguments are not allowed")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(node, "starred arguments are not allowed")
        if fname in REDUCTIONS and any(isinstance(a, ast.Name) and a.id in self.scope.arrays for a in node.args):
            return self.reduce(node, fname)
        if fname in ("sum", "argmin", "argmax"):
            raise self.fail(node, f"'{fname}' takes one array (a parameter array or an output family)")
        if fname in tables.TABLE_ARRAYS:
            return self.table(node, fname)
        arity = FUNCTIONS[fname]
        if arity is None and len(node.args) < 2:
            raise self.fail(node, f"'{fname}' takes two or more arguments")
        if arity is not None and len(node.args) != arity:
            raise self.fail(node, f"'{fname}' takes {arity} argument{'s' if arity > 1 else ''}")
        args = [self.numeric(a) for a in node.args]
        if fname in _UNARY_SX:
            return _UNARY_SX[fname](args[0])
        if fname == "atan2":
            return ca.atan2(args[0], args[1])
        if fname == "hypot":
            return ca.hypot(args[0], args[1])
        fold = ca.fmin if fname == "min" else ca.fmax
        out = args[0]
        for a in args[1:]:
            out = fold(out, a)
        return out

    def table(self, node: ast.Call, fname: str) -> ca.SX:
        """A lookup table (hybrid.tables): its grids and values must be arrays."""
        n_arrays = tables.TABLE_ARRAYS[fname]
        if len(node.args) != tables.ARITY[fname]:
            raise self.fail(node, f"'{fname}' takes {tables.ARITY[fname]} arguments: {tables.USAGE[fname]}")
        names = []
        for a in node.args[:n_arrays]:
            if not (isinstance(a, ast.Name) and a.id in self.scope.arrays):
                raise self.fail(a, f"the grids and values of '{fname}' are parameter arrays")
            names.append(a.id)
        grids = [list(self.scope.arrays[n]) for n in names[:-1]]
        values = list(self.scope.arrays[names[-1]])
        problem = tables.shape_problem(fname, grids, values)
        if problem:
            raise self.fail(node, problem)
        self.scope.grids.update(names[:-1])
        return tables.lookup(grids, values, [self.numeric(a) for a in node.args[n_arrays:]])

    def reduce(self, node: ast.Call, fname: str) -> ca.SX:
        """min/max over arrays and numbers; sum, argmin, argmax over one array."""
        values: list[ca.SX] = []
        for a in node.args:
            if isinstance(a, ast.Name) and a.id in self.scope.arrays:
                values.extend(self.scope.arrays[a.id])
            elif fname in ("min", "max"):
                values.append(self.numeric(a))
            else:
                raise self.fail(node, f"'{fname}' takes one array")
        if fname in ("sum", "argmin", "argmax") and len(node.args) != 1:
            raise self.fail(node, f"'{fname}' takes one array")
        if fname == "sum":
            out = ca.SX(0.0)
            for v in values:
                out = out + v
            return out
        if not values:
            if fname in ("argmin", "argmax"):
                return ca.SX(-1.0)  # no element
            raise self.fail(node, f"'{fname}' of an empty array (add a number: {fname}(array, default))")
        if fname in ("min", "max"):
            fold = ca.fmin if fname == "min" else ca.fmax
            out = values[0]
            for v in values[1:]:
                out = fold(out, v)
            return out
        best, where = values[0], ca.SX(0.0)
        for k, v in enumerate(values[1:], start=1):
            better = v < best if fname == "argmin" else v > best
            where = ca.if_else(better, float(k), where)
            best = ca.if_else(better, v, best)
        return where

    def subscript(self, node: ast.Subscript) -> ca.SX:
        if not isinstance(node.value, ast.Name) or node.value.id not in self.scope.arrays:
            raise self.fail(node, "only parameter arrays and output families may be subscripted")
        if isinstance(node.slice, (ast.Slice, ast.Tuple)):
            raise self.fail(node, "a parameter array takes one index")
        array_name = node.value.id
        elements = self.scope.arrays[array_name]
        index = self.numeric(node.slice, "an index")
        if index.is_constant():
            value = float(index)  # a constant SX converts directly (ca.evalf: 25 times slower)
            k = int(round(value))
            if abs(value - k) > 1e-12 or not 0 <= k < len(elements):
                raise self.fail(node, f"index {value:g} is outside 0..{len(elements) - 1} of '{array_name}'")
            return elements[k]
        key = (array_name, str(index))
        if key not in self.scope._selects:
            # A symbolic index (a discrete state): the element whose position equals
            # the index, NaN outside the array so that a bad index cannot pass silently.
            picked = ca.SX(0.0)
            in_range = ca.SX(0.0)
            for k, element in enumerate(elements):
                hit = index == k
                picked = picked + ca.if_else(hit, element, 0.0)
                in_range = in_range + hit
            self.scope._selects[key] = ca.if_else(in_range > 0, picked, np.nan)
        return self.scope._selects[key]


_OP_NAMES = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitAnd: "&",
             ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}


def parse(text: str, scope: Scope, where: str) -> Parsed:
    """Parse ``text`` into an SX (a number) or a condition tree.

    Raises :class:`ModelError` naming ``where``, the offending piece and its
    column for anything outside the whitelist.
    """
    if not isinstance(text, str):
        raise ModelError(f"{where}: expected an expression as text, got {type(text).__name__}")
    if not text.strip():
        raise ModelError(f"{where}: empty expression")
    if len(text) > MAX_EXPRESSION_CHARS:
        raise ModelError(f"{where}: an expression of {len(text)} characters, more than {MAX_EXPRESSION_CHARS}")
    if not text.isascii():
        # Python reads identifiers NFKC-normalised: a full-width 'ｘ' would silently be 'x'.
        column = next(k for k, c in enumerate(text) if not c.isascii()) + 1
        raise ModelError(f"{where}: the character {shown(text[column - 1])!r} (U+{ord(text[column - 1]):04X}) at "
                         f"column {column} of expression '{excerpt(text, column)}': expressions are ASCII")
    text = text.strip()
    tree = parse_expression(text, where)
    parser = _Parser(text, scope, where)
    return parser.visit(tree)


def parse_number(text: str, scope: Scope, where: str) -> ca.SX:
    value = parse(text, scope, where)
    if is_bool(value):
        raise ModelError(f"{where}: expected a number, got the condition '{text}'")
    return value


def parse_condition(text: str, scope: Scope, where: str) -> BoolExpr:
    value = parse(text, scope, where)
    if not is_bool(value):
        raise ModelError(f"{where}: '{text}' is not a boolean condition (a guard or "
                         "invariant needs a comparison such as 'x <= 0')")
    return value
