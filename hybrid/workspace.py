"""A run's buffer ``z`` and its modes' evaluators (hybrid.runtime.ModeRuntime), kept from one run
to the next of the same compiled automaton and tolerances: making them cost about as much as a
short run's events (docs/performance.md, "The compiled stepper").  hybrid.run takes a
:class:`Workspace` when a run starts and gives it back when it ends."""

from __future__ import annotations

import os
import threading

import numpy as np

from .runtime import ModeRuntime


class _Runtimes(dict):
    """Mode name -> its ModeRuntime, made on first use (a navigation run visits a few of its
    modes; making all of them cost 8 % of a campaign's run)."""

    def __init__(self, make) -> None:
        super().__init__()
        self.make = make

    def __missing__(self, name: str) -> ModeRuntime:
        runtime = self[name] = self.make(name)
        return runtime


_LOCK = threading.Lock()  # the workspaces kept, taken and given back by one thread at a time


def _new_lock() -> None:
    # A process forked while another thread held the lock would inherit it held (found by a review)
    global _LOCK
    _LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock)


class Workspace:
    """A run's buffer ``z`` and the ModeRuntimes bound to it, for one compiled automaton (the vm's
    or the native view: each keeps its own) and one (event_tol, event_samples, rtol, atol).  A run
    takes one that no other run holds, or makes one, and gives it back when it ends, so that
    threads never share one.  What a ModeRuntime keeps of a run is made again for the next: z is
    cleared, the stepper driver (whose Jacobian counts into its run) dropped, and the compiled
    stepper marked unconfigured (its settings that depend on the run are set at the run's first
    flow, hybrid.stepper): all here, in :meth:`take`."""

    def __init__(self, comp, key: tuple) -> None:
        self.comp, self.key = comp, key
        self.z = np.zeros(comp.analysis.z.shape[0])
        event_tol, samples, rtol, atol = key
        modes = comp.analysis.modes
        self.runtimes = _Runtimes(lambda name: ModeRuntime(modes[name], comp, self.z, event_tol, samples, rtol, atol))

    #: Tolerance settings a compiled automaton keeps workspaces for, the latest used (a sweep over
    #: many tolerances would otherwise keep one for each).
    KEYS = 8

    @classmethod
    def take(cls, comp, key: tuple) -> "Workspace":
        with _LOCK:
            kept = _kept(comp)
            free = kept.pop(key, [])
            kept[key] = free  # (now the latest)
            while len(kept) > cls.KEYS:
                del kept[next(iter(kept))]
            workspace = free.pop() if free else None
        if workspace is None:
            return cls(comp, key)
        workspace.z[:] = 0.0
        for runtime in workspace.runtimes.values():
            runtime.driver = None
            if runtime.stepper is not None:
                runtime.stepper.configured = False
        return workspace

    def give_back(self) -> None:
        with _LOCK:
            free = _kept(self.comp).get(self.key)
            if free is not None and self not in free:  # (None: its settings were dropped meanwhile)
                free.append(self)


def _kept(comp) -> dict[tuple, list[Workspace]]:
    """key -> the free workspaces of a compiled automaton (vars(): a NativeView hands unknown
    attributes to its Compiled, whose workspaces are the vm's)."""
    return vars(comp).setdefault("_hybrid_workspaces", {})


def kept(comp) -> int:
    """How many free workspaces ``comp`` (a Compiled or its native view) keeps."""
    with _LOCK:
        return sum(len(free) for free in _kept(comp).values())


def forget(comp) -> None:
    """Drop the workspaces ``comp`` keeps (the next run makes new ones)."""
    with _LOCK:
        _kept(comp).clear()
