"""When non-urgent ("may") transitions fire: the simulation's ``policy``.

A transition declared ``urgent = false`` is enabled while its guard holds but need not
fire then.  On every entry into its source mode (the start of the run, or a jump) the
policy gives it a *delay*; it fires at the first instant, at least that delay after the
entry, at which its guard holds (the compiled guard is ``guard and t >= deadline``,
located exactly like any other relation, hybrid.compile).  Whatever the policy, a may
transition whose guard holds fires before the flow would leave the invariant: there
the deadlines are released (time cannot go on, so it is now or never).

``policy`` is

* ``"urgent"`` (the default): delay 0, as soon as the guard holds;
* ``"lazy"``: never by choice, only when the invariant forces it;
* an ``int`` seed (>= 0) or a ``numpy.random.Generator``: each delay drawn uniformly from
  the time left in the run, ``[0, t_final - t_entry]`` (a may self-loop so drawn fires
  more and more often towards t_final: each draw is over what is left);
* a sequence of delays (>= 0, ``inf`` for lazy): consumed in order, one per may
  transition out of each mode entered, in declaration order (a family's members one by
  one); once used up, 0.  This is
  what falsification searches over (``verification.strategies.delays``), and a shrunk
  counterexample's zeros are urgent choices;
* a function ``(transition_name, t_entry, state) -> delay``.

A composed automaton (``hybrid.compose``) is an ordinary one: a policy acts on its product
modes, so a jump of any component enters a new product mode and re-arms the delays of the
may transitions out of it, and a forced take (the product's invariant, the conjunction of
the components', would be left) releases all of them.  To keep one component's delay
across the others' jumps, write it as a guard on a clock of that component instead.

>>> import hybrid
>>> m = hybrid.Automaton("switch", ["x"], {}, [hybrid.Mode("up", {"x": "1"}, invariant="x <= 3"),
...     hybrid.Mode("down", {"x": "-1"})], [hybrid.Transition("up", "down", "x >= 1", urgent=False)],
...     {"mode": "up", "state": {"x": 0.0}})
>>> [round(hybrid.simulate(m, 5.0, policy=p).jumps[0].t, 9) for p in ("urgent", "lazy", [1.5])]
[1.0, 3.0, 1.5]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ModelError

NAMES = ("urgent", "lazy")


class Policy:
    """The policy of one run, writing the deadlines of the may transitions into ``z``."""

    def __init__(self, policy: Any, analysis, t_final: float) -> None:
        self.slots = analysis.deadline_slots
        self.t_final = t_final
        # mode -> [(concrete number, name)] of its may transitions, in declaration order (a
        # family's members one by one, named "pick[1]")
        self.out_of: dict[str, list[tuple[int, str]]] = {}
        for tr in analysis.transitions:
            if tr.number in self.slots:
                self.out_of.setdefault(tr.source, []).append((tr.number, tr.name))
        self.kind, self.delays, self.rng, self.function = "urgent", None, None, None
        if isinstance(policy, str):
            if policy not in NAMES:
                raise ModelError(f"simulate: policy must be 'urgent', 'lazy', a seed, a list of delays or a "
                                 f"function, got {policy!r}")
            self.kind = policy
        elif isinstance(policy, (bool, np.bool_)) or policy is None:
            raise ModelError(f"simulate: policy must be 'urgent', 'lazy', a seed, a list of delays or a function, "
                             f"got {policy!r}")
        elif isinstance(policy, (int, np.integer)):
            if policy < 0:
                raise ModelError(f"simulate: a policy seed must be an integer >= 0, got {policy}")
            self.kind, self.rng = "random", np.random.default_rng(int(policy))
        elif isinstance(policy, np.random.Generator):
            self.kind, self.rng = "random", policy
        elif callable(policy):
            self.kind, self.function = "function", policy
        elif (isinstance(policy, Sequence) and not isinstance(policy, Mapping)) or isinstance(policy, np.ndarray):
            delays = []
            for k, d in enumerate(policy):
                try:
                    value = float(d)
                except (TypeError, ValueError):
                    raise ModelError(f"simulate: policy delay [{k}] is not a number: {d!r}") from None
                if not value >= 0:
                    raise ModelError(f"simulate: policy delay [{k}] must be >= 0 (inf for lazy), got {d!r}")
                delays.append(value)
            self.kind, self.delays, self.used = "delays", delays, 0
        else:
            raise ModelError(f"simulate: policy must be 'urgent', 'lazy', a seed, a list of delays or a function, "
                             f"got {type(policy).__name__}")

    def _delay(self, name: str, t: float, state: Mapping[str, float]) -> float:
        if self.kind == "urgent":
            return 0.0
        if self.kind == "lazy":
            return math.inf
        if self.kind == "random":
            return float(self.rng.uniform(0.0, max(self.t_final - t, 0.0)))
        if self.kind == "delays":
            if self.used >= len(self.delays):
                return 0.0
            self.used += 1
            return self.delays[self.used - 1]
        try:
            value = float(self.function(name, t, dict(state)))
        except Exception as exc:  # the user's function: named, not raised from inside the run
            raise ModelError(f"simulate: the policy function failed for transition '{name}' at t = {t:g}: "
                             f"{exc}") from None
        if not value >= 0:
            raise ModelError(f"simulate: the policy function gave transition '{name}' the delay {value!r} "
                             "(expected a number >= 0, inf for lazy)")
        return value

    def arms(self, mode: str) -> bool:
        """Whether ``mode`` has may transitions (entering it arms their deadlines)."""
        return mode in self.out_of

    def arm(self, mode: str, t: float, z: np.ndarray, state: Mapping[str, float]) -> None:
        """Entering ``mode`` at t: the deadlines of its may transitions."""
        for number, name in self.out_of.get(mode, ()):
            delay = self._delay(name, t, state)
            # "never" is a time past the run's end, so that the relation t >= deadline stays finite
            z[self.slots[number]] = t + delay if math.isfinite(delay) else self._never(t)

    def _never(self, t: float) -> float:
        return max(self.t_final, t) + 1.0 + abs(self.t_final)

    def release(self, mode: str, z: np.ndarray) -> bool:
        """The flow cannot go on in ``mode``: its may transitions' deadlines pass (True
        if it has any)."""
        out = self.out_of.get(mode, ())
        for number, _ in out:
            z[self.slots[number]] = -math.ldexp(1.0, 60)
        return bool(out)

