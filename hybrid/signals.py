"""Bounded inputs and the signals that drive them.

An automaton's ``inputs`` are names with a range, ``{"u": (-0.1, 0.1)}``, usable in every
expression like a state.  A simulation is given one signal per input
(``simulate(..., inputs={"u": signal})``); an input given none is held at the centre of its
range.  A signal is

* a number: a constant;
* ``Signal(times, values, hold="zero")``: samples held from each time to the next
  (zero-order hold, right-continuous: at ``times[k]`` the value is ``values[k]``);
  before ``times[0]`` the first value holds, after the last time the last;
* ``Signal(times, values, hold="linear")``: the samples joined by straight lines
  (first-order hold), constant outside ``[times[0], times[-1]]``;
* ``Signal.from_function(f, times, hold=...)``: a function of time sampled at ``times``
  and held as above.  A bare callable is refused: the simulator must know where the
  signal's pieces begin and end to locate crossings exactly, and a sampling the user
  did not choose would be a silent approximation.

Every signal is piecewise polynomial of degree at most one: on each piece an input is
``value + slope * (t - start)``, three numbers the simulator keeps in its input buffer,
so that the compiled guards differentiate it exactly (their rates along the flow include
``slope``) and a crossing caused by a changing input is located like any other.  At a
piece's end the flow stops, the next piece's numbers are loaded, and the guards are
evaluated again: a transition enabled by a step of a held input fires at that instant.

A signal outside its input's range is refused (naming the input and the sample).

>>> import hybrid
>>> tank = hybrid.Automaton("tank", ["h"], {}, [hybrid.Mode("fill", {"h": "u"})],
...     [hybrid.Transition("fill", "fill", "h >= 1", reset={"h": "0"}, label="empty")],
...     {"mode": "fill", "state": {"h": 0.0}}, inputs={"u": [0.0, 2.0]})
>>> traj = hybrid.simulate(tank, 3.0, inputs={"u": Signal([0.0, 1.0], [0.5, 2.0])})
>>> [round(jp.t, 9) for jp in traj.jumps]   # h = 0.5 at t = 1, then 2 per second
[1.25, 1.75, 2.25, 2.75]
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import limits
from .errors import ModelError

HOLDS = ("zero", "linear")
#: Which piece holds at a break (Signal.__call__): the one beginning there, or the one ending there.
SIDES = ("right", "left")


def check_inputs(inputs: Any) -> Mapping[str, tuple[float, float]]:
    """An automaton's ``inputs``: name -> (low, high), finite, low <= high."""
    from .model import FrozenMap

    if inputs is None:
        return FrozenMap({})
    if not isinstance(inputs, Mapping):
        raise ModelError(f"inputs: expected a mapping of name -> [low, high], got {limits.shown(repr(inputs))}")
    out = {}
    for name, bounds in inputs.items():
        where = f"inputs '{limits.shown(str(name))}'"
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2 \
                or any(isinstance(b, (bool, str)) or b is None for b in bounds):
            raise ModelError(f"{where}: expected a range [low, high], got {limits.shown(repr(bounds))}")
        try:
            low, high = float(bounds[0]), float(bounds[1])
        except (TypeError, ValueError):
            raise ModelError(f"{where}: expected a range [low, high] of numbers, got {limits.shown(repr(bounds))}") from None
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ModelError(f"{where}: the range [{low}, {high}] must be finite")
        if low > high:
            raise ModelError(f"{where}: empty range [{low}, {high}] (low > high)")
        out[str(name)] = (low, high)
    return FrozenMap(out)


