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

from .compile import Evaluator, TransitionInfo, compiled, parameter_vector
from .errors import ModelError, SimulationError
from .interpolant import scalar_interpolant
from .locate import Scanner
from .model import Automaton
from .runtime import EPS, ModeRuntime, Recorder, choose, finite
from .trajectory import EventRecord, HybridTrajectory, Jump, Segment
from .zeno import ZenoMonitor, resolution_horizon

METHODS = {"RK23": integrate.RK23, "RK45": integrate.RK45, "DOP853": integrate.DOP853,
           "Radau": integrate.Radau, "BDF": integrate.BDF, "LSODA": integrate.LSODA}
TERMINATIONS = ("t_final", "terminal", "event", "zeno", "blocked", "max_jumps")
# A stepper that crawls: this many steps in a row, each shorter than this fraction of the
# span (and than max_step), would need a billion steps to finish; steps at the rounding
# level of t (64 ulps) are crawling whatever the span.
CRAWL_FRACTION, CRAWL_STEPS = 1e-9, 1000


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


class Run:
    def __init__(self, automaton, t_span, x0, mode, params, *, method, rtol, atol, max_step, first_step,
                 max_jumps, t_eval, dense_output, event_tol, event_samples, ties, zeno_dwell, zeno_window,
                 zeno_horizon, jacobian, max_steps=None, time_limit=None) -> None:
        if not isinstance(automaton, Automaton):
            raise ModelError(f"simulate: expected a hybrid.Automaton, got {type(automaton).__name__}")
        self.automaton = automaton
        t0, tf = _span(t_span)
        # Backward runs are forward runs in tau = -t (module docstring).
        self.sign = -1.0 if tf < t0 else 1.0
        self.t0, self.tf = self.sign * t0, self.sign * tf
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
            if not (np.ndim(value) == 0 and float(value) >= 0 and math.isfinite(float(value))):
                raise ModelError(f"simulate: {name} must be a finite number >= 0, got {value!r}")
        if not float(max_step) > 0:
            raise ModelError(f"simulate: max_step must be > 0, got {max_step!r}")
        if first_step is not None and not (0 < float(first_step) < math.inf):
            raise ModelError(f"simulate: first_step must be > 0 and finite, got {first_step!r}")
        self.options = {"rtol": rtol, "atol": atol, "max_step": max_step}
        self.first_step = None if first_step is None else float(first_step)
        self.max_jumps = int(max_jumps)
        self.max_steps = None if max_steps is None else int(max_steps)
        self.time_limit = None if time_limit is None else float(time_limit)
        self.dense_output = bool(dense_output)
        self.event_tol = float(event_tol)
        self.event_samples = max(0, int(event_samples))
        horizon = resolution_horizon(float(rtol), float(atol)) if zeno_horizon is None else float(zeno_horizon)
        self.zeno = ZenoMonitor(max(3, int(zeno_window)), float(zeno_dwell), horizon, self.t0, self.tf)
        self.t_eval = None
        if t_eval is not None:
            te = np.asarray(t_eval, dtype=float).reshape(-1)
            low, high = min(t0, tf), max(t0, tf)
            if len(te) and (te.min() < low or te.max() > high):
                raise ModelError("simulate: t_eval must lie within t_span")
            self.t_eval = np.sort(self.sign * te)

        comp = compiled(automaton, reverse=self.sign < 0)
        self.comp = comp
        analysis = comp.analysis
        self.analysis = analysis
        self.nc, self.nd = analysis.n_continuous, analysis.n_discrete
        self.z = np.zeros(analysis.z.shape[0])
        self.z[1 + self.nc + self.nd:] = parameter_vector(automaton, analysis, dict(params or {}))
        self.runtime = {name: ModeRuntime(info, comp, self.z, self.event_tol, self.event_samples)
                        for name, info in analysis.modes.items()}
        self.x = self._initial_state(x0)
        self.mode = mode or automaton.initial["mode"]
        if self.mode not in self.runtime:
            raise ModelError(f"simulate: mode '{self.mode}' does not exist")
        self.rec = Recorder(automaton.all_states)
        self.scanner = Scanner(self)
        self.progress = None
        # Solver work, as solve_ivp reports it: the flows finished so far, plus the running one.
        # jacobian_fallbacks: evaluations at which the exact Jacobian was not finite and a
        # difference quotient was used instead.
        self.counts = {"steps": 0, "nfev": 0, "njev": 0, "nlu": 0, "jacobian_fallbacks": 0}
        self.active = None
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
        bad = ~np.isfinite(R.reshape(4, m)).all(axis=0)
        k = int(np.flatnonzero(bad)[0]) if bad.any() else 0
        relation = rt.info.relations[k]
        owners = [f"the guard of transition '{tr.name}'" for tr in rt.transitions
                  if any(r is relation or r.text == relation.text for r in _atoms(tr.guard))]
        if k in rt.events:
            owners.append("an event")
        if rt.info.invariant is not None and any(r.text == relation.text for r in _atoms(rt.info.invariant)):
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

        def outputs_fn(traj: HybridTrajectory, name: str) -> np.ndarray:
            values = np.full(len(traj.t), np.nan)
            z = zbase.copy()
            for mode_name, info in analysis.modes.items():
                if name not in info.outputs:
                    continue
                position = list(info.outputs).index(name)
                ev = Evaluator(comp.outputs[mode_name], z)
                for k in np.nonzero(traj.mode == mode_name)[0]:
                    z[0] = traj.t[k]
                    z[1:1 + nc + nd] = traj.x[k]
                    values[k] = ev()[position]
            if not any(name in info.outputs for info in analysis.modes.values()):
                raise KeyError(f"no mode of '{automaton.name}' has an output '{name}'")
            return values

        jumps, segments, events = rec.jumps, rec.segments, rec.events
        if sign < 0:
            jumps = [Jump(-jp.t, jp.j, jp.source, jp.target, jp.label, jp.pre, jp.post) for jp in jumps]
            events = [EventRecord(-ev.t, ev.j, ev.mode, ev.name, ev.direction, ev.state) for ev in events]
            segments = [_mirrored(seg) for seg in segments]
        return HybridTrajectory(t=sign * np.asarray(rec.t, dtype=float), j=rec.j, mode=rec.mode,
                                x=np.array(rec.x).reshape(len(rec.t), -1), state_names=rec.names, jumps=jumps,
                                termination=termination, message=message,
                                zeno_time=None if zeno_time is None else sign * zeno_time, segments=segments,
                                outputs_fn=outputs_fn, automaton_name=automaton.name, stats=dict(self.counts),
                                events=events)

    # ---------------------------------------------------------------- events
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

    # ----------------------------------------------------------------- run
    def run(self) -> HybridTrajectory:
        t, x = self.t0, self.x
        j = 0
        disarmed: int | None = None
        pending: list[TransitionInfo] | None = None
        self.rec.add(t, j, self.mode, x)
        start = None
        while True:
            rt = self.runtime[self.mode]
            if rt.info.terminal:
                return self.trajectory("terminal", f"terminal mode '{self.mode}' entered at t = {self.real(t):.10g}")
            if pending is not None:
                # Decided where the crossing was located, on the truth just after it.
                enabled, pending, values = pending, None, None
            else:
                self.load(t, x)
                # Values and rates in one call: the flow that may follow starts from them.
                start = rt.state().copy()
                if not finite(start):
                    self.not_finite_relations(rt, t, x[:self.nc], start, x[self.nc:])
                values = rt.evaluate(rt.truth(t, start)).copy()
                if disarmed is not None and not values[rt.position[disarmed]]:
                    disarmed = None
                enabled = rt.enabled(values, disarmed)
            if enabled:
                tr, best = choose(enabled, self.ties)
                if len(best) > 1 and self.ties == "error":
                    raise self.fail(f"transitions '{best[0].name}' and '{best[1].name}' are enabled together with "
                                    f"equal priority {tr.priority} (give them priorities, or simulate(..., "
                                    f"ties='declaration'))", t, x)
                x = self.jump(tr, t, x, j)
                j += 1
                disarmed = tr.number if tr.target == tr.source else None
                self.mode = tr.target
                self.rec.add(t, j, self.mode, x)
                zeno = self.zeno.jump(t)
                if zeno is not None:
                    return self.trajectory("zeno", zeno[1].replace(f"{zeno[0]:.10g}", f"{self.real(zeno[0]):.10g}"),
                                           zeno_time=zeno[0])
                if len(self.rec.jumps) >= self.max_jumps:
                    return self.trajectory("max_jumps", f"max_jumps = {self.max_jumps} reached at "
                                           f"t = {self.real(t):.10g}")
                continue
            if not values[-1]:
                if disarmed is not None and values[rt.position[disarmed]]:
                    # No flow is possible, so the transition just taken may fire again.
                    pending, disarmed = [rt.transitions[rt.position[disarmed]]], None
                    continue
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' does not hold at "
                                       f"t = {self.real(t):.10g} and no guard is enabled")
            if t >= self.tf:
                return self.trajectory("t_final", f"t_final = {self.real(self.tf):g} reached")
            self.reset_events(rt, start)
            t, x, disarmed, stop, pending = self.flow(rt, t, x, j, disarmed, start)
            if stop == "t_final":
                return self.trajectory("t_final", f"t_final = {self.real(self.tf):g} reached")
            if stop == "event":
                return self.trajectory("event", f"terminal event '{self.rec.events[-1].name}' at "
                                       f"t = {self.real(t):.10g}")
            if stop == "blocked":
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' would be left at "
                                       f"t = {self.real(t):.10g} and no guard is enabled")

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
        self.rec.jumps.append(Jump(float(t), j, tr.source, tr.target, tr.name, self.rec.named(x), self.rec.named(post)))
        return post

    # ----------------------------------------------------------------- flow
    def difference_jacobian(self, rhs, time: float, y: np.ndarray, exact: np.ndarray) -> np.ndarray:
        """The exact Jacobian with its non-finite columns replaced by one-sided difference
        quotients of the flow: a flow such as sqrt(max(h, 0)) is finite on both sides of
        h = 0 but its derivative is not.  Of the two sides the flatter is taken (there
        sqrt(max(h, 0)) is constant, where a drained tank stays; the steep side makes the
        implicit stepper's Newton iteration stiff for nothing)."""
        base = rhs(time, y)
        matrix = exact.copy()
        for i in np.flatnonzero(~np.isfinite(matrix).all(axis=0)):
            step = math.sqrt(EPS) * max(1.0, abs(y[i]))
            columns = []
            for signed in (step, -step):
                shifted = y.copy()
                shifted[i] += signed
                column = (rhs(time, shifted) - base) / signed
                if finite(column):
                    columns.append(column)
            if not columns:
                state = np.concatenate([y, self.z[1 + self.nc:1 + self.nc + self.nd]])
                raise self.fail(f"the Jacobian of the flow of mode '{self.mode}' is not finite with respect to "
                                f"'{self.automaton.states[i]}', and neither is a difference quotient of the flow "
                                f"on either side", time, state)
            matrix[:, i] = min(columns, key=lambda column: float(np.abs(column).max()))
        return matrix

    def solver_options(self, rt: ModeRuntime, t: float, rhs) -> dict:
        options = dict(self.options)
        if self.first_step is not None:
            # scipy rejects a first step longer than the span: after a jump near t_final the
            # span left is shorter than the step the user asked for at the start.
            options["first_step"] = min(self.first_step, self.tf - t)
        if self.exact_jacobian and self.nc:
            nc, z, counts = self.nc, self.z, self.counts
            if rt.jacobian is None:
                rt.jacobian = Evaluator(rt.comp.flow_jacobian(self.mode), z)
            jacobian_eval = rt.jacobian

            def jac(time: float, y: np.ndarray) -> np.ndarray:
                z[0] = time
                z[1:1 + nc] = y
                # CasADi is column-major: the buffer holds J transposed (and, for one state, a
                # vector of one entry, which scipy rejects as a (1,) Jacobian).
                matrix = jacobian_eval().reshape(nc, nc).T.copy()
                if finite(matrix):
                    return matrix
                # A finite flow can have an infinite derivative (k*sqrt(max(h, 0)) at h = 0):
                # the stepper then gets a one-sided difference quotient instead.
                counts["jacobian_fallbacks"] += 1
                return self.difference_jacobian(rhs, time, y, matrix)

            options["jac"] = jac
        return options

    def flow(self, rt: ModeRuntime, t: float, x: np.ndarray, j: int, disarmed: int | None, start: np.ndarray):
        """Integrate from (t, x) until a guard becomes enabled, the invariant
        would be left, a terminal event occurs, or t_final; ``start`` holds the
        relation state at (t, x).  Returns (t, x, disarmed, stop, enabled)."""
        nc, nd, z = self.nc, self.nd, self.z
        self.load(t, x)
        discrete = x[nc:].copy()
        flow_eval = rt.flow

        def rhs(time: float, y: np.ndarray) -> np.ndarray:
            z[0] = time
            z[1:1 + nc] = y
            return flow_eval().copy()

        y0 = x[:nc].copy()
        if nc == 0:
            # A purely discrete automaton: integrate a dummy zero state so that time still flows.
            rhs_used = lambda time, y: np.zeros(1)  # noqa: E731
            y0 = np.zeros(1)
        else:
            rhs_used = rhs
            d0 = rhs(t, y0)
            if not finite(d0):
                self.check_finite(d0, f"the flow of mode '{self.mode}'", t, x)
        segment = Segment(j, self.mode, t, t, [t], [], discrete)
        self.rec.segments.append(segment)
        options = self.solver_options(rt, t, rhs)
        self.fold_counts()
        try:
            solver = self.method(rhs_used, t, y0, self.tf, **options)
        except ValueError as exc:
            raise ModelError(f"simulate: the solver rejected its options: {exc}") from None
        self.active = solver
        counts = self.counts
        m = rt.m
        if m:
            self.load(t, x)
            rt.prev[0] = t
            rt.prev[2:] = start
            rt.Z[:] = z  # discrete states and parameters stay put during the flow
        t_prev, y_prev = t, y0[:nc].copy()
        stalled = crawling = 0
        crawl = max(CRAWL_FRACTION * (self.tf - self.t0), 64.0 * EPS * max(abs(self.t0), abs(self.tf)))
        keep_dense, t_eval, mode = self.dense_output, self.t_eval, self.mode
        record_t, record_j, record_mode, record_x = self.rec.t.append, self.rec.j.append, self.rec.mode.append, self.rec.x.append
        while True:
            try:
                message = solver.step()
            except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                # e.g. BDF's finite-difference Jacobian meeting a NaN of the flow in a trial step.
                state = np.concatenate([solver.y[:nc], discrete])
                raise self.fail(f"the ODE solver failed in mode '{self.mode}': {exc} (raised by scipy's "
                                f"{self.method.__name__} while trying a step from this state; is the flow "
                                f"defined just past it?)", solver.t, state) from None
            if solver.status == "failed":
                y_bad = solver.y
                self.load(solver.t, np.concatenate([y_bad[:nc], discrete]))
                values = flow_eval()
                what = (f"the flow of mode '{self.mode}' is not finite" if not np.all(np.isfinite(values))
                        else f"the ODE solver failed in mode '{self.mode}': {message}")
                raise self.fail(what, solver.t, np.concatenate([y_bad[:nc], discrete]))
            counts["steps"] += 1
            t_new = solver.t
            y_new = solver.y if nc else solver.y[:0]
            if t_new <= t_prev and solver.status == "running":
                # scipy's LSODA can report success without advancing (seen on x' = x**2 near its
                # blow-up): without this the loop would never end.
                stalled += 1
                if stalled >= 10:
                    raise self.fail(f"the ODE solver makes no progress in mode '{self.mode}' "
                                    f"(a state may be escaping to infinity)", t_new,
                                    np.concatenate([y_new, discrete]))
                continue
            stalled = 0
            self.watch(t_prev, t_new, y_new, discrete, solver)
            if (t_new - t_prev < crawl and t_new - t_prev < self.options["max_step"]
                    and solver.status == "running"):
                crawling += 1
                if crawling >= CRAWL_STEPS:
                    raise self.fail(f"the ODE solver crawls in mode '{self.mode}': {CRAWL_STEPS} steps in a row "
                                    f"shorter than {crawl:.3g} (last {t_new - t_prev:.3g}): it would need over a billion steps; the "
                                    f"solution may be escaping to infinity or the problem be stiff for "
                                    f"{self.method.__name__}", t_new, np.concatenate([y_new, discrete]))
            else:
                crawling = 0
            dense = None
            if m:
                z[0] = t_new
                z[1:1 + nc] = y_new
                rt.check()
                current, status = rt.check.results
                if not (math.isfinite(status[1]) or (finite(current) and finite(y_new))):
                    if not finite(y_new):
                        raise self.fail(f"the flow of mode '{self.mode}' is not finite", t_new,
                                        np.concatenate([y_new, discrete]))
                    self.not_finite_relations(rt, t_new, y_new, current, discrete)
                if status[0]:
                    dense = solver.dense_output()
                    event = self.scanner.step(rt, dense, scalar_interpolant(dense), t_prev, rt.prev[2:].copy(),
                                              y_prev, t_new, current.copy(), y_new, discrete, disarmed,
                                              resolved=not status[2])
                    t_event, y_event, disarmed, stop, enabled = event
                    if stop is not None:
                        x_event = np.concatenate([y_event, discrete])
                        self.finish_segment(segment, dense, t_event)
                        self.rec.add(t_event, j, self.mode, x_event)
                        return t_event, x_event, disarmed, stop, enabled
                else:
                    disarmed = rt.still_held(disarmed, rt.truth(t_new, current))
                    self.track_events(rt, current)
                rt.prev[0] = t_new
                rt.prev[2:] = current
            elif not finite(y_new):
                raise self.fail(f"the flow of mode '{self.mode}' is not finite", t_new, np.concatenate([y_new, discrete]))
            if keep_dense or t_eval is not None:
                dense = dense or solver.dense_output()
                self.finish_segment(segment, dense, t_new)
                self.record_flow(t_prev, t_new, dense, y_new, j, discrete)
                y_prev = y_new.copy()
            else:
                # Recorder.add inlined (bound appends, no float conversions): this runs every step.
                segment.t_end = t_new
                record_t(t_new)
                record_j(j)
                record_mode(mode)
                sample = np.concatenate([y_new, discrete]) if nd else y_new.copy()
                record_x(sample)
                y_prev = sample[:nc]  # the recorded copy: nothing writes to it
            t_prev = t_new
            if self.progress is not None:
                self.progress.update(self.sign * (self.real(t_new) - self.real(self.t0)) - self.progress.n)
            if solver.status == "finished" or t_new >= self.tf:
                x_end = np.concatenate([y_new, discrete])
                return t_new, x_end, disarmed, "t_final", None

    def watch(self, t_prev: float, t_new: float, y_new: np.ndarray, discrete: np.ndarray, solver) -> None:
        """The step and wall-clock budgets (max_steps, time_limit)."""
        if self.max_steps is not None and self.counts["steps"] > self.max_steps:
            raise self.fail(f"max_steps = {self.max_steps} solver steps taken in mode '{self.mode}'", t_new,
                            np.concatenate([y_new, discrete]))
        if self.time_limit is not None and clock.monotonic() - self.started > self.time_limit:
            raise self.fail(f"time_limit = {self.time_limit:g} s of computing time exceeded in mode "
                            f"'{self.mode}'", t_new, np.concatenate([y_new, discrete]))

    def finish_segment(self, segment: Segment, dense, t_end: float) -> None:
        if self.dense_output and dense is not None:
            segment.interpolants.append(dense)
            segment.times.append(t_end)
        segment.t_end = t_end

    def record_flow(self, t_prev, t_new, dense, y_new, j, discrete) -> None:
        if self.t_eval is None:
            self.rec.add(t_new, j, self.mode, np.concatenate([y_new, discrete]) if self.nd else y_new)
            return
        inside = self.t_eval[(self.t_eval > t_prev) & (self.t_eval <= t_new)]
        for te in inside:
            y = np.asarray(dense(te)).reshape(-1)[:self.nc]
            self.rec.add(float(te), j, self.mode, np.concatenate([y, discrete]))


def _atoms(condition):
    from .expr import relations

    return relations(condition)


def _mirrored(seg: Segment) -> Segment:
    """A segment of a backward run in real time (interpolants take t = -tau)."""
    interpolants = [(lambda t, dense=dense: dense(-np.asarray(t, dtype=float))) for dense in reversed(seg.interpolants)]
    return Segment(seg.j, seg.mode, -seg.t_end, -seg.t_start, [-t for t in reversed(seg.times)], interpolants,
                   seg.discrete)
