"""What the plain fields of a model may hold, checked where a model is built: names
(ASCII identifiers), labels (printable text), counts of modes and transitions, parameter
values (finite floats or arrays of them) and priorities.  Every refusal is a one-line
ModelError naming the field; hybrid.limits holds the sizes."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Union

from . import limits
from .errors import ModelError

ParamValue = Union[float, tuple]


def param_value(name: str, value: Any) -> ParamValue:
    where = f"parameter '{name}'"
    if value is None:
        raise ModelError(f"{where} has no value")
    if isinstance(value, bool):
        raise ModelError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, (int, float)) or hasattr(value, "__float__") and not isinstance(value, (str, bytes)) \
            and not hasattr(value, "__len__"):
        return _finite(value, where)
    if isinstance(value, (str, bytes, Mapping)):
        raise ModelError(f"{where}: expected a number or a list of numbers, got {value!r}")
    try:
        items = list(value)
    except TypeError:
        raise ModelError(f"{where}: expected a number or a list of numbers, got {value!r}") from None
    out = []
    for k, item in enumerate(items):
        if item is None or isinstance(item, (bool, str, bytes)):
            raise ModelError(f"{where}[{k}]: expected a number, got {limits.shown(repr(item))}")
        out.append(_finite(item, f"{where}[{k}]"))
    return tuple(out)


def _finite(value: Any, where: str) -> float:
    try:
        number = float(value)
    except (OverflowError, ValueError, TypeError):
        raise ModelError(f"{where}: {limits.shown(repr(value))} is not a number a float can hold") from None
    if not math.isfinite(number):
        raise ModelError(f"{where}: value {number} is not finite")
    return number


MAX_PRIORITY = 2 ** 31 - 1


def check_count(items: Any, what: str, limit: int) -> None:
    """At most ``limit`` modes or transitions, checked before any of them is built."""
    try:
        n = len(items)
    except TypeError:
        raise ModelError(f"{what}: expected a list, got {limits.shown(repr(items))}") from None
    if n > limit:
        raise ModelError(f"{what}: {n} of them, more than the {limit} an automaton may have (hybrid.limits)")


def label_text(value: Any, what: str) -> str:
    """A mode name, label or automaton name: non-empty text without control characters (an
    ANSI escape in a name would reach every terminal that prints it), at most
    MAX_NAME_CHARS long."""
    if not isinstance(value, str) or not value:
        raise ModelError(f"{what} must be a non-empty string, got {limits.shown(repr(value))}")
    if len(value) > limits.MAX_NAME_CHARS:
        raise ModelError(f"{what} '{limits.shown(value)}' is longer than {limits.MAX_NAME_CHARS} characters")
    if not value.isprintable():
        raise ModelError(f"{what} '{limits.shown(value)}' holds control characters")
    return value


def identifier(name: str, what: str) -> str:
    """A state, parameter, output or index name: an ASCII identifier.  Python would read a
    full-width 'ｘ' as 'x' (NFKC), so non-ASCII names are refused rather than merged."""
    if not isinstance(name, str) or not name.isascii() or not name.isidentifier() or len(name) > limits.MAX_NAME_CHARS:
        shown = limits.shown(name if isinstance(name, str) else repr(name))
        hint = " (only ASCII letters, digits and _)" if isinstance(name, str) and not name.isascii() else ""
        raise ModelError(f"{what} name '{shown}' is not usable: not an identifier{hint}")
    return name


def name_list(values: Sequence[str], where: str) -> tuple[str, ...]:
    if isinstance(values, str):
        raise ModelError(f"{where}: expected a list of names, got the string {limits.shown(repr(values))}")
    if not isinstance(values, (Sequence, set, frozenset)) or isinstance(values, Mapping):
        raise ModelError(f"{where}: expected a list of names, got {limits.shown(repr(values))}")
    out = tuple(values)
    for v in out:
        if not isinstance(v, str):
            raise ModelError(f"{where}: expected names, got {limits.shown(repr(v))}")
        identifier(v, where.rstrip("s") if where == "states" else "discrete state")
    if len(set(out)) != len(out):
        dup = sorted({v for v in out if out.count(v) > 1})
        raise ModelError(f"{where}: duplicate name(s) {', '.join(dup)}")
    return out
