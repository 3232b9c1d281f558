"""Limits on what a model file may ask for, checked before any work (docs/dsl.md, "Limits").

A model file is data from anywhere: a few lines must not be able to take gigabytes or hours.
Each limit is a module constant, and exceeding one is a one-line :class:`ModelError` naming
the file, the key or line, and the limit.

* ``MAX_FILE_BYTES``: the size of a model file (a regular file: not a FIFO, a device such
  as ``/dev/zero``, or a directory);
* ``MAX_NESTING``: tables and arrays inside one another, and the parts of a dotted TOML key
  (the standard library's readers recurse, or grow quadratically, on deeper ones);
* ``MAX_NUMBER``: the magnitude of a number (it must be a finite float) and, for integers,
  ``MAX_INTEGER_DIGITS`` digits;
* ``MAX_MODES``, ``MAX_TRANSITIONS`` (after families are expanded), ``MAX_FAMILY`` (the
  elements of one family), ``MAX_RELATIONS`` (per mode) and ``MAX_EXPRESSION_CHARS``.

The readers here are the standard library's (``tomllib``, ``json``); the scan before them is
written by hand because no library bounds their cost: it only tracks strings, comments and
brackets to measure nesting, it does not parse.
"""

from __future__ import annotations

import json
import math
import os
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import ModelError

MAX_FILE_BYTES = 16 * 2 ** 20
MAX_NESTING = 64
MAX_NUMBER = 1.7976931348623157e308
MAX_INTEGER_DIGITS = 309
MAX_MODES = 5_000
MAX_TRANSITIONS = 50_000
MAX_FAMILY = 20_000
MAX_RELATIONS = 20_000
MAX_EXPRESSION_CHARS = 4 * 2 ** 20
MAX_NAME_CHARS = 200


def shown(text: str, limit: int = 60) -> str:
    """``text`` for an error message: control characters escaped, cut to ``limit``."""
    cut = len(text) > limit
    text = text[:limit]
    safe = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)
    return safe[: limit - 3] + "..." if cut or len(safe) > limit else safe


def excerpt(text: str, column: int, width: int = 30) -> str:
    """The piece of ``text`` around ``column`` (1-based), cut with an ellipsis on each side
    it was cut, control characters escaped: an error on a 1 MB line quotes a few dozen
    characters, not the line."""
    start = max(0, column - 1 - width)
    stop = min(len(text), column - 1 + width)
    piece = shown(text[start:stop], limit=4 * width)
    return ("..." if start > 0 else "") + piece + ("..." if stop < len(text) else "")


def read_text(path: Path) -> str:
    """The text of a model file: a regular file of at most MAX_FILE_BYTES, in UTF-8."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = ("a directory" if stat.S_ISDIR(info.st_mode) else "a FIFO" if stat.S_ISFIFO(info.st_mode)
                else "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else "not a file")
        raise ModelError(f"{path}: is {kind}, not a regular file")
    if info.st_size > MAX_FILE_BYTES:
        raise ModelError(f"{path}: {info.st_size} bytes, more than the {MAX_FILE_BYTES} a model file may have")
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror}") from None
    if len(data) > MAX_FILE_BYTES:  # grew while being read
        raise ModelError(f"{path}: more than the {MAX_FILE_BYTES} bytes a model file may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ModelError(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}); model files "
                         f"are UTF-8") from None


def _position(text: str, index: int) -> str:
    line = text.count("\n", 0, index) + 1
    return f"line {line}, column {index - (text.rfind(chr(10), 0, index) + 1) + 1}"


def scan_json(text: str, where: str) -> None:
    """Nesting of JSON text at most MAX_NESTING (outside strings)."""
    depth, inside, escape = 0, False, False
    for index, char in enumerate(text):
        if inside:
            if escape:
                escape = False
            elif char == "\\":
                escape = True
            elif char == '"':
                inside = False
        elif char == '"':
            inside = True
        elif char in "[{":
            depth += 1
            if depth > MAX_NESTING:
                raise ModelError(f"{where}: nested more than {MAX_NESTING} deep at {_position(text, index)}")
        elif char in "]}":
            depth -= 1


def scan_toml(text: str, where: str) -> None:
    """Nesting of brackets and parts of dotted keys of TOML text at most MAX_NESTING
    (outside strings and comments)."""
    depth = dots = 0
    in_key = True  # at the start of a line, after '{' or ',' in an inline table, in a [header]
    quote = ""
    index, n = 0, len(text)
    while index < n:
        char = text[index]
        if quote:
            if quote in ('"""', "'''"):
                if text.startswith(quote, index):
                    index += 3
                    quote = ""
                    continue
            elif char == "\n":
                quote = ""  # an unterminated string: tomllib reports it
            elif char == quote:
                quote = ""
            if char == "\\" and quote in ('"', '"""'):
                index += 2
                continue
            index += 1
            continue
        if char in "\"'":
            quote = text[index:index + 3] if text.startswith(char * 3, index) else char
            index += len(quote)
            continue
        if char == "#":
            end = text.find("\n", index)
            index = n if end < 0 else end
            continue
        if char == "\n":
            if depth == 0:
                in_key, dots = True, 0
        elif char == "=":
            in_key, dots = False, 0
        elif char == "." and in_key:
            dots += 1
            if dots >= MAX_NESTING:
                raise ModelError(f"{where}: a dotted key of more than {MAX_NESTING} parts at {_position(text, index)}")
        elif char in "[{":
            if not (in_key and char == "["):
                depth += 1
                if depth > MAX_NESTING:
                    raise ModelError(f"{where}: nested more than {MAX_NESTING} deep at {_position(text, index)}")
                if char == "{":
                    in_key, dots = True, 0
        elif char in "]}":
            if not in_key or char == "}":
                depth = max(0, depth - 1)
        elif char == "," and depth:
            in_key, dots = True, 0
        index += 1


def reject_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object hook: a key given twice is an error (as in TOML), not "the last wins"."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ModelError(f"the key {shown(key)!r} appears twice in one object")
        out[key] = value
    return out


def json_loads(text: str) -> Any:
    return json.loads(text, object_pairs_hook=reject_duplicates, parse_constant=_no_constant)


def _no_constant(name: str) -> float:
    raise ModelError(f"{name} is not a number a model file may hold")


def check_data(data: Any, where: str) -> None:
    """Every number finite and within MAX_NUMBER, every integer of at most
    MAX_INTEGER_DIGITS digits, nesting within MAX_NESTING (iteratively: the data may
    come from Python rather than a file)."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, key, depth = stack.pop()
        if depth > MAX_NESTING:
            raise ModelError(f"{where}: {key or 'the data'}: nested more than {MAX_NESTING} deep")
        if isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        if isinstance(value, int):
            if abs(value) >= 10 ** MAX_INTEGER_DIGITS:  # 10**309 > the largest float
                digits = len(str(abs(value))) if abs(value) < 10 ** 4000 else "over 4000"  # str() stops at 4300
                raise ModelError(f"{where}: {key or 'a value'}: an integer of {digits} digits, too large for a float")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise ModelError(f"{where}: {key or 'a value'}: {value} is not a finite number")
        elif isinstance(value, Mapping):
            for name, item in value.items():
                stack.append((item, f"{key}.{shown(str(name))}" if key else shown(str(name)), depth + 1))
        elif isinstance(value, (list, tuple)):
            for k, item in enumerate(value):
                stack.append((item, f"{key}[{k}]", depth + 1))
