"""Flows: one flow interval driven step by step on a scipy stepper (docs/semantics.md,
"Flows", "Finding crossings inside a solver step", "Termination" for stalls, crawling
and budgets, "Errors" for the Jacobian fallback).  A mixin of hybrid.run.Run, whose
state (buffers, runtime, recorder, scanner, options) it uses."""

from __future__ import annotations

import math
import time as clock

import numpy as np

from .compile import Evaluator
from .errors import ModelError, SimulationError
from .runtime import EPS, ModeRuntime, finite
from .trajectory import Segment

# A stepper that crawls: this many steps in a row, each shorter than this fraction of the
# span (and than max_step), would need a billion steps to finish; steps at the rounding
# level of t (64 ulps) are crawling whatever the span.
CRAWL_FRACTION, CRAWL_STEPS = 1e-9, 1000
#: A flow this many ulps long (or shorter) to t_final is one Euler step, not a solver run.
TINY_SPAN_ULPS = 8


class Flows:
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

    def first_step_at(self, t: float) -> float | None:
        """The user's first step for a flow from t (None: the stepper chooses)."""
        if self.first_step is None:
            return None
        # scipy rejects a first step longer than the span: after a jump near t_final the
        # span left is shorter than the step the user asked for at the start.
        return min(self.first_step, self.horizon - t)

    def solver_options(self, rt: ModeRuntime, t: float) -> dict:
        options = dict(rt.driver[1])
        first = self.first_step_at(t)
        if first is not None:
            options["first_step"] = first
        return options

    def driver(self, rt: ModeRuntime) -> tuple:
        """(flow, options) of a mode for the stepper, built once per mode and run."""
        nc, z, counts = self.nc, self.z, self.counts
        flow_eval = rt.flow

        def rhs(time: float, y: np.ndarray) -> np.ndarray:
            z[0] = time
            z[1:1 + nc] = y
            return flow_eval().copy()

        options = dict(self.options)
        if self.exact_jacobian and nc:
            if rt.jacobian is None:
                rt.jacobian = Evaluator(rt.comp.flow_jacobian(rt.name), z)
            jacobian_eval = rt.jacobian

            def jac(time: float, y: np.ndarray) -> np.ndarray:
                z[0] = time
                z[1:1 + nc] = y
                # CasADi is column-major: the buffer holds J transposed (and, for one state, a
                # vector of one entry, which scipy rejects as a (1,) Jacobian).
                matrix = jacobian_eval().reshape(nc, nc).T.copy()
                counts["exact_jacobians"] += 1
                if finite(matrix):
                    return matrix
                # A finite flow can have an infinite derivative (k*sqrt(max(h, 0)) at h = 0):
                # the stepper then gets a one-sided difference quotient instead.
                counts["jacobian_fallbacks"] += 1
                return self.difference_jacobian(rhs, time, y, matrix)

            options["jac"] = jac
        return rhs, options

    def start_flow(self, rt: ModeRuntime, t: float, x: np.ndarray, j: int, disarmed: int | None) -> tuple:
        """What every flow does first: the flow's rate at its start (a non-finite one is an
        error), its segment, and a flow a few ulps long done at once.  Returns (segment, y0,
        rate, discrete, early), early being the flow's outcome when it is already over."""
        nc = self.nc
        self.load(t, x)
        discrete = x[nc:].copy()
        if rt.driver is None:
            rt.driver = self.driver(rt)
        y0 = x[:nc].copy()
        if nc == 0:
            # A purely discrete automaton: integrate a dummy zero state so that time still flows.
            y0 = d0 = np.zeros(1)
        else:
            d0 = rt.flow().copy()  # (the rate at z, which holds (t, x))
            if not finite(d0):
                self.check_finite(d0, f"the flow of mode '{self.mode}'", t, x)
        segment = Segment(j, self.mode, t, t, [t], [], discrete)
        self.rec.segments.append(segment)
        span = self.horizon - t
        if 0.0 < span <= TINY_SPAN_ULPS * math.ulp(max(abs(t), abs(self.horizon))):
            # A jump landed a few ulps before t_final (0.5 + ... + 0.5 summed in floats): scipy's
            # LSODA rejects so short an interval ("illegal input"), and no guard can be crossed
            # in it beyond the event tolerance.  One explicit Euler step is exact to O(span^2).
            y_end = y0 + span * d0 if nc else y0[:0]
            x_end = np.concatenate([y_end, discrete])
            segment.t_end = self.horizon
            self.rec.add(self.horizon, j, self.mode, x_end)
            return segment, y0, d0, discrete, (self.horizon, x_end, disarmed, "t_final", None)
        return segment, y0, d0, discrete, None

    def flow(self, rt: ModeRuntime, t: float, x: np.ndarray, j: int, disarmed: int | None, start: np.ndarray):
        """Integrate from (t, x) until a guard becomes enabled, the invariant
        would be left, a terminal event occurs, or t_final; ``start`` holds the
        relation state at (t, x).  Returns (t, x, disarmed, stop, enabled)."""
        nc, nd = self.nc, self.nd
        segment, y0, _, discrete, early = self.start_flow(rt, t, x, j, disarmed)
        if early is not None:
            return early
        rhs = rt.driver[0]
        rhs_used = rhs if nc else (lambda time, y: np.zeros(1))  # noqa: E731
        options = self.solver_options(rt, t)
        self.fold_counts()
        try:
            solver = self.method(rhs_used, t, y0, self.horizon, **options)
        except ValueError as exc:
            raise ModelError(f"simulate: the solver rejected its options: {exc}") from None
        self.active = solver
        counts = self.counts
        m = rt.m
        if m:
            rt.prev[0] = t
            rt.prev[4:] = start
        t_prev, y_prev = t, y0[:nc].copy()
        stalled = crawling = 0
        budgets = self.max_steps is not None or self.time_limit is not None
        crawl = self.crawl_length()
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
                raise self.step_failed(rt, solver.t, np.concatenate([solver.y[:nc], discrete]), message)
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
            if budgets:
                self.watch(t_prev, t_new, y_new, discrete, solver)
            if t_new - t_prev < crawl and solver.status == "running":
                crawling += 1
                if crawling >= CRAWL_STEPS:
                    raise self.fail(self.crawl_message(t_new - t_prev, self.method.__name__), t_new,
                                    np.concatenate([y_new, discrete]))
            else:
                crawling = 0
            outcome, disarmed, dense = self.after_step(rt, segment, t_prev, y_prev, t_new, y_new, discrete, disarmed,
                                                    solver.dense_output, j)
            if outcome is not None:
                return outcome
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
                self.show_progress(t_new)
            if solver.status == "finished" or t_new >= self.horizon:
                x_end = np.concatenate([y_new, discrete])
                return t_new, x_end, disarmed, "t_final", None

    def after_step(self, rt: ModeRuntime, segment: Segment, t_prev: float, y_prev: np.ndarray, t_new: float,
                y_new: np.ndarray, discrete: np.ndarray, disarmed: int | None, dense_of, j: int,
                checked: bool = False) -> tuple:
        """One accepted step from (t_prev, y_prev) to (t_new, y_new): the per-step check (already
        evaluated into ``rt.check.results`` when ``checked``), and on a flagged step the scanner
        on the step's dense output (``dense_of()``).  Returns (outcome, disarmed, dense):
        outcome is what :meth:`flow` returns when the step ends the flow, else None; dense is
        the step's dense output where it was made (else None)."""
        nc, z = self.nc, self.z
        dense = None
        if rt.m:
            if not checked:
                z[0] = t_new
                z[1:1 + nc] = y_new
                rt.check()
            current, status = rt.check.results
            if not (math.isfinite(status[1]) or (finite(current) and finite(y_new))):
                if not finite(y_new):
                    raise self.fail(f"the flow of mode '{self.mode}' is not finite", t_new,
                                    np.concatenate([y_new, discrete]))
                self.not_finite_relations(rt, t_new, y_new, current, discrete)
            flagged = False
            if status[0]:
                # In two tiers the cheap check flagged the step and the whole test may clear it.
                flagged, direct, uncertain = rt.flagged() if rt.two_tier else (True, status[2] != 0.0,
                                                                               status[3] != 0.0)
            if flagged:
                if direct:
                    # The dense output made only if the step's crossings are located in Python, or
                    # the run keeps it (the compiled path locates them in C), and once: DOP853's
                    # costs three evaluations of the flow.
                    made: list = []
                    make = dense_of

                    def dense_once():
                        if not made:
                            made.append(make())
                        return made[0]

                    self.counts["direct_steps"] += 1
                    event = self.scanner.direct(rt, dense_once, t_prev, y_prev, t_new, y_new, rt.prev[4:],
                                                current, discrete, disarmed)
                    dense = made[0] if made else None
                    dense_of = dense_once
                else:
                    dense = dense_of()
                    self.counts["scanned_steps"] += 1
                    event = self.scanner.step(rt, dense, t_prev, y_prev, t_new, y_new, discrete,
                                              disarmed, resolved=not uncertain)
                t_event, y_event, disarmed, stop, enabled = event
                if stop is not None:
                    if dense is None and (self.dense_output or self.t_eval is not None):
                        dense = dense_of()
                    x_event = np.concatenate([y_event, discrete])
                    if self.t_eval is not None:
                        # the requested times of this step before the event (found by a new user:
                        # they were lost, the step returning before record_flow)
                        self.record_requested(t_prev, t_event, dense, j, discrete, closed=False)
                    self.finish_segment(segment, dense, t_event)
                    self.rec.add(t_event, j, self.mode, x_event, fresh=True)
                    return (t_event, x_event, disarmed, stop, enabled), disarmed, dense
            else:
                if disarmed is not None:
                    disarmed = rt.still_held(disarmed, rt.truth(t_new, current))
                if rt.events:
                    self.track_events(rt, current)
            rt.prev[0] = t_new
            rt.prev[4:] = current
        elif not finite(y_new):
            raise self.fail(f"the flow of mode '{self.mode}' is not finite", t_new, np.concatenate([y_new, discrete]))
        return None, disarmed, dense

    def step_failed(self, rt: ModeRuntime, t: float, state: np.ndarray, message: str) -> SimulationError:
        """The error of a step the stepper could not take from (t, state): the flow not finite
        there, or the stepper's own ``message``."""
        self.load(t, state)
        what = (f"the flow of mode '{self.mode}' is not finite" if not finite(rt.flow())
                else f"the ODE solver failed in mode '{self.mode}': {message}")
        return self.fail(what, t, state)

    def show_progress(self, t: float) -> None:
        """The progress bar at time t of the run (the time run through, forward or backward)."""
        self.progress.update((t - self.t0) - self.progress.n)

    def crawl_length(self) -> float:
        """A step shorter than this is crawling (CRAWL_FRACTION)."""
        return min(max(CRAWL_FRACTION * (self.tf - self.t0), 64.0 * EPS * max(abs(self.t0), abs(self.tf))),
                   self.options["max_step"])

    def crawl_message(self, last: float, stepper: str) -> str:
        return (f"the ODE solver crawls in mode '{self.mode}': {CRAWL_STEPS} steps in a row shorter than "
                f"{self.crawl_length():.3g} (last {last:.3g}): it would need over a billion steps; the solution may "
                f"be escaping to infinity or the problem be stiff for {stepper}")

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
        self.record_requested(t_prev, t_new, dense, j, discrete)

    def record_requested(self, t_prev, t_new, dense, j, discrete, closed: bool = True) -> None:
        """The requested times (t_eval) in (t_prev, t_new] (``closed=False``: (t_prev, t_new),
        the end being a jump's pre-jump sample, recorded anyway), from the step's dense output."""
        upper = (self.t_eval <= t_new) if closed else (self.t_eval < t_new)
        inside = self.t_eval[(self.t_eval > t_prev) & upper]
        for te in inside:
            y = np.asarray(dense(te)).reshape(-1)[:self.nc]
            self.rec.add(float(te), j, self.mode, np.concatenate([y, discrete]))

