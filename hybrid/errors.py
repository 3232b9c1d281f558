"""The library's own exceptions.

``ModelError`` is raised while a model is built or loaded, ``SimulationError``
while it is simulated.  Both carry enough context (expression, column, time,
mode, state) to find the problem without reading a traceback.
"""

from __future__ import annotations

from typing import Any


class ModelError(ValueError):
    """A model is malformed: unknown name, bad expression, missing mode, ..."""


class SimulationError(RuntimeError):
    """A simulation could not continue.

    Attributes
    ----------
    t, mode, state:
        Where it stopped (``state`` maps state names to values), when known.
    trajectory:
        The :class:`hybrid.HybridTrajectory` computed up to the failure, so
        that no work is lost.
    """

    def __init__(
        self,
        message: str,
        *,
        t: float | None = None,
        mode: str | None = None,
        state: dict[str, float] | None = None,
        trajectory: Any = None,
    ) -> None:
        super().__init__(message)
        self.t = t
        self.mode = mode
        self.state = state
        self.trajectory = trajectory
