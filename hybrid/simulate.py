"""Simulation with exact event localisation, on scipy's ODE steppers.

The solver (``scipy.integrate.RK45``, ``LSODA``, ...) is driven step by step.
After each accepted step, the step's dense output is sampled at
``event_samples`` interior points and every relation of the mode's guards and
invariant is evaluated there (one compiled CasADi call per point); a relation
whose truth or sign changes between two points is located by
``scipy.optimize.brentq`` on the dense output.  docs/semantics.md states the
semantics; the comments here say why the code does what it does.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import integrate, optimize

from .compile import Evaluator, ModeInfo, TransitionInfo, compiled, parameter_vector
from .errors import ModelError, SimulationError
from .expr import RelationKinds
from .interpolant import scalar_interpolant
from .model import Automaton
from .trajectory import HybridTrajectory, Jump, Segment

EPS = float(np.finfo(float).eps)
METHODS = {"RK23": integrate.RK23, "RK45": integrate.RK45, "DOP853": integrate.DOP853,
           "Radau": integrate.Radau, "BDF": integrate.BDF, "LSODA": integrate.LSODA}
TERMINATIONS = ("t_final", "terminal", "zeno", "blocked", "max_jumps")


def _finite(values: np.ndarray) -> bool:
    # The sum is finite when every term is (inf - inf is nan): one reduction on the hot
    # path; only an overflowing sum of finite terms needs the elementwise test.
    return math.isfinite(values.sum()) or bool(np.isfinite(values).all())


class _ModeRuntime:
    """A mode's compiled functions bound to the shared input buffer."""

    def __init__(self, info: ModeInfo, comp, z: np.ndarray, tol: float, samples: int) -> None:
        self.info = info
        self.flow = Evaluator(comp.flow[info.name], z)
        self.relations = Evaluator(comp.relations[info.name], z)
        self.rates = Evaluator(comp.relation_rates[info.name], z)
        self.m = len(info.relations)
        self.samples = samples
        if self.m:
            # prev = [t_a, tol, g_a, r_a]: the step start, kept from the step before.
            self.prev = np.zeros(2 + 2 * self.m)
            self.prev[1] = tol
            self.check = Evaluator(comp.step_check[info.name], z, self.prev)
            # The step's ends and interior samples, scanned in one call.
            self.points = samples + 2
            self.fractions = np.linspace(0.0, 1.0, self.points)
            self.Z = np.zeros((self.points, len(z)))
            self.tol_in = np.array([tol])
            self.scan = Evaluator(comp.step_scan(info.name, self.points), self.Z, self.tol_in)
            shapes = (self.points, self.points - 1, self.points - 1, self.points - 1)
            self.scan_views = tuple(a.reshape(n, -1) for a, n in zip(self.scan.results, shapes))
            self.scan_views = self.scan_views[:3] + (self.scan_views[3].reshape(-1),)
        self.resets = {tr.number: Evaluator(comp.reset[tr.number], z) for tr in info.transitions}
        self.comp = comp
        self.jacobian: Evaluator | None = None
        self.kinds = RelationKinds([r.kind for r in info.relations], tol)
        self.truth = self.kinds.truth
        self.ordered, self.ne, self.has_eq = self.kinds.ordered, self.kinds.ne, self.kinds.has_eq
        # Where each relation's truth flips: g = threshold (for eq/ne: the band around 0).
        self.threshold = np.where(self.kinds.le, tol, np.where(self.kinds.lt, -tol, 0.0))
        self.transitions = info.transitions
        self.position = {tr.number: k for k, tr in enumerate(info.transitions)}
        self.truth_in = np.zeros(len(info.relations))
        self.conditions = Evaluator(comp.conditions[info.name], self.truth_in)
        self.negated = comp.negated[info.name]

    def evaluate(self, truth: np.ndarray) -> np.ndarray:
        """[guard of each outgoing transition..., invariant] as booleans."""
        self.truth_in[:] = truth
        return self.conditions() != 0

    def enabled(self, values: np.ndarray, disarmed: int | None) -> list[TransitionInfo]:
        """The transitions whose guards hold in ``values`` (from evaluate), the held-back one excepted."""
        return [self.transitions[k] for k in np.flatnonzero(values[:-1]) if self.transitions[k].number != disarmed]

    def guard_holds(self, number: int, truth: np.ndarray) -> bool:
        return bool(self.evaluate(truth)[self.position[number]])

    def still_held(self, disarmed: int | None, g: np.ndarray) -> int | None:
        """The held-back transition, released (None) once its guard is seen false at values ``g``."""
        return disarmed if disarmed is not None and self.guard_holds(disarmed, self.truth(g)) else None

    def quiet(self, truth: np.ndarray, disarmed: int | None) -> bool:
        """The invariant holds and no armed guard does."""
        values = self.evaluate(truth)
        return bool(values[-1]) and not self.enabled(values, disarmed)

    def changes(self, g_a: np.ndarray, g_b: np.ndarray, truth_a: np.ndarray, truth_b: np.ndarray) -> np.ndarray:
        """Relations whose truth flips between two points (or, for eq/ne, whose sign does)."""
        changed = truth_a != truth_b
        if self.has_eq:
            changed |= (np.sign(g_a) != np.sign(g_b)) & ~self.ordered
        return changed


