"""Record-only events during a run (docs/semantics.md, "Record-only events"): the last non-zero
sign of each event expression, a crossing recorded when that sign changes in a wanted
direction, at an input's break and at t_final, and terminal events.  A mixin of
hybrid.run.Run, whose recorder, buffer and signs it uses; hybrid.locate calls it on the
crossings it locates."""

from __future__ import annotations

import numpy as np

from .runtime import ModeRuntime
from .trajectory import EventRecord


class RecordedEvents:
    def event_signs(self, rt: ModeRuntime) -> np.ndarray | None:
        return self.signs.get(rt.name) if rt.events else None

    def track_events(self, rt: ModeRuntime, R: np.ndarray) -> None:
        """Remember the last non-zero sign of each event expression."""
        if rt.events:
            signs = self.signs[rt.name]
            g = np.sign(R[rt.events])
            signs[rt.events] = np.where(g != 0, g, signs[rt.events])

    def reset_events(self, rt: ModeRuntime, R: np.ndarray) -> None:
        """At the start of a flow: signs from the state (0, not known, where g = 0)."""
        if rt.events:
            signs = self.signs.setdefault(rt.name, np.zeros(rt.m))
            signs[:] = 0.0
            self.track_events(rt, R)

    def record_event(self, rt: ModeRuntime, k: int, t: float, y: np.ndarray, side: float) -> bool:
        """Record a crossing of event relation k (``side``: the sign after it) if its
        direction is wanted; True when that makes a terminal event stop the run."""
        self.signs[rt.name][k] = side
        spec = rt.info.event_specs[rt.events.index(k)]
        direction = int(side)
        if spec.direction != 0 and spec.direction != direction:
            return False
        x = np.concatenate([y, self.z[1 + self.nc:1 + self.nc + self.nd]])
        self.rec.events.append(EventRecord(t, len(self.rec.jumps), rt.name, spec.name, direction,
                                           self.rec.named(x)))
        count = self.event_counts[spec.name] = self.event_counts.get(spec.name, 0) + 1
        return bool(spec.terminal) and count >= int(spec.terminal)

    def events_across_break(self, rt: ModeRuntime, t: float, x: np.ndarray, R: np.ndarray) -> bool:
        """At an input piece's end the flow goes on without a jump: an event expression whose
        sign the new piece flips (a held input's step) has crossed at t.  True when that
        stops the run as a terminal event."""
        if not rt.events:
            return False
        signs, stop = self.signs.setdefault(rt.name, np.zeros(rt.m)), False
        for k in rt.events:
            before, now = signs[k], np.sign(R[k])
            if before != 0.0 and now != 0.0 and now != before:
                stop |= self.record_event(rt, k, t, x[:self.nc], now)
        self.track_events(rt, R)
        return stop

    def events_at_the_end(self, rt: ModeRuntime, t: float, x: np.ndarray) -> bool:
        """An event expression that reaches zero exactly at t_final (to its tolerance) has
        crossed there, as solve_ivp counts it: the run ends on the boundary, which it
        would pass.  True when that stops the run as a terminal event."""
        if not rt.events:
            return False
        R = self.state_at(rt, t, x[:self.nc])
        truth, signs, stop = rt.truth(t, R), self.signs[rt.name], False
        for k in rt.events:
            before = signs[k]
            if truth[k] and before != 0.0 and np.sign(R[k]) != -before:
                stop |= self.record_event(rt, k, t, x[:self.nc], -before)
        return stop
