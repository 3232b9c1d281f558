"""Simulation with exact event localisation, on scipy's ODE steppers: the entry point.

The solver (``scipy.integrate.RK45``, ``LSODA``, ...) is driven step by step
(hybrid.run); after each accepted step a compiled check (hybrid.crossing)
says whether some guard, invariant or event may change within it, and a
flagged step is scanned and refined until every relation is certified or
located (hybrid.locate).  docs/semantics.md states the semantics and names,
for each rule, the module that implements it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .analysis import parameter_vector
from .compile import Evaluator, compiled
from .errors import ModelError
from .model import Automaton
from .run import METHODS, TERMINATIONS, Run
from .trajectory import HybridTrajectory

EPS = float(np.finfo(float).eps)
__all__ = ["simulate", "evaluate", "METHODS", "TERMINATIONS"]


def simulate(
    automaton: Automaton,
    t_span: float | Sequence[float],
    x0: Mapping[str, float] | Sequence[float] | None = None,
    mode: str | None = None,
    params: Mapping[str, Any] | None = None,
    *,
    method: str | type | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = math.inf,
    first_step: float | None = None,
    max_jumps: int = 10_000,
    t_eval: Sequence[float] | None = None,
    dense_output: bool = False,
    event_tol: float = 64 * EPS,
    event_samples: int = 4,
    ties: str = "error",
    zeno_dwell: float = 1e-9,
    zeno_window: int = 8,
    zeno_horizon: float | None = None,
    jacobian: str = "exact",
    progress: bool = False,
    max_steps: int | None = None,
    time_limit: float | None = None,
    inputs: Mapping[str, Any] | None = None,
    policy: Any = "urgent",
    backend: str = "vm",
) -> HybridTrajectory:
    """Simulate a hybrid automaton over ``t_span`` (``t_final`` or ``(t0, t_final)``;
    ``t_final < t0`` integrates backward in time, every rule mirrored).

    ``x0`` overrides (some of) the initial state, ``mode`` the initial mode,
    ``params`` parameter values (same shapes).  ``method``, ``rtol``,
    ``atol``, ``max_step`` and ``first_step`` go to the scipy stepper.
    ``t_eval`` chooses the flow samples (default: every solver step); pre- and
    post-jump samples are always kept.  ``event_tol`` is the relative tolerance
    with which relations are evaluated (a relation ``a <= b`` holds while
    ``a - b <= event_tol * (|a| + |b| + |d(a - b)/dt| |t|)``), ``event_samples``
    the number of points per scanned (sub-)interval at which crossings are looked
    for.  ``ties="error"``
    raises when two enabled transitions share the top priority;
    ``ties="declaration"`` takes the first declared.  A run of
    ``zeno_window`` consecutive jumps each less than ``zeno_dwell`` apart is
    reported as Zeno (chattering), and so is a run of ``zeno_window`` jump
    intervals shrinking by a steady ratio once the extrapolated time left to
    the accumulation point is below ``zeno_horizon`` times the time elapsed
    (default ``sqrt(max(rtol, atol))``: what the solver can resolve), and the
    accumulation point is not after ``t_final``.
    The implicit methods (Radau, BDF, LSODA when it switches to its stiff
    method) get the flow's exact Jacobian, compiled by CasADi, unless
    ``jacobian="finite-difference"`` asks for scipy's own approximation.
    ``progress=True`` shows a progress bar over simulated time (tqdm).
    ``max_steps`` (solver steps) and ``time_limit`` (seconds of computing) are
    budgets: exceeding one raises ``SimulationError`` with the trajectory so far.
    Record-only events (``hybrid.Event`` on modes or the automaton) are in
    ``traj.events``.
    ``inputs`` gives the automaton's bounded inputs their signals (name -> a number or a
    ``hybrid.Signal``: samples with zero- or first-order hold; hybrid.signals); an input
    given none is held at the centre of its range.  ``policy`` says when non-urgent
    transitions fire: ``"urgent"``, ``"lazy"``, a seed, a list of delays or a function
    (hybrid.policy).  ``backend="c"`` runs the per-step functions as machine code (compiled
    once by the system's C compiler and cached on disk, hybrid.native; the same results bit
    for bit), falling back with a warning where no compiler works.  ``backend="compiled"``
    also steps the flows in C (hybrid.stepper): Dormand-Prince 5(4) with scipy's RK45 rules,
    so the same steps as ``method="RK45"`` to rounding and the same decisions (but where a
    guard reaches its boundary within an ulp of an input's break: the two may then decide on
    either side), several times faster; ``method`` is then RK45 (the default with this backend; another is refused), and
    without a compiler the run is scipy's RK45, with a warning.  ``method`` defaults to LSODA.

    >>> import hybrid
    >>> from models import bouncing_ball
    >>> traj = hybrid.simulate(bouncing_ball.build(), 3.0)
    >>> traj.termination, len(traj.jumps)
    ('t_final', 6)
    """
    runner = Run(automaton, t_span, x0, mode, params, method=method, rtol=rtol, atol=atol, max_step=max_step,
                 first_step=first_step, max_jumps=max_jumps, t_eval=t_eval, dense_output=dense_output,
                 event_tol=event_tol, event_samples=event_samples, ties=ties, zeno_dwell=zeno_dwell,
                 zeno_window=zeno_window, zeno_horizon=zeno_horizon, jacobian=jacobian, max_steps=max_steps,
                 time_limit=time_limit, inputs=inputs, policy=policy, backend=backend)
    # numpy's floating-point warnings from inside scipy's steppers are left alone: silencing them
    # with np.errstate made every ufunc call, and so the navigation runs, about 3 % slower.
    if not progress:
        return runner.run()
    from tqdm import tqdm

    with tqdm(total=abs(runner.tf - runner.t0), desc=automaton.name, unit="s", leave=False,
              bar_format="{l_bar}{bar}| t = {n:.4g} of {total:.4g} [{elapsed}<{remaining}]") as bar:
        runner.progress = bar
        return runner.run()


def evaluate(automaton: Automaton, mode: str, state: Mapping[str, float], t: float = 0.0,
             params: Mapping[str, Any] | None = None, inputs: Mapping[str, float] | None = None) -> dict[str, float]:
    """The outputs of ``mode`` at one state and time, as name -> value (``inputs``: the
    inputs' values, by default the centres of their ranges).

    >>> from models import sampled_data
    >>> m = sampled_data.build()
    >>> evaluate(m, "hold", {"x": -2.0, "u": 0.0, "tau": 0.0})["error"]
    2.0
    """
    comp = compiled(automaton)
    info = comp.analysis.modes.get(mode)
    if info is None:
        raise ModelError(f"evaluate: mode '{mode}' does not exist")
    values = dict(automaton.initial["state"])
    unknown = set(state) - set(values)
    if unknown:
        raise ModelError(f"evaluate: unknown state(s) {', '.join(sorted(unknown))}")
    values.update({k: float(v) for k, v in state.items()})
    z = np.zeros(comp.analysis.z.shape[0])
    z[0] = t
    z[1:1 + len(values)] = [values[s] for s in automaton.all_states]
    z[1 + len(values):comp.analysis.parameters_end] = parameter_vector(automaton, dict(params or {}))
    given = dict(inputs or {})
    unknown = set(given) - set(automaton.inputs)
    if unknown:
        raise ModelError(f"evaluate: unknown input(s) {', '.join(sorted(unknown))}")
    for name, (low, high) in automaton.inputs.items():
        value = given.get(name, low + (high - low) / 2)
        if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ModelError(f"evaluate: input '{name}' needs a number (its value at t), got {value!r}")
        value = float(value)
        if not low <= value <= high:
            raise ModelError(f"evaluate: input '{name}' = {value:g} is outside its range [{low:g}, {high:g}]")
        z[comp.analysis.input_slots[name]] = value
    out = Evaluator(comp.outputs[mode], z)()
    return dict(zip(info.outputs, map(float, out)))