class _Recorder:
    def __init__(self, names: Sequence[str]) -> None:
        self.t: list[float] = []
        self.j: list[int] = []
        self.mode: list[str] = []
        self.x: list[np.ndarray] = []
        self.jumps: list[Jump] = []
        self.segments: list[Segment] = []
        self.names = tuple(names)

    def add(self, t: float, j: int, mode: str, x: np.ndarray) -> None:
        self.t.append(float(t))
        self.j.append(j)
        self.mode.append(mode)
        self.x.append(np.array(x, dtype=float))

    def named(self, x: np.ndarray) -> dict[str, float]:
        return dict(zip(self.names, map(float, x)))


def simulate(
    automaton: Automaton,
    t_span: float | Sequence[float],
    x0: Mapping[str, float] | Sequence[float] | None = None,
    mode: str | None = None,
    params: Mapping[str, Any] | None = None,
    *,
    method: str | type = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = math.inf,
    first_step: float | None = None,
    max_jumps: int = 10_000,
    t_eval: Sequence[float] | None = None,
    dense_output: bool = False,
    event_tol: float = 1e-9,
    event_samples: int = 4,
    ties: str = "error",
    zeno_dwell: float = 1e-9,
    zeno_window: int = 8,
    zeno_horizon: float = 1e-4,
    jacobian: str = "exact",
    progress: bool = False,
) -> HybridTrajectory:
    """Simulate a hybrid automaton over ``t_span`` (``t_final`` or ``(t0, t_final)``).

    ``x0`` overrides (some of) the initial state, ``mode`` the initial mode,
    ``params`` parameter values (same shapes).  ``method``, ``rtol``,
    ``atol``, ``max_step`` and ``first_step`` go to the scipy stepper.
    ``t_eval`` chooses the flow samples (default: every solver step); pre- and
    post-jump samples are always kept.  ``event_tol`` is the tolerance with
    which relations are evaluated, ``event_samples`` the number of interior
    points per step at which crossings are looked for.  ``ties="error"``
    raises when two enabled transitions share the top priority;
    ``ties="declaration"`` takes the first declared.  A run of
    ``zeno_window`` consecutive jumps each less than ``zeno_dwell`` apart is
    reported as Zeno (chattering), and so is a run of ``zeno_window`` jump
    intervals shrinking by a steady ratio once the extrapolated time left to
    the accumulation point is below ``zeno_horizon * max(1, |t|)``.
    The implicit methods (Radau, BDF, LSODA when it switches to its stiff
    method) get the flow's exact Jacobian, compiled by CasADi, unless
    ``jacobian="finite-difference"`` asks for scipy's own approximation.
    ``progress=True`` shows a progress bar over simulated time (tqdm).

    >>> import hybrid
    >>> from models import bouncing_ball
    >>> traj = hybrid.simulate(bouncing_ball.build(), 3.0)
    >>> traj.termination, len(traj.jumps)
    ('t_final', 6)
    """
    runner = _Run(automaton, t_span, x0, mode, params, method, rtol, atol, max_step, first_step,
                  max_jumps, t_eval, dense_output, event_tol, event_samples, ties, zeno_dwell, zeno_window,
                  zeno_horizon, jacobian)
    # numpy's floating-point warnings from inside scipy's steppers are left alone: silencing them
    # with np.errstate made every ufunc call, and so the navigation runs, about 3 % slower.
    if not progress:
        return runner.run()
    from tqdm import tqdm

    with tqdm(total=runner.tf - runner.t0, desc=automaton.name, unit="s", leave=False,
              bar_format="{l_bar}{bar}| t = {n:.4g} of {total:.4g} [{elapsed}<{remaining}]") as bar:
        runner.progress = bar
        return runner.run()


