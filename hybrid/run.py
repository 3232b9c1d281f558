"""One simulation run on the hybrid time domain: flows driven step by step on
a scipy stepper, jumps, record-only events, and the end of the run
(docs/semantics.md).  ``hybrid.simulate`` builds a :class:`Run` and calls it.

Backward integration (``t_final < t0``) runs forward in ``tau = -t`` on the
automaton compiled with ``t = -tau`` and the flows negated
(``compiled(automaton, reverse=True)``), so that every rule (urgency, the
first instant a guard holds, Zeno, held-back transitions) is mirrored by
construction; times are mapped back when the trajectory is made.
"""

from __future__ import annotations

import math
import time as clock
from collections.abc import Mapping

import numpy as np
from scipy import integrate

from .analysis import TransitionInfo, parameter_vector
from .compile import Evaluator, compiled
from .errors import ModelError, SimulationError
from .conditions import relations
from .locate import Scanner
from .model import Automaton
from .runtime import ModeRuntime, Recorder, choose, finite
from .workspace import Workspace
from .policy import Policy
from .signals import InputSchedule
from .trajectory import EventRecord, HybridTrajectory, Jump, Segment
from .flows import Flows
from .recorded_events import RecordedEvents
from .stepper import CompiledFlow
from .zeno import ZenoMonitor, resolution_horizon

METHODS = {"RK23": integrate.RK23, "RK45": integrate.RK45, "DOP853": integrate.DOP853,
           "Radau": integrate.Radau, "BDF": integrate.BDF, "LSODA": integrate.LSODA}
BACKENDS = ("vm", "c", "compiled")
TERMINATIONS = ("t_final", "terminal", "event", "zeno", "blocked", "max_jumps")


def default_method(backend: str) -> str:
    """The method when none is given: LSODA, or on the compiled stepper its own RK45."""
    return "RK45" if backend == "compiled" else "LSODA"


def _span(t_span) -> tuple[float, float]:
    if np.ndim(t_span) == 0:
        t0, tf = 0.0, float(t_span)
    else:
        if len(t_span) != 2:
            raise ModelError("simulate: t_span must be t_final or (t0, t_final)")
        t0, tf = map(float, t_span)
    if not (math.isfinite(t0) and math.isfinite(tf)):
        raise ModelError(f"simulate: t_span ({t0}, {tf}) must be finite")
    return t0, tf


