"""Shared pieces of the conformance suite (tests/conformance/).

The suite re-states event scenarios of scipy's ``solve_ivp`` tests and of
DifferentialEquations.jl's callback tests as hybrid automata, plus classic
hybrid benchmarks with closed forms.  Every scenario runs on all six scipy
steppers.

Tolerances.  A located crossing time is compared with its closed form to
``crossing_tol(rate, scale)``: a state error ``k·(rtol·scale + atol)`` moves
the zero of a relation whose time derivative is ``rate`` by that amount over
``|rate|``.  ``k = 100`` is the allowance for the global error of an adaptive
stepper (rtol/atol bound the error of one step; over O(100) steps the global
error of these steppers is typically 10-100 times that).  Measured with plain
``solve_ivp`` on the suite's problems (rational system, oscillator, test_args,
y' = y (t - 2)), the worst event time was BDF's at about k = 11; the one case
found beyond k = 100 is a final state after ten time units of backward growth,
scipy's BDF at k = 139 (an expected failure in test_diffeq_callbacks.py).
With rtol = 1e-10, atol = 1e-12 and unit scale and rate this gives 1e-8, the
accuracy the suite asks of jump and event times.

Where the crossing depends on ``t`` only (time guards, time events), no
state error enters: the root is located on the dense output by brentq to a
few ulps of t (scipy's ``solve_event_equation`` uses xtol = rtol = 4 eps;
docs/semantics.md, "Located crossings": xtol = 2 eps |t|, rtol = 4 eps, then
moved by ulps to the far side), so ``locate_tol(t)`` = 8 eps (1 + |t|) is used.

A guard relation holds within its tolerance band (docs/semantics.md,
"Relations, zero crossings and the tolerance"): tol = event_tol (|a| + |b| +
|dg/dt| |t|) with event_tol = 64 eps, so a guard may fire up to tol/|dg/dt|
before the exact boundary: ``guard_tol``; and the state at a jump lies within
``relation_tol`` of the boundary.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

import hybrid
from hybrid import native

#: scipy's six steppers, and the compiled path (``backend="compiled"``: Dormand-Prince 5(4) in C, issue 16).
METHODS = ["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "compiled"]


def solver(method: str) -> dict:
    """The keyword arguments of ``hybrid.simulate`` that select a stepper of METHODS (the
    compiled one is skipped on a machine without a C compiler)."""
    if method != "compiled":
        return {"method": method}
    if shutil.which(native.compiler()) is None:
        pytest.skip(f"no C compiler ('{native.compiler()}') on this machine")
    return {"backend": "compiled"}
RTOL, ATOL = 1e-10, 1e-12
EPS = float(np.finfo(float).eps)
EVENT_TOL = 64 * EPS        # simulate's default event_tol, relative (docs/semantics.md)


def crossing_tol(rate: float, scale: float = 1.0, rtol: float = RTOL, atol: float = ATOL, k: float = 100.0) -> float:
    """Tolerance on a crossing time: ``k (rtol*scale + atol) / |rate|`` (see the module docstring)."""
    return k * (rtol * abs(scale) + atol) / abs(rate)


def state_tol(scale: float, rtol: float = RTOL, atol: float = ATOL, k: float = 100.0) -> float:
    """Tolerance on a state value of magnitude ``scale``: ``k (rtol*scale + atol)``."""
    return k * (rtol * abs(scale) + atol)


def locate_tol(t: float) -> float:
    """brentq's xtol + rtol*|t| with xtol = rtol = 4 eps, doubled for rounding of the interpolant."""
    return 8.0 * EPS * (1.0 + abs(t))


def relation_tol(rate: float, scale: float = 1.0, t: float = 1.0) -> float:
    """The band within which a relation a - b holds at its boundary: event_tol (|a| + |b| + |rate| |t|),
    plus the ulps the located point may lie past it (``locate_tol(t) |rate|``)."""
    return EVENT_TOL * (abs(scale) + abs(rate) * abs(t)) + locate_tol(t) * abs(rate)


def guard_tol(rate: float, scale: float = 1.0, t: float = 1.0) -> float:
    """How early (in t) a guard may fire: the relation band over its rate, plus the location in t."""
    return relation_tol(rate, scale, t) / abs(rate) + locate_tol(t)


def automaton(states, modes, transitions=(), initial_mode=None, x0=None, params=None, events=None,
              discrete=(), name="conformance"):
    """An Automaton with every required argument spelled out; ``events`` only passed when given."""
    kwargs = {}
    if events is not None:
        kwargs["events"] = list(events)
    if discrete:
        kwargs["discrete"] = list(discrete)
    return hybrid.Automaton(
        name=name, states=list(states), params=dict(params or {}), modes=list(modes),
        transitions=list(transitions),
        initial={"mode": initial_mode or modes[0].name, "state": dict(x0 or {})}, **kwargs)


def mode(name, flow, events=None, **kwargs):
    """A Mode; ``events`` only passed when given (the keyword is part of the API being built)."""
    if events is not None:
        kwargs["events"] = list(events)
    return hybrid.Mode(name, flow=dict(flow), **kwargs)


def records(traj, name):
    """The EventRecords of one event, in the order the run met them."""
    return [r for r in traj.events if r.name == name]


def times(items):
    return np.array([item.t for item in items], dtype=float)


def scipy_error(y, y_true, rtol, atol):
    """scipy's compute_error (test_ivp.py): the RMS over components of (y - y_true)/(atol + rtol |y_true|)."""
    e = (np.asarray(y) - np.asarray(y_true)) / (atol + rtol * np.abs(y_true))
    return np.linalg.norm(e, axis=0) / math.sqrt(e.shape[0])
