"""Record-only events: zero crossings recorded on a trajectory without a jump
(docs/semantics.md, "Record-only events")."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import ModelError
from .printing import to_text


@dataclass(frozen=True)
class Event:
    """A record-only event: the crossings of ``expr`` through zero are recorded in
    ``traj.events`` (time, state, direction) without a jump.

    ``direction`` +1 records crossings from negative to positive (in the order of
    integration, as ``solve_ivp``'s ``event.direction``), -1 the opposite, 0 both.
    ``terminal=True`` stops the run at the first recorded crossing, ``terminal=n``
    after n of them (termination ``"event"``).  ``name`` defaults to the expression.
    Given to a mode (``Mode(..., events=[...])``) or to the automaton (every mode).

    >>> Event("x - 1", direction=-1, terminal=2).name
    'x - 1'
    """

    expr: Any
    direction: int = 0
    terminal: bool | int = False
    name: str | None = None

    def __post_init__(self) -> None:
        text = to_text(self.expr, f"event {self.name or self.expr!r}")
        object.__setattr__(self, "expr", text)
        where = f"event '{self.name or text}'"
        if self.direction not in (-1, 0, 1) or isinstance(self.direction, bool):
            raise ModelError(f"{where}: direction must be -1, 0 or +1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        terminal = self.terminal
        if isinstance(terminal, bool):
            terminal = 1 if terminal else 0
        if not isinstance(terminal, int) or terminal < 0:
            raise ModelError(f"{where}: terminal must be True, False or a count >= 1, got {self.terminal!r}")
        object.__setattr__(self, "terminal", terminal)
        name = text if self.name is None else self.name
        if not isinstance(name, str) or not name:
            raise ModelError(f"{where}: name must be a non-empty string")
        object.__setattr__(self, "name", name)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"expr": self.expr}
        if self.direction:
            out["direction"] = self.direction
        if self.terminal:
            out["terminal"] = self.terminal
        if self.name != self.expr:
            out["name"] = self.name
        return out


def _events(events: Any, where: str) -> tuple[Event, ...]:
    if events is None:
        return ()
    if isinstance(events, (str, Mapping)) or not isinstance(events, Sequence):
        raise ModelError(f"{where}, events: expected a list of hybrid.Event (or tables with 'expr')")
    out = []
    for k, ev in enumerate(events):
        if isinstance(ev, Mapping):
            extra = set(ev) - {"expr", "direction", "terminal", "name"}
            if extra or "expr" not in ev:
                raise ModelError(f"{where}, events[{k}]: " + (f"unknown key(s) {', '.join(sorted(extra))}"
                                                              if extra else "missing 'expr'"))
            try:
                ev = Event(ev["expr"], ev.get("direction", 0), ev.get("terminal", False), ev.get("name"))
            except ModelError as exc:
                raise ModelError(f"{where}, events[{k}]: {exc}") from None
        if not isinstance(ev, Event):
            raise ModelError(f"{where}, events[{k}]: expected a hybrid.Event, got {type(ev).__name__}")
        out.append(ev)
    return tuple(out)
