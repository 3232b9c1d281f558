"""Fuzzing model files (issue 11): TOML and JSON text, valid and mutated, read and simulated.
The outcome is always a trajectory, a ModelError or a SimulationError, never another
exception, within a time and memory bound.

CI runs a derandomised few hundred examples; by hand, with the outcome counts printed:

    FUZZ_EXAMPLES=10000 python -m pytest tests/test_fuzz_files.py -p no:cacheprovider -s
"""

from __future__ import annotations

import json
import os
import resource
import time
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hybrid
from hybrid import ModelError, SimulationError

ROOT = Path(__file__).resolve().parents[1]
SEEDS = {name: hybrid.load(ROOT / "models" / f"{name}.toml") for name in ("thermostat", "bouncing_ball")}
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))
SECONDS = 20.0           # per example: read, build and a short run
MEGABYTES = 3000         # peak resident size of the test process
OUTCOMES: Counter = Counter()

ODD_TEXT = ["", " ", "x", "t", "1e400", "nan", "-inf", "9" * 400, "\x1b[31m", "\u202e", "\uff58", "\x00", "a" * 5000,
            "(" * 80, "x <=", "x <= 0 and", "__import__('os')", "lambda: 0", "x if x else", "sqrt(-1)", "log(0)",
            "1/0", "x**1e10", "min()", "argmin(x)", "c[99]", "k == 1.5"]
ODD_VALUES = [None, True, -1, 0, 10 ** 400, 1e308, -1e308, 0.5, [], {}, [1, [2, [3]]], {"a": {"b": {}}}, "x", 2 ** 63]


def _paths(value, prefix=()):
    """Every (path, value) of a JSON document, iteratively."""
    stack, out = [(prefix, value)], []
    while stack:
        path, item = stack.pop()
        out.append((path, item))
        if isinstance(item, dict):
            stack.extend((path + (k,), v) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((path + (k,), v) for k, v in enumerate(item))
    return out


def _set(document, path, value):
    if not path:
        return value
    target = document
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return document


def _copy(value):
    """A fresh copy: the strategy edits what it inserts, and must not edit the constants."""
    return json.loads(json.dumps(value))


@st.composite
def model_files(draw):
    """(suffix, bytes): a shipped model dumped as TOML or JSON, mutated by zero or more of:
    a value replaced (odd text, odd numbers, odd types), a key removed or added, a list
    element duplicated, bytes flipped, inserted or deleted, the text truncated."""
    seed = SEEDS[draw(st.sampled_from(sorted(SEEDS)))]
    kind = draw(st.sampled_from(["toml", "json"]))
    document = json.loads(hybrid.dumps(seed, "json"))
    for _ in range(draw(st.integers(0, 3))):
        paths = _paths(document)
        path, item = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["text", "value", "drop", "add", "duplicate"]))
        if action == "text":
            document = _set(document, path, draw(st.sampled_from(ODD_TEXT)) if draw(st.booleans())
                            else draw(st.text(max_size=30)))
        elif action == "value":
            document = _set(document, path, _copy(draw(st.sampled_from(ODD_VALUES))))
        elif action == "drop" and path and isinstance(item, (dict, list, str, int, float)):
            parent = document
            for key in path[:-1]:
                parent = parent[key]
            del parent[path[-1]]
        elif action == "add" and isinstance(item, dict):
            item[draw(st.sampled_from(["foreach", "terminal", "priority", "label", "events", "zz", "\x1b", "modes"]))] = \
                _copy(draw(st.sampled_from(ODD_VALUES + ODD_TEXT[:6])))
        elif action == "duplicate" and isinstance(item, list) and item:
            item.append(json.loads(json.dumps(item[0])))
    try:
        if kind == "json":
            data = json.dumps(document).encode()
        else:
            import tomli_w

            data = tomli_w.dumps(document).encode()
    except (TypeError, ValueError, AttributeError):  # TOML has no null nor a top-level non-table: JSON then
        kind, data = "json", json.dumps(document).encode()
    for _ in range(draw(st.integers(0, 2))):
        if not data:
            break
        position = draw(st.integers(0, len(data) - 1))
        edit = draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
        if edit == "flip":
            data = data[:position] + bytes([data[position] ^ (1 << draw(st.integers(0, 7)))]) + data[position + 1:]
        elif edit == "insert":
            data = data[:position] + draw(st.sampled_from([b"[", b"{", b'"', b"\xff", b"\n", b".", b"=", b"9" * 50])) + \
                data[position:]
        elif edit == "delete":
            data = data[:position] + data[position + 1:]
        else:
            data = data[:position]
    return kind, data


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
@given(model_files())
def test_model_files_end_in_a_trajectory_or_a_model_or_simulation_error(tmp_path_factory, case):
    kind, data = case
    path = tmp_path_factory.mktemp("fuzz") / f"m.{kind}"
    path.write_bytes(data)
    started = time.monotonic()
    try:
        model = hybrid.load(path)
        hybrid.simulate(model, 2.0, max_jumps=200, max_steps=20_000, time_limit=SECONDS / 2)
        OUTCOMES["trajectory"] += 1
    except ModelError as exc:
        assert str(exc) and "\n" not in str(exc).strip(), str(exc)
        OUTCOMES["ModelError"] += 1
    except SimulationError as exc:
        assert str(exc)
        OUTCOMES["SimulationError"] += 1
    elapsed = time.monotonic() - started
    assert elapsed < SECONDS, f"{elapsed:.1f} s on {data[:200]!r}"
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
    assert peak < MEGABYTES, f"{peak:.0f} MB"


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    print(f"\nfuzzed model files: {sum(OUTCOMES.values())} examples, {dict(OUTCOMES)}")
