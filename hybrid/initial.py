"""An automaton's initial mode and state: points, and ranges ``[low, high]`` of continuous
states (the initial *set*, ``Automaton.initial_set``; docs/dsl.md, "Initial sets")."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from . import limits
from .errors import ModelError
from .model import FrozenMap  # model imports this module lazily, so no cycle at import


def check_initial(self, initial: Mapping[str, Any]) -> FrozenMap:
    """The automaton's ``initial`` checked: {mode, state (points; a range [low, high] is the
    box's centre), set (the ranges), as a FrozenMap}; ``self`` is the automaton."""
    if not isinstance(initial, Mapping) or "mode" not in initial:
        raise ModelError("initial: expected {'mode': name, 'state': {...}}")
    if not isinstance(initial["mode"], str):
        raise ModelError(f"initial.mode: expected a mode name, got {limits.shown(repr(initial['mode']))}")
    unknown = set(initial) - {"mode", "state", "set"}
    if unknown:
        raise ModelError(f"initial: unknown key(s) {sorted(unknown)} (expected 'mode' and 'state')")
    state = initial.get("state") or {}
    if not isinstance(state, Mapping):
        raise ModelError("initial.state: expected a mapping of state -> value")
    earlier = initial.get("set") or {}  # the boxes of an automaton this one was copied from
    values, boxes = {}, {}
    for key, value in state.items():
        if key not in self.states and key not in self.discrete:
            raise ModelError(f"initial.state: unknown state '{key}' (states: {', '.join(self.all_states)})")
        if isinstance(value, (list, tuple)):
            low, high = _initial_box(self, key, value)
            boxes[key] = (low, high)
            values[key] = low + (high - low) / 2
            continue
        if value is None or isinstance(value, (bool, str)):
            raise ModelError(f"initial.state '{key}': expected a number, got {value!r}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ModelError(f"initial.state '{key}': expected a number, got {value!r}") from None
        if not math.isfinite(number):
            raise ModelError(f"initial.state '{key}': value {number} is not finite")
        if key in self.discrete and number != int(number):
            raise ModelError(f"initial.state '{key}': discrete state needs an integer, got {number}")
        values[key] = int(number) if key in self.discrete else number
        box = earlier.get(key)
        if box is not None and box[0] + (box[1] - box[0]) / 2 == number:
            boxes[key] = tuple(box)  # still the centre of its box: the set is kept
    missing = [s for s in self.all_states if s not in values]
    if missing:
        raise ModelError(f"initial.state: no value for {', '.join(missing)}")
    out = {"mode": initial["mode"], "state": FrozenMap({s: values[s] for s in self.all_states})}
    if boxes:
        out["set"] = FrozenMap({s: boxes[s] for s in self.all_states if s in boxes})
    return FrozenMap(out)

def _initial_box(self, key: str, value) -> tuple[float, float]:
    """An initial range [low, high] of a continuous state (the initial *set* is the box)."""
    if key in self.discrete:
        raise ModelError(f"initial.state '{key}': a discrete state starts at one integer, not a range")
    if len(value) != 2 or any(v is None or isinstance(v, (bool, str, list, tuple, Mapping)) for v in value):
        raise ModelError(f"initial.state '{key}': a range is [low, high], got {limits.shown(repr(value))}")
    try:
        low, high = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        raise ModelError(f"initial.state '{key}': a range is [low, high] of numbers, got "
                         f"{limits.shown(repr(value))}") from None
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise ModelError(f"initial.state '{key}': the range [{low}, {high}] must be finite with low <= high")
    return low, high