@dataclass(frozen=True)
class Signal:
    """A piecewise-constant (``hold="zero"``) or piecewise-linear (``hold="linear"``)
    signal through the samples ``(times[k], values[k])``; see the module docstring."""

    times: Sequence[float]
    values: Sequence[float]
    hold: str = "zero"

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float).reshape(-1)
        values = np.asarray(self.values, dtype=float).reshape(-1)
        if len(times) == 0 or len(times) != len(values):
            raise ModelError(f"Signal: needs as many times as values, at least one (got {len(times)} and {len(values)})")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            raise ModelError("Signal: times and values must be finite")
        if np.any(np.diff(times) <= 0):
            raise ModelError("Signal: times must increase strictly")
        if self.hold not in HOLDS:
            raise ModelError(f"Signal: hold must be one of {', '.join(HOLDS)}, got {self.hold!r}")
        object.__setattr__(self, "times", tuple(map(float, times)))
        object.__setattr__(self, "values", tuple(map(float, values)))

    @classmethod
    def constant(cls, value: float) -> "Signal":
        return cls((0.0,), (float(value),))

    @classmethod
    def from_function(cls, function: Callable[[float], float], times: Sequence[float], hold: str = "linear") -> "Signal":
        """``function`` sampled at ``times`` and held (``hold``: "linear" by default here, the
        closer to a smooth function; "zero" as ``Signal``'s default)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        try:
            values = [float(function(float(t))) for t in times]
        except Exception as exc:  # the user's function: its failure is reported, not raised from deep inside
            raise ModelError(f"Signal.from_function: the function failed at a sample time: {exc}") from None
        return cls(times, values, hold)

    def pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(breaks, value, slope, start): on [breaks[k], breaks[k+1]) the signal is
        value[k] + slope[k] * (t - start[k]); breaks[0] = -inf, breaks[-1] = +inf."""
        t, v = np.asarray(self.times), np.asarray(self.values)
        if self.hold == "zero" or len(t) == 1:
            breaks = np.concatenate([[-math.inf], t[1:], [math.inf]])
            starts = np.concatenate([[t[0]], t[1:]])
            return breaks, v.copy(), np.zeros(len(v)), starts
        slopes = np.diff(v) / np.diff(t)
        breaks = np.concatenate([[-math.inf], t, [math.inf]])
        values = np.concatenate([[v[0]], v])
        starts = np.concatenate([[t[0]], t])
        return breaks, values, np.concatenate([[0.0], slopes, [0.0]]), starts

    def __call__(self, t: float | np.ndarray, side: str = "right") -> np.ndarray:
        """The signal's value(s) at time(s) ``t``; at a break, the piece that begins there
        (``side="right"``: a signal is right-continuous, as a forward run reads it) or the one
        that ends there (``"left"``: what a backward run reads, arriving from later times).

        >>> step = Signal([0.0, 1.0], [0.5, 2.0])
        >>> float(step(1.0)), float(step(1.0, side="left"))
        (2.0, 0.5)
        """
        if side not in SIDES:
            raise ValueError(f"Signal: side must be 'right' or 'left', not {side!r}")
        t = np.asarray(t, dtype=float)
        breaks, values, slopes, starts = self.pieces()
        k = piece_at(breaks, t, side)
        return values[k] + slopes[k] * (t - starts[k])

    def bounds(self) -> tuple[float, float]:
        return min(self.values), max(self.values)


def piece_at(breaks: np.ndarray, t: float | np.ndarray, side: str) -> np.ndarray:
    """The index of the piece (Signal.pieces) holding at ``t``; at a break, per ``side``."""
    return np.clip(np.searchsorted(breaks, t, side=side) - 1, 0, len(breaks) - 2)


def as_signal(value: Any, name: str) -> Signal:
    """A user's signal for input ``name``: a number or a Signal."""
    if isinstance(value, Signal):
        return value
    if callable(value):
        raise ModelError(f"simulate: input '{name}' is a bare function; say where to sample it: "
                         f"hybrid.Signal.from_function(f, times, hold='zero'|'linear') (the simulator locates "
                         "crossings exactly on piecewise signals and will not choose a sampling for you)")
    if isinstance(value, (bool, str)) or value is None:
        raise ModelError(f"simulate: input '{name}': expected a number or a hybrid.Signal, got {value!r}")
    if np.ndim(value) == 0:
        try:
            return Signal.constant(float(value))
        except (TypeError, ValueError):
            raise ModelError(f"simulate: input '{name}': expected a number or a hybrid.Signal, got {value!r}") from None
    raise ModelError(f"simulate: input '{name}': expected a number or a hybrid.Signal (samples: "
                     f"hybrid.Signal(times, values, hold='zero')), got {limits.shown(repr(value))}")


class InputSchedule:
    """The signals of a run, as pieces in the run's time ``tau = sign * t``: which piece
    holds at tau, and where the next one begins."""

    def __init__(self, ranges: Mapping[str, tuple[float, float]], given: Mapping[str, Any] | None, sign: float) -> None:
        given = dict(given or {})
        unknown = [k for k in given if k not in ranges]
        if unknown:
            raise ModelError(f"simulate: inputs names unknown input(s) {', '.join(map(str, unknown))} "
                             f"(inputs: {', '.join(ranges) or 'none'})")
        self.names = list(ranges)
        self.sign = sign
        #: Which piece holds at a break (Signal.__call__): the one the run goes on with.
        self.side = "right" if sign > 0 else "left"
        self.signals: dict[str, Signal] = {}
        self.pieces = []
        for name, (low, high) in ranges.items():
            signal = as_signal(given[name], name) if name in given else Signal.constant(low + (high - low) / 2)
            lo, hi = signal.bounds()
            if lo < low or hi > high:
                bad = lo if lo < low else hi
                raise ModelError(f"simulate: input '{name}' takes the value {bad:g}, outside its range "
                                 f"[{low:g}, {high:g}]")
            self.signals[name] = signal
            self.pieces.append(signal.pieces())
        # every break of every signal, in tau order
        edges = sorted({sign * b for breaks, *_ in self.pieces for b in breaks[1:-1]})
        self.edges = np.asarray(edges, dtype=float)

    def next_edge(self, tau: float) -> float:
        """The first break strictly after tau (inf if none)."""
        k = np.searchsorted(self.edges, tau, side="right")
        return float(self.edges[k]) if k < len(self.edges) else math.inf

    def load(self, tau: float, slots: np.ndarray) -> None:
        """Write (value, slope, start) of every input's piece holding just after tau into
        ``slots`` (3 per input).  Backward runs take the piece just before t = -tau."""
        t = self.sign * tau
        for k, (breaks, values, slopes, starts) in enumerate(self.pieces):
            piece = int(piece_at(breaks, t, self.side))
            slots[3 * k:3 * k + 3] = values[piece], slopes[piece], starts[piece]