class Run(Flows, CompiledFlow, RecordedEvents):
    def __init__(self, automaton, t_span, x0, mode, params, *, method, rtol, atol, max_step, first_step,
                 max_jumps, t_eval, dense_output, event_tol, event_samples, ties, zeno_dwell, zeno_window,
                 zeno_horizon, jacobian, max_steps=None, time_limit=None, inputs=None, policy="urgent",
                 backend="vm") -> None:
        if not isinstance(automaton, Automaton):
            raise ModelError(f"simulate: expected a hybrid.Automaton, got {type(automaton).__name__}")
        self.automaton = automaton
        t0, tf = _span(t_span)
        # Backward runs are forward runs in tau = -t (module docstring).
        self.sign = -1.0 if tf < t0 else 1.0
        self.t0, self.tf = self.sign * t0, self.sign * tf
        if method is None:
            method = default_method(backend)
        if isinstance(method, str):
            if method not in METHODS:
                raise ModelError(f"simulate: unknown method '{method}' (choose from {', '.join(METHODS)})")
            method = METHODS[method]
        if not (isinstance(method, type) and issubclass(method, integrate.OdeSolver)):
            raise ModelError("simulate: method must be a name or a scipy.integrate.OdeSolver subclass")
        self.method = method
        if ties not in ("error", "declaration"):
            raise ModelError("simulate: ties must be 'error' or 'declaration'")
        self.ties = ties
        if jacobian not in ("exact", "finite-difference"):
            raise ModelError("simulate: jacobian must be 'exact' or 'finite-difference'")
        # scipy's implicit steppers take a Jacobian callable; the explicit ones have no use for it.
        self.exact_jacobian = jacobian == "exact" and issubclass(method, (integrate.Radau, integrate.BDF,
                                                                          integrate.LSODA))
        for name, value in (("rtol", rtol), ("atol", atol), ("event_tol", event_tol)):
            scalar = type(value) is float or np.ndim(value) == 0
            if not (scalar and float(value) >= 0 and math.isfinite(float(value))):
                raise ModelError(f"simulate: {name} must be a finite number >= 0, got {value!r}")
        if not float(atol) > 0:
            # With atol = 0 scipy's error norm divides by |y|: LSODA fails with "illegal input", and
            # the Runge-Kutta steppers never finish once a state passes through 0 (a bounce).
            raise ModelError(f"simulate: atol must be > 0, got {atol!r} (an absolute tolerance below the "
                             "states' scale, e.g. 1e-12, is as good as pure relative control)")
        if not float(max_step) > 0:
            raise ModelError(f"simulate: max_step must be > 0, got {max_step!r}")
        if first_step is not None and not (0 < float(first_step) < math.inf):
            raise ModelError(f"simulate: first_step must be > 0 and finite, got {first_step!r}")
        self.options = {"rtol": rtol, "atol": atol, "max_step": max_step}
        self.first_step = None if first_step is None else float(first_step)
        if isinstance(max_jumps, bool) or not isinstance(max_jumps, (int, np.integer)) or max_jumps < 0:
            raise ModelError(f"simulate: max_jumps must be an integer >= 0, got {max_jumps!r}")
        self.max_jumps = int(max_jumps)
        self.max_steps = None if max_steps is None else int(max_steps)
        self.time_limit = None if time_limit is None else float(time_limit)
        self.dense_output = bool(dense_output)
        self.event_tol = float(event_tol)
        # At least one interior point: a refinement must cut its interval.
        self.event_samples = max(1, int(event_samples))
        horizon = resolution_horizon(float(rtol), float(atol)) if zeno_horizon is None else float(zeno_horizon)
        self.zeno = ZenoMonitor(max(3, int(zeno_window)), float(zeno_dwell), horizon, self.t0, self.tf, self.sign)
        self.t_eval = None
        if t_eval is not None:
            te = np.asarray(t_eval, dtype=float).reshape(-1)
            low, high = min(t0, tf), max(t0, tf)
            if len(te) and (te.min() < low or te.max() > high):
                raise ModelError("simulate: t_eval must lie within t_span")
            self.t_eval = np.sort(self.sign * te)

        comp = compiled(automaton, reverse=self.sign < 0)
        if backend not in BACKENDS:
            raise ModelError(f"simulate: backend must be 'vm' (CasADi's virtual machine), 'c' (compiled functions) "
                             f"or 'compiled' (the compiled stepper), got {backend!r}")
        if backend == "compiled" and method is not integrate.RK45:
            raise ModelError(f"simulate: backend='compiled' steps with Dormand-Prince 5(4), scipy's RK45; method "
                             f"{method.__name__} is not compiled (leave method out, or give 'RK45')")
        self.backend = backend
        if backend in ("c", "compiled"):
            from .native import NativeUnavailable
            try:
                comp = comp.native()
                if backend == "compiled":
                    from .stepper import library
                    library()
            except NativeUnavailable as exc:
                import warnings

                fallback = ("CasADi's virtual machine is used" if backend == "c" else
                            "scipy's RK45 (the same method, stepped from Python) is used")
                warnings.warn(f"simulate: backend='{backend}' is not available ({exc}); {fallback}",
                              RuntimeWarning, stacklevel=3)
                self.backend = "vm"
        self.comp = comp
        analysis = comp.analysis
        self.analysis = analysis
        self.nc, self.nd = analysis.n_continuous, analysis.n_discrete
        parameters = parameter_vector(automaton, dict(params or {}))
        if inputs and not automaton.inputs:
            raise ModelError(f"simulate: inputs given, but '{automaton.name}' declares no inputs")
        # self.tf is the run's end; self.horizon the end of the inputs' current pieces, where a
        # flow stops so that the next pieces are loaded (hybrid.signals).
        self.horizon = self.tf
        self.schedule = InputSchedule(automaton.inputs, inputs, self.sign) if automaton.inputs else None
        self.policy = Policy(policy, analysis, self.tf)
        if analysis.deadline_slots and self.sign < 0:
            raise ModelError("simulate: a backward run of an automaton with non-urgent transitions is not "
                             "supported (when a may transition fires is chosen forward in time)")
        self.x = self._initial_state(x0)
        self.mode = mode or automaton.initial["mode"]
        if self.mode not in analysis.modes:
            raise ModelError(f"simulate: mode '{self.mode}' does not exist")
        # The run's buffer z and its modes' evaluators, kept from an earlier run of the same compiled
        # automaton and tolerances where one has ended (making them cost about 1 ms a run: an eighth
        # of the ball's 40 bounces on the compiled path); z is cleared for this run.  Taken after
        # every check above, so that a run refused holds none.
        self.workspace = Workspace.take(comp, (self.event_tol, self.event_samples, float(rtol), float(atol)))
        self.z = self.workspace.z
        self.z[1 + self.nc + self.nd:analysis.parameters_end] = parameters
        self.runtime = self.workspace.runtimes
        if self.schedule is not None:
            self.advance_inputs(self.t0)
        self.rec = Recorder(automaton.all_states)
        self.scanner = Scanner(self)
        self.progress = None
        # Solver work, as solve_ivp reports it: the flows finished so far, plus the running one.
        # jacobian_fallbacks: evaluations at which the exact Jacobian was not finite and a
        # difference quotient was used instead; scanned_steps: steps the per-step check flagged
        # and the scanner sampled; scans: the scanner's compiled calls (refinements included);
        # direct_steps: flagged steps located without a scan (every moving relation crosses once).
        self.counts = {"steps": 0, "nfev": 0, "njev": 0, "nlu": 0, "jacobian_fallbacks": 0, "exact_jacobians": 0,
                       "scanned_steps": 0, "scans": 0, "direct_steps": 0}
        self.active = None
        self._twins: dict[str, dict] = {}
        self._twin_of: dict[tuple[int, str], int | None] = {}  # (transition, mode) -> its twin there
        self.signs: dict[str, np.ndarray] = {}
        self.event_counts: dict[str, int] = {}
        self.started = clock.monotonic()

    def _initial_state(self, x0) -> np.ndarray:
        automaton = self.automaton
        names = automaton.all_states
        state = dict(automaton.initial["state"])
        if x0 is not None:
            if isinstance(x0, Mapping):
                for key, value in x0.items():
                    if key not in state:
                        raise ModelError(f"simulate: x0 names unknown state '{key}' (states: {', '.join(names)})")
                    state[key] = float(value)
            else:
                values = np.asarray(x0, dtype=float).reshape(-1)
                if len(values) != len(names):
                    raise ModelError(f"simulate: x0 has {len(values)} values, the automaton has {len(names)} states")
                state = dict(zip(names, values))
        for key, value in state.items():
            if not math.isfinite(value):
                raise ModelError(f"simulate: initial value of '{key}' is not finite")
            if key in automaton.discrete and value != round(value):
                raise ModelError(f"simulate: discrete state '{key}' needs an integer, got {value}")
        return np.array([state[n] for n in names], dtype=float)

    # ---------------------------------------------------------------- utils
    def advance_inputs(self, t: float) -> None:
        """Load the inputs' pieces holding just after t; the next flow ends where they do."""
        start = self.analysis.parameters_end
        self.schedule.load(t, self.z[start:start + 3 * len(self.schedule.names)])
        self.horizon = min(self.tf, self.schedule.next_edge(t))

    def real(self, tau: float) -> float:
        """Time as the user reads it (tau is -t in a backward run)."""
        return self.sign * tau

    def load(self, t: float, x: np.ndarray) -> None:
        self.z[0] = t
        self.z[1:1 + self.nc + self.nd] = x

    def state_at(self, rt: ModeRuntime, t: float, y: np.ndarray) -> np.ndarray:
        """The relation state R of mode ``rt`` at time t and continuous state y."""
        self.z[0] = t
        self.z[1:1 + self.nc] = y
        return rt.state().copy()

    def values_at(self, rt: ModeRuntime, t: float, y: np.ndarray) -> np.ndarray:
        """The relations' values g alone (hybrid.compile, relation_values) at (t, y)."""
        self.z[0] = t
        self.z[1:1 + self.nc] = y
        return rt.values().copy()

    def fold_counts(self) -> None:
        if self.active is not None:
            for key in ("nfev", "njev", "nlu"):
                self.counts[key] += int(getattr(self.active, key, 0))
            self.active = None

    def fail(self, message: str, t: float, x: np.ndarray) -> SimulationError:
        traj = self.trajectory("error", message)
        state = self.rec.named(x)
        return SimulationError(f"{message} (t = {self.real(t):.10g}, mode '{self.mode}', state {state})",
                               t=self.real(t), mode=self.mode, state=state, trajectory=traj)

    def check_finite(self, values: np.ndarray, what: str, t: float, x: np.ndarray) -> None:
        if not finite(values):
            raise self.fail(f"{what} is not finite", t, x)

    def not_finite_relations(self, rt: ModeRuntime, t: float, y: np.ndarray, R: np.ndarray,
                             discrete: np.ndarray) -> None:
        """Raise, naming the guard, invariant or event and the relation whose value (or
        rate) is not finite."""
        m = rt.m
        bad = ~np.isfinite(R[:len(R) - m].reshape(-1, m)).all(axis=0)
        k = int(np.flatnonzero(bad)[0]) if bad.any() else 0
        relation = rt.info.relations[k]
        index = rt.info.atom_index  # the positions the compiled functions gave the atoms
        owners = [f"the guard of transition '{tr.name}'" for tr in rt.transitions
                  if any(index.get(id(r)) == k for r in relations(tr.guard))]
        if k in rt.events:
            owners.append("an event")
        if rt.info.invariant is not None and any(index.get(id(r)) == k for r in relations(rt.info.invariant)):
            owners.append(f"the invariant of mode '{rt.name}'")
        what = " and ".join(owners) or f"a relation of mode '{rt.name}'"
        raise self.fail(f"{what} is not finite (relation '{relation.text}', in mode '{rt.name}')", t,
                        np.concatenate([y, discrete]))

    def trajectory(self, termination: str, message: str, zeno_time: float | None = None) -> HybridTrajectory:
        self.fold_counts()
        rec, sign = self.rec, self.sign
        comp = compiled(self.automaton)
        analysis = comp.analysis
        zbase = self.z.copy()
        nc, nd = self.nc, self.nd
        automaton = self.automaton
        schedule, inputs_at = self.schedule, analysis.parameters_end

        def outputs_fn(traj: HybridTrajectory, name: str) -> np.ndarray:
            values = np.full(len(traj.t), np.nan)
            z = zbase.copy()
            for mode_name, info in analysis.modes.items():
                if name not in info.outputs:
                    continue
                ev = Evaluator(comp.output(mode_name, name), z)
                for k in np.nonzero(traj.mode == mode_name)[0]:
                    z[0] = traj.t[k]
                    z[1:1 + nc + nd] = traj.x[k]
                    if schedule is not None:
                        schedule.load(sign * traj.t[k], z[inputs_at:inputs_at + 3 * len(schedule.names)])
                    values[k] = ev()[0]
            if not any(name in info.outputs for info in analysis.modes.values()):
                raise KeyError(f"no mode of '{automaton.name}' has an output '{name}'")
            return values

        jumps = [Jump(t, j, source, target, label, rec.named(pre), rec.named(post))
                 for t, j, source, target, label, pre, post in rec.jumps]
        segments, events = rec.segments, rec.events
        if sign < 0:
            jumps = [Jump(-jp.t, jp.j, jp.source, jp.target, jp.label, jp.pre, jp.post) for jp in jumps]
            events = [EventRecord(-ev.t, ev.j, ev.mode, ev.name, ev.direction, ev.state) for ev in events]
            segments = [_mirrored(seg) for seg in segments]
        return HybridTrajectory(t=sign * np.asarray(rec.t, dtype=float), j=rec.j, mode=rec.mode,
                                x=np.array(rec.x).reshape(len(rec.t), -1), state_names=rec.names, jumps=jumps,
                                discrete=automaton.discrete,
                                output_names=list(dict.fromkeys(n for info in analysis.modes.values()
                                                                for n in info.outputs)),
                                termination=termination, message=message,
                                zeno_time=None if zeno_time is None else sign * zeno_time, segments=segments,
                                outputs_fn=outputs_fn, automaton_name=automaton.name, stats=dict(self.counts),
                                events=events, inputs=self.schedule.signals if self.schedule is not None else None,
                                input_side=self.schedule.side if self.schedule is not None else "right")

    # ----------------------------------------------------------------- run
    def run(self) -> HybridTrajectory:
        try:
            return self._run()
        finally:
            # (what the trajectory keeps is copied out of the workspace: the next run may take it)
            self.workspace.give_back()

    def _run(self) -> HybridTrajectory:
        t, x = self.t0, self.x
        j = 0
        disarmed: int | None = None
        pending: list[TransitionInfo] | None = None
        self.rec.add(t, j, self.mode, x)
        if self.policy.arms(self.mode):
            self.policy.arm(self.mode, t, self.z, self.rec.named(x))
        start = None
        entered = True  # a flow after a jump (or the start) takes the events' signs afresh
        flow = self.flow_compiled if self.backend == "compiled" else self.flow
        while True:
            if self.schedule is not None and self.horizon <= t < self.tf:
                self.advance_inputs(t)
            rt = self.runtime[self.mode]
            if rt.info.terminal:
                return self.trajectory("terminal", f"terminal mode '{self.mode}' entered at t = {self.real(t):.10g}")
            if pending is not None:
                # Decided where the crossing was located, on the truth just after it.
                enabled, pending, values = pending, None, None
            else:
                self.load(t, x)
                # Values and rates in one call: the flow that may follow starts from them.
                start = rt.step_state().copy()
                if not finite(start):
                    self.not_finite_relations(rt, t, x[:self.nc], start, x[self.nc:])
                values = rt.evaluate(rt.truth(t, start))
                if disarmed is not None and not values[rt.position[disarmed]]:
                    disarmed = None
                enabled = rt.enabled(values, disarmed)
            if enabled:
                if len(self.rec.jumps) >= self.max_jumps:  # max_jumps = 0: not even the first
                    return self.trajectory("max_jumps", f"max_jumps = {self.max_jumps} reached at "
                                           f"t = {self.real(t):.10g}")
                tr, best = choose(enabled, self.ties)
                if len(best) > 1 and self.ties == "error":
                    first, second = (self.automaton.transitions[b.template] for b in best[:2])
                    raise self.fail(f"transitions '{best[0].name}' (guard {first.guard}) and '{best[1].name}' "
                                    f"(guard {second.guard}) are enabled together with equal priority "
                                    f"{tr.priority} (give them priorities, or simulate(..., ties='declaration'), "
                                    f"hybrid simulate --ties declaration)", t, x)
                x = self.jump(tr, t, x, j)
                j += 1
                # Held back: the transition just taken (a self-loop), or the same transition out of
                # the new mode (in a composition another component's jump changes the product mode,
                # and the bounce just taken must not fire again at once from the new one).
                held = tr.number if tr.target == tr.source else self.twin(tr, tr.target)
                if held is None and disarmed is not None:
                    held = self.twin(self.analysis.transitions[disarmed], tr.target)
                disarmed = held
                self.mode = tr.target
                self.rec.add(t, j, self.mode, x, fresh=True)  # (the reset's own copy)
                if self.policy.arms(self.mode):
                    self.policy.arm(self.mode, t, self.z, self.rec.named(x))
                entered = True
                zeno = self.zeno.jump(t)
                if zeno is not None:
                    return self.trajectory("zeno", zeno[1], zeno_time=zeno[0])
                if len(self.rec.jumps) >= self.max_jumps:
                    return self.trajectory("max_jumps", f"max_jumps = {self.max_jumps} reached at "
                                           f"t = {self.real(t):.10g}")
                continue
            if not values[-1]:
                if disarmed is not None and values[rt.position[disarmed]]:
                    # No flow is possible, so the transition just taken may fire again.
                    pending, disarmed = [rt.transitions[rt.position[disarmed]]], None
                    continue
                pending = self.forced(rt, t, x, disarmed)
                if pending:
                    continue
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' does not hold at "
                                       f"t = {self.real(t):.10g} and no guard is enabled")
            if t >= self.tf:
                return self.trajectory("t_final", f"t_final = {self.real(self.tf):g} reached")
            if rt.invariant_le and rt.leaving_now(start):
                pending = self.forced(rt, t, x, disarmed)
                if pending:
                    continue
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' would be left at "
                                       f"t = {self.real(t):.10g} and no guard is enabled")
            if entered:
                self.reset_events(rt, start)
            elif self.events_across_break(rt, t, x, start):
                return self.trajectory("event", f"terminal event '{self.rec.events[-1].name}' at "
                                       f"t = {self.real(t):.10g}")
            entered = False
            t, x, disarmed, stop, pending = flow(rt, t, x, j, disarmed, start)
            if stop == "t_final" and t < self.tf:
                continue  # the end of an input's piece (advance_inputs at the loop's top)
            if stop in ("jump", "blocked") and self.schedule is not None and self.horizon <= t < self.tf:
                # Located at a piece's end: what holds there is decided on the next piece (signals
                # are right-continuous), at the loop's top, not on the truth the old piece gives.
                pending = None
                continue
            if stop == "t_final":
                if self.events_at_the_end(rt, t, x):
                    return self.trajectory("event", f"terminal event '{self.rec.events[-1].name}' at "
                                           f"t = {self.real(t):.10g}")
                return self.trajectory("t_final", f"t_final = {self.real(self.tf):g} reached")
            if stop == "event":
                return self.trajectory("event", f"terminal event '{self.rec.events[-1].name}' at "
                                       f"t = {self.real(t):.10g}")
            if stop == "blocked":
                pending = self.forced(rt, t, x, disarmed)
                if pending:
                    continue
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' would be left at "
                                       f"t = {self.real(t):.10g} and no guard is enabled")

    def twin(self, tr: TransitionInfo, mode: str) -> int | None:
        """The transition out of ``mode`` that is ``tr`` again: the same label, guard, reset and
        family member (a component's transition in two product modes), or None."""
        key = (tr.number, mode)
        if key not in self._twin_of:
            twins = self._twins.get(mode)
            if twins is None:
                twins = self._twins[mode] = {}
                for other in self.analysis.modes[mode].transitions:
                    twins.setdefault(self._identity(other), other.number)
            self._twin_of[key] = twins.get(self._identity(tr))
        return self._twin_of[key]

    def _identity(self, tr: TransitionInfo) -> tuple:
        written = self.automaton.transitions[tr.template]
        return (written.label, written.guard, tuple(sorted(written.reset.items())), tr.family_index, written.urgent)

    def forced(self, rt: ModeRuntime, t: float, x: np.ndarray, disarmed: int | None) -> list[TransitionInfo]:
        """The may transitions enabled at (t, x) when the flow cannot go on: every policy
        takes one before the invariant is left (an empty list: none is enabled)."""
        if not self.policy.release(rt.name, self.z):
            return []
        self.load(t, x)
        values = rt.evaluate(rt.truth(t, rt.step_state()))
        return rt.enabled(values, disarmed)

    def jump(self, tr: TransitionInfo, t: float, x: np.ndarray, j: int) -> np.ndarray:
        self.load(t, x)
        post = self.runtime[tr.source].resets[tr.number]().copy()
        if not finite(post):
            self.check_finite(post, f"the reset of transition '{tr.name}'", t, x)
        if self.nd:
            disc = post[self.nc:]
            rounded = np.round(disc)
            if np.any(np.abs(disc - rounded) > 1e-9):
                bad = self.automaton.discrete[int(np.argmax(np.abs(disc - rounded)))]
                raise self.fail(f"the reset of transition '{tr.name}' gives discrete state '{bad}' a "
                                f"non-integer value", t, x)
            post[self.nc:] = rounded
        # (the Jump, with its states by name, is made with the trajectory: a run never mutates x or post)
        self.rec.jumps.append((float(t), j, tr.source, tr.target, tr.name, x, post))
        return post


def _mirrored(seg: Segment) -> Segment:
    """A segment of a backward run in real time (interpolants take t = -tau)."""
    interpolants = [(lambda t, dense=dense: dense(-np.asarray(t, dtype=float))) for dense in reversed(seg.interpolants)]
    return Segment(seg.j, seg.mode, -seg.t_end, -seg.t_start, [-t for t in reversed(seg.times)], interpolants,
                   seg.discrete)