class _Run:
    def __init__(self, automaton, t_span, x0, mode, params, method, rtol, atol, max_step, first_step,
                 max_jumps, t_eval, dense_output, event_tol, event_samples, ties, zeno_dwell, zeno_window,
                 zeno_horizon, jacobian) -> None:
        if not isinstance(automaton, Automaton):
            raise ModelError(f"simulate: expected a hybrid.Automaton, got {type(automaton).__name__}")
        self.automaton = automaton
        if np.ndim(t_span) == 0:
            t0, tf = 0.0, float(t_span)
        else:
            if len(t_span) != 2:
                raise ModelError("simulate: t_span must be t_final or (t0, t_final)")
            t0, tf = map(float, t_span)
        if not (math.isfinite(t0) and math.isfinite(tf)) or tf < t0:
            raise ModelError(f"simulate: t_span ({t0}, {tf}) must be finite with t_final >= t0")
        self.t0, self.tf = t0, tf
        if isinstance(method, str):
            if method not in METHODS:
                raise ModelError(f"simulate: unknown method '{method}' (choose from {', '.join(METHODS)})")
            method = METHODS[method]
        self.method = method
        if ties not in ("error", "declaration"):
            raise ModelError("simulate: ties must be 'error' or 'declaration'")
        self.ties = ties
        if jacobian not in ("exact", "finite-difference"):
            raise ModelError("simulate: jacobian must be 'exact' or 'finite-difference'")
        # scipy's implicit steppers take a Jacobian callable; the explicit ones have no use for it.
        self.exact_jacobian = jacobian == "exact" and issubclass(method, (integrate.Radau, integrate.BDF,
                                                                          integrate.LSODA))
        self.options = {"rtol": rtol, "atol": atol, "max_step": max_step}
        if first_step is not None:
            self.options["first_step"] = first_step
        self.max_jumps = int(max_jumps)
        self.dense_output = bool(dense_output)
        self.event_tol = float(event_tol)
        self.event_samples = max(0, int(event_samples))
        self.zeno_dwell = float(zeno_dwell)
        self.zeno_window = max(3, int(zeno_window))
        self.zeno_horizon = float(zeno_horizon)
        self.t_eval = None if t_eval is None else np.sort(np.asarray(t_eval, dtype=float))
        if self.t_eval is not None and len(self.t_eval) and (self.t_eval[0] < t0 or self.t_eval[-1] > tf):
            raise ModelError("simulate: t_eval must lie within t_span")

        comp = compiled(automaton)
        analysis = comp.analysis
        self.analysis = analysis
        self.nc, self.nd = analysis.n_continuous, analysis.n_discrete
        self.z = np.zeros(analysis.z.shape[0])
        self.z[1 + self.nc + self.nd:] = parameter_vector(automaton, analysis, dict(params or {}))
        self.runtime = {name: _ModeRuntime(info, comp, self.z, self.event_tol, self.event_samples)
                        for name, info in analysis.modes.items()}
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
        self.x = np.array([state[n] for n in names], dtype=float)
        self.mode = mode or automaton.initial["mode"]
        if self.mode not in self.runtime:
            raise ModelError(f"simulate: mode '{self.mode}' does not exist")
        self.rec = _Recorder(names)
        self.progress = None
        # Solver work, as solve_ivp reports it: the flows finished so far, plus the running one.
        self.counts = {"steps": 0, "nfev": 0, "njev": 0, "nlu": 0}
        self.active = None

    # ---------------------------------------------------------------- utils
    def load(self, t: float, x: np.ndarray) -> None:
        self.z[0] = t
        self.z[1:1 + self.nc + self.nd] = x

    def relation_values(self, rt: _ModeRuntime, t: float, y: np.ndarray) -> np.ndarray:
        self.z[0] = t
        self.z[1:1 + self.nc] = y
        return rt.relations().copy()

    def fold_counts(self) -> None:
        if self.active is not None:
            for key in ("nfev", "njev", "nlu"):
                self.counts[key] += int(getattr(self.active, key, 0))
            self.active = None

    def trajectory(self, termination: str, message: str, zeno_time: float | None = None) -> HybridTrajectory:
        self.fold_counts()
        rec = self.rec
        comp = compiled(self.automaton)
        automaton = self.automaton
        zbase = self.z.copy()

        def outputs_fn(traj: HybridTrajectory, name: str) -> np.ndarray:
            values = np.full(len(traj.t), np.nan)
            z = zbase.copy()
            for mode_name, info in self.analysis.modes.items():
                if name not in info.outputs:
                    continue
                position = list(info.outputs).index(name)
                ev = Evaluator(comp.outputs[mode_name], z)
                for k in np.nonzero(traj.mode == mode_name)[0]:
                    z[0] = traj.t[k]
                    z[1:1 + self.nc + self.nd] = traj.x[k]
                    values[k] = ev()[position]
            if not any(name in info.outputs for info in self.analysis.modes.values()):
                raise KeyError(f"no mode of '{automaton.name}' has an output '{name}'")
            return values

        return HybridTrajectory(t=rec.t, j=rec.j, mode=rec.mode, x=np.array(rec.x).reshape(len(rec.t), -1),
                                state_names=rec.names, jumps=rec.jumps, termination=termination,
                                message=message, zeno_time=zeno_time, segments=rec.segments,
                                outputs_fn=outputs_fn, automaton_name=automaton.name, stats=dict(self.counts))

    def fail(self, message: str, t: float, x: np.ndarray) -> SimulationError:
        traj = self.trajectory("error", message)
        state = self.rec.named(x)
        return SimulationError(f"{message} (t = {t:.10g}, mode '{self.mode}', state {state})",
                               t=t, mode=self.mode, state=state, trajectory=traj)

    def check_finite(self, values: np.ndarray, what: str, t: float, x: np.ndarray) -> None:
        if not _finite(values):
            raise self.fail(f"{what} is not finite", t, x)

    def choose(self, enabled: list[TransitionInfo], t: float, x: np.ndarray) -> TransitionInfo:
        top = max(tr.priority for tr in enabled)
        best = [tr for tr in enabled if tr.priority == top]
        if len(best) > 1 and self.ties == "error":
            raise self.fail(f"transitions '{best[0].name}' and '{best[1].name}' are enabled together with "
                            f"equal priority {top} (give them priorities, or simulate(..., ties='declaration'))",
                            t, x)
        return best[0]

    # ----------------------------------------------------------------- run
    def run(self) -> HybridTrajectory:
        t, x = self.t0, self.x
        j = 0
        disarmed: int | None = None
        dwell: deque[float] = deque(maxlen=self.zeno_window)
        last_jump_t: float | None = None
        pending: list[TransitionInfo] | None = None
        self.rec.add(t, j, self.mode, x)
        while True:
            rt = self.runtime[self.mode]
            if rt.info.terminal:
                return self.trajectory("terminal", f"terminal mode '{self.mode}' entered at t = {t:.10g}")
            if pending is not None:
                # Decided where the crossing was located, on the truth just after it.
                enabled, pending, values = pending, None, None
            else:
                self.load(t, x)
                # Values and rates in one call: the flow that may follow starts from both.
                start = rt.rates().copy()
                g = start[:rt.m]
                if not _finite(g):
                    self.check_finite(g, f"a guard or invariant of mode '{self.mode}'", t, x)
                values = rt.evaluate(rt.truth(g)).copy()
                if disarmed is not None and not values[rt.position[disarmed]]:
                    disarmed = None
                enabled = rt.enabled(values, disarmed)
            if enabled:
                tr = self.choose(enabled, t, x)
                x = self.jump(tr, t, x, j)
                j += 1
                if last_jump_t is not None:
                    dwell.append(t - last_jump_t)
                last_jump_t = t
                disarmed = tr.number if tr.target == tr.source else None
                self.mode = tr.target
                self.rec.add(t, j, self.mode, x)
                zeno = self.zeno_check(t, dwell)
                if zeno is not None:
                    return self.trajectory("zeno", zeno[1], zeno_time=zeno[0])
                if len(self.rec.jumps) >= self.max_jumps:
                    return self.trajectory("max_jumps", f"max_jumps = {self.max_jumps} reached at t = {t:.10g}")
                continue
            if not values[-1]:
                if disarmed is not None and values[rt.position[disarmed]]:
                    # No flow is possible, so the transition just taken may fire again.
                    pending, disarmed = [rt.transitions[rt.position[disarmed]]], None
                    continue
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' does not hold at "
                                       f"t = {t:.10g} and no guard is enabled")
            if t >= self.tf:
                return self.trajectory("t_final", f"t_final = {self.tf:g} reached")
            t, x, disarmed, stop, pending = self.flow(rt, t, x, j, disarmed, start)
            if stop == "t_final":
                return self.trajectory("t_final", f"t_final = {self.tf:g} reached")
            if stop == "blocked":
                return self.trajectory("blocked", f"the invariant of mode '{self.mode}' would be left at "
                                       f"t = {t:.10g} and no guard is enabled")

    def zeno_check(self, t: float, dwell: deque[float]) -> tuple[float, str] | None:
        """(estimated accumulation time, message) if the recent jumps look Zeno.
        Plain floats: this runs after every jump, on a handful of numbers."""
        if len(dwell) < self.zeno_window:
            return None
        last, before = dwell[-1], dwell[-2]
        if last >= self.zeno_dwell:
            # Not chattering (that needs every dwell short); and the geometric test below
            # extrapolates with the last ratio, so that ratio alone can rule it out.
            r = last / before if before > 0 else 1.0
            if not 0 < r < 1 or last * r / (1.0 - r) >= self.zeno_horizon * max(1.0, abs(t)):
                return None
        d = list(dwell)
        if max(d) < self.zeno_dwell:
            r = d[-1] / d[-2] if d[-2] > 0 else 1.0
            estimate = t + d[-1] * r / (1.0 - r) if 0 < r < 1 else t
            return estimate, (f"{self.zeno_window} jumps less than {self.zeno_dwell:g} apart: Zeno behaviour or "
                              f"chattering on a guard, accumulation estimated at t = {estimate:.10g}")
        if min(d) <= 0:
            return None
        ratios = [b / a for a, b in zip(d, d[1:])]
        # Dwell times shrinking by a steady ratio sum to a finite time: once what remains of the
        # series is below the horizon, the solver would soon only be resolving rounding errors.
        if 0 < min(ratios) and max(ratios) < 1 and max(ratios) - min(ratios) < 0.05:
            r = ratios[-1]
            remaining = d[-1] * r / (1.0 - r)
            if remaining < self.zeno_horizon * max(1.0, abs(t)):
                estimate = t + remaining
                return estimate, (f"jump intervals shrink geometrically (ratio {r:.6g}): Zeno behaviour, "
                                  f"accumulation estimated at t = {estimate:.10g}")
        return None

    def jump(self, tr: TransitionInfo, t: float, x: np.ndarray, j: int) -> np.ndarray:
        self.load(t, x)
        post = self.runtime[tr.source].resets[tr.number]().copy()
        if not _finite(post):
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

    def flow(self, rt: _ModeRuntime, t: float, x: np.ndarray, j: int, disarmed: int | None, start: np.ndarray):
        """Integrate from (t, x) until a guard becomes enabled, the invariant
        would be left, or t_final; ``start`` holds the relations' values and
        rates at (t, x).  Returns (t, x, disarmed, stop, enabled)."""
        nc = self.nc
        z = self.z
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
            if not _finite(d0):
                self.check_finite(d0, f"the flow of mode '{self.mode}'", t, x)
        segment = Segment(j, self.mode, t, t, [t], [], discrete)
        self.rec.segments.append(segment)
        options = self.options
        if self.exact_jacobian and nc:
            if rt.jacobian is None:
                rt.jacobian = Evaluator(rt.comp.flow_jacobian(self.mode), z)
            jacobian_eval = rt.jacobian

            def jac(time: float, y: np.ndarray) -> np.ndarray:
                z[0] = time
                z[1:1 + nc] = y
                return jacobian_eval().T.copy()  # CasADi is column-major: the buffer holds J transposed

            options = {**options, "jac": jac}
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
        stalled = 0
        keep_dense, t_eval, nd, mode = self.dense_output, self.t_eval, self.nd, self.mode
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
            dense = None
            if m:
                z[0] = t_new
                z[1:1 + nc] = y_new
                rt.check()
                current, status = rt.check.results
                if not (math.isfinite(status[1]) or (_finite(current) and _finite(y_new))):
                    what = "flow" if not _finite(y_new) else "a guard or invariant"
                    raise self.fail(f"the {what} of mode '{self.mode}' is not finite", t_new,
                                    np.concatenate([y_new, discrete]))
                if status[0]:
                    dense = solver.dense_output()
                    event = self.scan_step(rt, dense, t_prev, y_prev, t_new, y_new, discrete, disarmed)
                    if event is not None:
                        t_event, y_event, disarmed, stop, enabled = event
                        if stop is not None:
                            x_event = np.concatenate([y_event, discrete])
                            self.finish_segment(segment, dense, t_event)
                            self.rec.add(t_event, j, self.mode, x_event)
                            return t_event, x_event, disarmed, stop, enabled
                rt.prev[0] = t_new
                rt.prev[2:] = current
                disarmed = rt.still_held(disarmed, current[:m])
            elif not _finite(y_new):
                raise self.fail(f"the flow of mode '{self.mode}' is not finite", t_new, np.concatenate([y_new, discrete]))
            if keep_dense or t_eval is not None:
                dense = dense or solver.dense_output()
                self.finish_segment(segment, dense, t_new)
                self.record_flow(t_prev, t_new, dense, y_new, j, discrete)
                y_prev = y_new.copy()
            else:
                # _Recorder.add inlined (bound appends, no float conversions): this runs every step.
                segment.t_end = t_new
                record_t(t_new)
                record_j(j)
                record_mode(mode)
                sample = np.concatenate([y_new, discrete]) if nd else y_new.copy()
                record_x(sample)
                y_prev = sample[:nc]  # the recorded copy: nothing writes to it
            t_prev = t_new
            if self.progress is not None:
                self.progress.update(t_new - self.t0 - self.progress.n)
            if solver.status == "finished" or t_new >= self.tf:
                x_end = np.concatenate([y_new, discrete])
                return t_new, x_end, disarmed, "t_final", None

    def scan_step(self, rt: _ModeRuntime, dense, t_a: float, y_a: np.ndarray, t_b: float, y_b: np.ndarray,
                  discrete: np.ndarray, disarmed: int | None):
        """Look inside a step that step_check flagged: its ends and interior
        samples of the dense output, with the truth-change and cubic Hermite
        tests of hybrid.crossing between neighbouring points.  Returns what
        locate() found, (.., None, ..) with an updated disarm when nothing
        fires."""
        nc, m = self.nc, rt.m
        Z = rt.Z  # its discrete and parameter columns are set when the flow starts
        ts = t_a + (t_b - t_a) * rt.fractions
        Z[:, 0] = ts
        Z[0, 1:1 + nc] = y_a
        Z[-1, 1:1 + nc] = y_b
        if rt.samples:
            Z[1:-1, 1:1 + nc] = np.asarray(dense(ts[1:-1])).reshape(-1, rt.samples)[:nc].T
        rt.scan()
        GR, changed, hidden, flags = rt.scan_views
        if not _finite(GR):
            k = int(np.nonzero(~np.isfinite(GR).all(axis=1))[0][0])
            raise self.fail(f"a guard or invariant of mode '{self.mode}' is not finite", ts[k],
                            np.concatenate([Z[k, 1:1 + nc], discrete]))
        G = GR[:, :m]
        flagged = np.flatnonzero(flags)
        # One scalar view of the step's interpolant, shared by the hidden-crossing probes and locate.
        y_of = scalar_interpolant(dense) if flagged.size else None
        for k in flagged:
            changed_k = changed[k] != 0
            left_t, right_t = ts[k], ts[k + 1]
            g_left, g_right = G[k], G[k + 1]
            y_left, y_right = Z[k, 1:1 + nc], Z[k + 1, 1:1 + nc]
            flips = changed_k
            if not flips.any():
                t_star = left_t + hidden[k].min() * (right_t - left_t)
                y_star = y_of(t_star)[:nc]
                g_star = self.relation_values(rt, t_star, y_star)
                flips = rt.changes(g_left, g_star, rt.truth(g_left), rt.truth(g_star)) & (hidden[k] < 1.0)
                if flips.any():
                    right_t, y_right, g_right = t_star, y_star, g_star
            if flips.sum() == 1 and rt.ordered[flips].all() and rt.quiet(rt.truth(g_right), disarmed):
                # One inequality flipped and nothing holds after it: nothing could fire in
                # between, so there is no need to locate the flip.
                flips = flips & False
            if flips.any():
                event = self.locate(rt, y_of, left_t, right_t, y_left, y_right, g_left, g_right, flips, discrete,
                                    disarmed)
                if event is not None:
                    return event
            disarmed = rt.still_held(disarmed, G[k + 1])
        return None, None, disarmed, None, None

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

    def locate(self, rt: _ModeRuntime, y_of: Callable[[float], np.ndarray], t_a: float, t_b: float, y_a: np.ndarray, y_b: np.ndarray,
               g_a: np.ndarray, g_b: np.ndarray, changed: np.ndarray, discrete: np.ndarray,
               disarmed: int | None):
        """Find, in time order, the crossings of the changed relations in
        [t_a, t_b] (``y_of``: the step's interpolant at one time); return the
        first at which a guard is enabled or the invariant is left, or None if
        the changes trigger nothing."""
        nc = self.nc
        # Every point evaluated, by time: brentq's root is one of its own evaluations and is
        # then needed again (state and relations at the crossing), and the bracket's ends are
        # known already, so that brentq sees exactly the end values the bracket was chosen on.
        points: dict[float, tuple[np.ndarray, np.ndarray]] = {t_a: (y_a, g_a), t_b: (y_b, g_b)}

        def point(time: float) -> tuple[np.ndarray, np.ndarray]:
            hit = points.get(time)
            if hit is None:
                y = y_of(time)[:nc]
                hit = points[time] = (y, self.relation_values(rt, time, y))
            return hit

        crossings: list[tuple[float, int]] = []
        shared = rt.negated
        found: dict[int, float] = {}
        truth_a_all = rt.truth(g_a)
        rel_tol = 4 * EPS
        for k in np.nonzero(changed)[0]:
            partner = shared.get(int(k))
            if partner in found and rt.ordered[k]:
                crossings.append((found[partner], k))
                continue
            # The boundary proper is g = 0 where it lies in the bracket.  Otherwise the truth
            # flipped inside the tolerance band: locate its middle, so that the located state
            # is within tolerance by a margin and stays so after rounding (never on the band's edge).
            if np.sign(g_a[k]) != np.sign(g_b[k]):
                level = 0.0
            else:
                truth_a = truth_a_all[k]
                # The end on the inner side of the band edge: true for le/lt/eq, false for ne.
                inner = g_a[k] if truth_a != bool(rt.ne[k]) else g_b[k]
                edge = rt.threshold[k] if rt.ordered[k] else self.event_tol * np.sign(g_b[k])
                level = 0.5 * (inner + edge)

            def f(time: float, k=k, level=level) -> float:
                return point(time)[1][k] - level

            fa, fb = g_a[k] - level, g_b[k] - level
            if fa == 0.0:
                crossings.append((t_a, k))
                continue
            if fb == 0.0 or np.sign(fa) == np.sign(fb):
                crossings.append((t_b, k))
                continue
            xtol = rel_tol * max(1.0, abs(t_b))
            root = optimize.brentq(f, t_a, t_b, xtol=xtol, rtol=rel_tol)
            f_root = f(root)
            if abs(f_root) > 10 * self.event_tol and np.sign(f_root) != np.sign(fb):
                # A jump in the relation (a step function such as argmin): brentq brackets the
                # discontinuity; take the first point on its far side, so the state used by
                # the guard and the reset is the one after the change.
                step = xtol
                while root < t_b:
                    candidate = min(root + step, t_b)
                    if np.sign(f(candidate)) == np.sign(fb):
                        root = candidate
                        break
                    step *= 2.0
            crossings.append((root, k))
            if level == 0.0:
                found[int(k)] = root
        crossings.sort()
        handled = 0
        while handled < len(crossings):
            # Crossings a few rounding errors apart are one event (e.g. a distance crossing a
            # threshold and the argmin that depends on it): decide at the latest of them, on the
            # far side of all, so that the reset and the next mode see the state after the event.
            first = crossings[handled][0]
            window = 64 * EPS * max(1.0, abs(first))
            members = [(tc, k) for (tc, k) in crossings[handled:] if tc - first <= window]
            group = [k for _, k in members]
            t_c = max(tc for tc, _ in members)
            handled += len(group)
            y_c, g_c = point(t_c)
            if not _finite(g_c):
                self.check_finite(g_c, f"a guard or invariant of mode '{self.mode}'", t_c,
                                  np.concatenate([y_c, discrete]))
            truth = rt.truth(g_c)
            # Just after the crossing: a crossing inequality has the truth of the bracket's end.
            after = truth.copy()
            truth_b = rt.truth(g_b)
            for k in group:
                if rt.ordered[k]:
                    after[k] = truth_b[k]
            values = rt.evaluate(after).copy()
            if disarmed is not None and not (values[rt.position[disarmed]] and rt.guard_holds(disarmed, truth)):
                disarmed = None
            enabled = rt.enabled(values, disarmed)
            if enabled:
                return t_c, y_c, disarmed, "jump", enabled
            if not values[-1]:
                # Flow cannot go on: the transition just taken is no longer kept back.
                enabled = [rt.transitions[rt.position[disarmed]]] if (
                    disarmed is not None and values[rt.position[disarmed]]) else []
                return t_c, y_c, None, ("jump" if enabled else "blocked"), enabled or None
        return None


def evaluate(automaton: Automaton, mode: str, state: Mapping[str, float], t: float = 0.0,
             params: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The outputs of ``mode`` at one state and time, as name -> value.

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
    z[1 + len(values):] = parameter_vector(automaton, comp.analysis, dict(params or {}))
    out = Evaluator(comp.outputs[mode], z)()
    return dict(zip(info.outputs, map(float, out)))
