"""Hostile model files and expressions (issue 11, items 7-10): every one is a one-line
ModelError naming the file and the key or line, within a bounded time and memory, never a
traceback, a hang or gigabytes; nothing in a file is executed.

Each case was reproduced on the commit before this work (af46626): tracebacks
(OverflowError, UnicodeDecodeError, RecursionError, TypeError, MemoryError), a hang (FIFO),
minutes (10,000 modes), or silently accepted misreadings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hybrid
from hybrid import ModelError, limits

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "models" / "thermostat.toml").read_text()


def write(tmp_path, name: str, text: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def rejected(path: Path, *fragments: str, seconds: float = 10.0) -> str:
    started = time.monotonic()
    with pytest.raises(ModelError) as info:
        hybrid.load(path)
    message = str(info.value)
    assert time.monotonic() - started < seconds, f"took {time.monotonic() - started:.1f} s"
    assert "\n" not in message and len(message) < 400, message
    assert message.startswith(f"{path}:"), message
    for fragment in fragments:
        assert fragment in message, message
    return message


# ------------------------------------------------------------------ 7. bounded cost
def test_a_family_of_a_billion_is_refused_before_any_work(tmp_path):
    text = BASE.replace('label = "switch on"', 'label = "switch on"\nforeach = { j = 1000000000 }')
    rejected(write(tmp_path, "m.toml", text), "a family of 1000000000 elements", str(limits.MAX_FAMILY), seconds=3)


def test_a_long_dotted_key_is_refused_before_tomllib_reads_it(tmp_path):
    text = BASE + "\n[extra]\n" + "a." * 100_000 + "b = 1\n"
    rejected(write(tmp_path, "m.toml", text), "a dotted key of more than 64 parts", "line 42", seconds=3)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX")
def test_devices_fifos_and_directories_are_not_read(tmp_path):
    os.symlink("/dev/zero", tmp_path / "zero.toml")
    rejected(tmp_path / "zero.toml", "is a device, not a regular file", seconds=2)
    os.mkfifo(tmp_path / "fifo.toml")
    rejected(tmp_path / "fifo.toml", "is a FIFO, not a regular file", seconds=2)
    (tmp_path / "dir.toml").mkdir()
    rejected(tmp_path / "dir.toml", "is a directory", seconds=2)


def test_a_file_larger_than_the_limit_is_refused_unread(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_FILE_BYTES", 1000)
    rejected(write(tmp_path, "m.toml", BASE + "#" * 2000 + "\n"), "more than the 1000 a model file may have")


def test_too_many_modes_are_refused_before_any_is_built(tmp_path):
    modes = "".join(f'\n[[modes]]\nname = "m{k}"\nflow = {{ x = "1" }}\n' for k in range(limits.MAX_MODES + 1))
    text = 'name = "big"\nstates = ["x"]\n[initial]\nmode = "m0"\nstate = { x = 0.0 }\n' + modes
    rejected(write(tmp_path, "m.toml", text), f"{limits.MAX_MODES + 1} of them", seconds=5)


def test_families_expanding_past_the_transition_limit_are_refused(monkeypatch):
    monkeypatch.setattr(limits, "MAX_TRANSITIONS", 50)
    with pytest.raises(ModelError, match="60 transitions once the families are expanded"):
        hybrid.Automaton(name="f", states=["x"], discrete=["k"], params={}, modes=[hybrid.Mode("m", {"x": "1"})],
                         transitions=[hybrid.Transition("m", "m", "x >= j and k == j", {"k": "j + 1"}, foreach={"j": 30}),
                                      hybrid.Transition("m", "m", "x <= -j", foreach={"j": 30})],
                         initial={"mode": "m", "state": {"x": 0.0, "k": 0}})


def family(n: int) -> hybrid.Automaton:
    return hybrid.Automaton(name="f", states=["x"], discrete=["k"], params={"c": tuple(float(i) for i in range(n))},
                            modes=[hybrid.Mode("m", {"x": "1"})],
                            transitions=[hybrid.Transition("m", "m", "x >= c[j] and k == j", {"k": "j + 1"},
                                                           label="pass", foreach={"j": "c"})],
                            initial={"mode": "m", "state": {"x": 0.0, "k": 0}})


def test_a_family_of_a_thousand_transitions_builds_and_runs():
    """1,000 transitions: measured 0.9 s to build and run (29.5 s before this work);
    docs/performance.md has the curve (benchmarks/families.py)."""
    traj = hybrid.simulate(family(1000), 5.5)
    assert [jp.t for jp in traj.jumps] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0, 5.0], abs=1e-9)
    assert traj.x[-1][1] == 6


# ------------------------------------------------------------------ 8. long expressions
@pytest.mark.parametrize("terms", [500, 10_000, pytest.param(100_000, marks=pytest.mark.slow)])
def test_long_sums_parse_and_simulate(tmp_path, terms):
    """A sum of 100,000 terms (the issue's 500-term sum was a RecursionError; 10,000 is past any
    recursion limit in the default run, 100,000 takes half a minute and runs with --run-slow)."""
    total = " + ".join(["x"] * terms)
    text = BASE.replace('flow = { x = "a*(T_heat - x)" }', f'flow = {{ x = "a*(T_heat - x) + 1e-9*({total}) - 1e-9*{terms}*x" }}')
    model = hybrid.load(write(tmp_path, "m.toml", text))
    reference = hybrid.simulate(hybrid.load(ROOT / "models" / "thermostat.toml"), 60.0)
    traj = hybrid.simulate(model, 60.0)
    assert [jp.t for jp in traj.jumps] == pytest.approx([jp.t for jp in reference.jumps], rel=1e-9)


def test_deeper_nesting_than_supported_is_one_line(tmp_path):
    deep = "(" * 100 + "x" + ")" * 100
    text = BASE.replace('invariant = "x <= high"', f'invariant = "{deep} <= high"')
    rejected(write(tmp_path, "m.toml", text), "nested more than 64 deep", "syntax error at column")
    chain = "-" * 100 + "x"
    rejected(write(tmp_path, "n.toml", BASE.replace('invariant = "x <= high"', f'invariant = "{chain} <= high"')),
             "nested more than 64 deep")


# ------------------------------------------------------------------ 9. tracebacks before
@pytest.mark.parametrize("name, data, fragment", [
    ("binary.toml", b"\xff\xfe\x00\x01garbage\x00", "not UTF-8 text (byte 0xff at line 1)"),
    ("latin1.toml", BASE.replace("Room", "R\xf6om").encode("latin-1"), "not UTF-8 text (byte 0xf6 at line 5)"),
    ("deep.json", "[" * 1000 + "]" * 1000, "nested more than 64 deep at line 1, column 65"),
    ("deep.toml", "a = " + "[" * 1000 + "]" * 1000 + "\n", "nested more than 64 deep"),
    ("param.toml", BASE.replace("a = 0.1", "a = " + "9" * 400), "params.a: an integer of 400 digits"),
    ("state.toml", BASE.replace("x = 20.0 }", "x = " + "9" * 400 + " }"), "initial.state.x: an integer of 400 digits"),
    ("priority.toml", BASE.replace('label = "switch off"', 'label = "switch off"\npriority = ' + "9" * 400),
     "transitions[0].priority: an integer of 400 digits"),
    ("expr.toml", BASE.replace('invariant = "x <= high"', 'invariant = "x <= ' + "9" * 400 + '"'),
     "a number too large for a float"),
    ("huge.toml", BASE.replace("a = 0.1", "a = " + "9" * 5000), "cannot read"),
    ("mode.toml", BASE.replace('mode = "heating"', "mode = 5"), "initial.mode: expected a mode name, got 5"),
    ("label.toml", BASE.replace('label = "switch off"', "label = 5"), "label must be a non-empty string, got 5"),
    ("states.json", json.dumps({"name": "m", "states": 5, "initial": {"mode": "a"}, "modes": [{"name": "a"}]}),
     "states: expected a list of names, got 5"),
    ("modes.json", json.dumps({"name": "m", "states": [], "initial": {"mode": "a"}, "modes": 3}),
     "modes: expected a list of tables, got 3"),
])
def test_former_tracebacks_are_one_line_errors(tmp_path, name, data, fragment):
    rejected(write(tmp_path, name, data), fragment)


def test_big_integers_on_the_command_line_are_one_line_errors(tmp_path):
    for argv in (["simulate", "thermostat", "--param", "a=" + "9" * 400],
                 ["verify", "bouncing_ball", "--lyapunov", "9" * 400 + "*x"]):
        result = subprocess.run([sys.executable, "-m", "hybrid.cli", *argv], capture_output=True, text=True,
                                timeout=120, cwd=ROOT)
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


# ------------------------------------------------------------------ 10. misreadings
def test_non_ascii_identifiers_are_refused_not_merged(tmp_path):
    text = BASE.replace('flow = { x = "a*(T_heat - x)" }', 'flow = { x = "a*(T_heat - \uff58)" }')
    rejected(write(tmp_path, "m.toml", text), "U+FF58", "column 13", "expressions are ASCII")
    with pytest.raises(ModelError, match="only ASCII"):
        hybrid.Automaton(name="m", states=["\uff58"], params={}, modes=[hybrid.Mode("a", {})], transitions=[],
                         initial={"mode": "a"})


def test_duplicate_json_keys_are_refused(tmp_path):
    text = '{"name": "m", "name": "n", "states": ["x"], "initial": {"mode": "a"}, "modes": [{"name": "a"}]}'
    rejected(write(tmp_path, "m.json", text), "the key 'name' appears twice")


@pytest.mark.parametrize("field, value, fragment", [
    ("terminal", '"no"', "terminal must be true or false, got 'no'"),
    ("terminal", "1", "terminal must be true or false, got 1"),
])
def test_mode_fields_have_strict_types(tmp_path, field, value, fragment):
    text = BASE.replace('invariant = "x >= low"', f'invariant = "x >= low"\n{field} = {value}')
    rejected(write(tmp_path, "m.toml", text), fragment)


@pytest.mark.parametrize("value, fragment", [("1e300", "got 1e+300"), ("2.0", "got 2.0"), ("true", "got True"),
                                             (str(2 ** 40), f"got {2 ** 40}")])
def test_priorities_are_integers_of_bounded_size(tmp_path, value, fragment):
    text = BASE.replace('label = "switch off"', f'label = "switch off"\npriority = {value}')
    rejected(write(tmp_path, "m.toml", text), "priority must be an integer", fragment)


def test_control_characters_in_names_are_refused_and_shown_escaped(tmp_path):
    text = BASE.replace('"idle"', '"idle\\u001b[31mRED"')
    message = rejected(write(tmp_path, "m.toml", text), "holds control characters", "idle\\x1b[31mRED")
    assert "\x1b" not in message


def test_error_messages_quote_an_excerpt_not_the_whole_line(tmp_path):
    text = BASE.replace('invariant = "x <= high"', 'invariant = "x <= high + (' + "y" * 1_000_000 + ')"')
    message = rejected(write(tmp_path, "m.toml", text), "unknown name", "...", seconds=5)
    assert len(message) < 400
