"""Property-based falsification of trajectory-level properties with Hypothesis's search
and shrinking.

>>> from hypothesis import strategies as st
>>> result = falsify(lambda x: x * x < 50, st.integers(0, 100))
>>> result.falsified, result.counterexample
(True, 8)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hypothesis import HealthCheck, find, settings
from hypothesis.errors import NoSuchExample
from hypothesis.strategies import SearchStrategy


@dataclass
class FalsifyResult:
    falsified: bool
    counterexample: Any       # the shrunk input that breaks the property (None if not falsified)
    examples: int             # inputs tried
    trajectory: Any = None    # trajectory_of(counterexample), if given
    message: str = ""

    def __str__(self) -> str:
        return self.message


def falsify(prop: Callable[[Any], bool], strategy: SearchStrategy, *, max_examples: int = 200, seed: int = 0,
            trajectory_of: Callable[[Any], Any] | None = None, derandomize: bool = True) -> FalsifyResult:
    """Search ``strategy`` for an input where ``prop`` is False; Hypothesis shrinks what
    it finds to a minimal input.  ``derandomize`` makes the search reproducible.
    ``trajectory_of(counterexample)`` is stored on the result (e.g. the simulation)."""
    tried = {"n": 0}

    def fails(value: Any) -> bool:
        tried["n"] += 1
        return not prop(value)

    opts = settings(max_examples=max_examples, database=None, deadline=None, derandomize=derandomize,
                    suppress_health_check=list(HealthCheck))
    try:
        found = find(strategy, fails, settings=opts, random=None if derandomize else __import__("random").Random(seed))
    except NoSuchExample:
        return FalsifyResult(False, None, tried["n"], message=f"not falsified in {tried['n']} examples")
    trajectory = trajectory_of(found) if trajectory_of is not None else None
    return FalsifyResult(True, found, tried["n"], trajectory, message=f"falsified (shrunk) after {tried['n']} "
                                                                        f"examples: {found!r}")
