"""Hypothesis strategies over an automaton's states and parameters: composable values.

>>> from hypothesis import find
>>> from models import thermostat
>>> m = thermostat.build()
>>> find(states(m, {"x": (10.0, 30.0)}), lambda s: s["x"] > 25.0)["x"] > 25.0
True
"""

from __future__ import annotations

from collections.abc import Mapping

import hybrid
from hypothesis import strategies as st

Region = Mapping[str, tuple[float, float]]


def _check(names, region: Region, what: str) -> None:
    unknown = [k for k in region if k not in names]
    if unknown:
        raise hybrid.ModelError(f"{what}: unknown name(s) {', '.join(unknown)}")
    for k, (lo, hi) in region.items():
        if not lo <= hi:
            raise hybrid.ModelError(f"{what}: empty range for '{k}': ({lo}, {hi})")


def states(automaton: hybrid.Automaton, region: Region) -> st.SearchStrategy[dict[str, float]]:
    """Full states (name -> value): states named in ``region`` drawn from their ranges
    (discrete states as integers), the others at their initial value."""
    _check(automaton.all_states, region, "states")
    initial = dict(automaton.initial["state"])
    parts = {}
    for name in automaton.all_states:
        if name in region:
            lo, hi = region[name]
            if name in automaton.discrete:
                parts[name] = st.integers(int(lo), int(hi)).map(float)
            else:
                parts[name] = st.floats(float(lo), float(hi), allow_nan=False, allow_infinity=False)
        else:
            parts[name] = st.just(float(initial[name]))
    return st.fixed_dictionaries(parts)


def initial_states(automaton: hybrid.Automaton) -> st.SearchStrategy[dict[str, float]]:
    """Full states drawn from the automaton's initial set (``Automaton.initial_set``: the
    states given a range ``[low, high]`` in ``initial.state``; the others at their value),
    for falsification over the initial set.

    >>> import hybrid
    >>> from hypothesis import find
    >>> m = hybrid.Automaton("d", ["x"], {}, [hybrid.Mode("m", {"x": "-x"})], [],
    ...                      {"mode": "m", "state": {"x": [0.9, 1.1]}})
    >>> find(initial_states(m), lambda s: s["x"] > 1.05)["x"] > 1.05
    True
    """
    return states(automaton, {k: box for k, box in automaton.initial_set.items() if box[0] < box[1]})


def params(automaton: hybrid.Automaton, ranges: Region) -> st.SearchStrategy[dict[str, float]]:
    """Scalar parameter values (name -> value) drawn from ``ranges``; the others keep theirs."""
    _check(automaton.params, ranges, "params")
    parts = {}
    for name, value in automaton.params.items():
        if name in ranges:
            if isinstance(value, tuple):
                raise hybrid.ModelError(f"params: '{name}' is an array; give ranges for scalars only")
            lo, hi = ranges[name]
            parts[name] = st.floats(float(lo), float(hi), allow_nan=False, allow_infinity=False)
        else:
            parts[name] = st.just(value)
    return st.fixed_dictionaries(parts)
