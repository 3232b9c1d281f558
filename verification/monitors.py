"""Trajectory monitors with quantitative robustness (signal temporal logic over a hybrid
trajectory): ``always``, ``eventually``, ``until``.  A predicate maps a ``Signal`` to one
robustness value per sample (positive: holds there, by that margin); predicates may use
the mode and the jump count, so they are mode-aware.

>>> import hybrid
>>> from models import bouncing_ball
>>> traj = hybrid.simulate(bouncing_ball.build(), 2.0, dense_output=True)
>>> r = always(lambda s: s.state("x") + 1e-9)(traj)
>>> r.satisfied, round(r.value, 6)
(True, 0.0)
>>> eventually(lambda s: (s.mode == "flight") * 1.0 - 0.5)(traj).satisfied
True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import hybrid
import numpy as np


class Signal:
    """The samples of a trajectory: from its dense output every ``spacing`` seconds when it
    has one (so nothing between solver steps is missed), else its own samples."""

    def __init__(self, traj: hybrid.HybridTrajectory, spacing: float = 0.01) -> None:
        self.trajectory = traj
        try:
            self.t, self.j, self.mode, self.x = traj.resample(spacing)
            self.dense = True
        except ValueError:
            self.t, self.j, self.mode, self.x = traj.t, traj.j, traj.mode, traj.x
            self.dense = False
        self.names = traj.state_names

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.names.index(name)]

    def __len__(self) -> int:
        return len(self.t)


Predicate = Callable[[Signal], np.ndarray]


@dataclass
class Robustness:
    value: float          # >= 0: satisfied; the margin by which it holds or fails
    time: float           # the sample that decides the value
    formula: str

    @property
    def satisfied(self) -> bool:
        return self.value >= 0


def _signal(traj_or_signal, spacing: float) -> Signal:
    return traj_or_signal if isinstance(traj_or_signal, Signal) else Signal(traj_or_signal, spacing)


def _values(pred: Predicate, signal: Signal) -> np.ndarray:
    values = np.asarray(pred(signal), dtype=float)
    if values.shape != (len(signal),):
        values = np.broadcast_to(values, (len(signal),)).astype(float)
    return values


def _extremum(pred: Predicate, spacing: float, pick, name: str):
    def monitor(traj) -> Robustness:
        s = _signal(traj, spacing)
        v = _values(pred, s)
        k = int(pick(v))
        return Robustness(float(v[k]), float(s.t[k]), name)
    return monitor


def always(pred: Predicate, spacing: float = 0.01):
    """G pred: robustness = min over the trajectory."""
    return _extremum(pred, spacing, np.argmin, "always")


def eventually(pred: Predicate, spacing: float = 0.01):
    """F pred: robustness = max over the trajectory."""
    return _extremum(pred, spacing, np.argmax, "eventually")


def until(hold: Predicate, reach: Predicate, spacing: float = 0.01):
    """hold U reach: reach at some sample k with hold at every sample before k;
    robustness = max_k min(reach[k], min_{i<k} hold[i])."""
    def monitor(traj) -> Robustness:
        s = _signal(traj, spacing)
        p, q = _values(hold, s), _values(reach, s)
        before = np.concatenate([[np.inf], np.minimum.accumulate(p)[:-1]])
        scores = np.minimum(q, before)
        k = int(np.argmax(scores))
        return Robustness(float(scores[k]), float(s.t[k]), "until")
    return monitor
