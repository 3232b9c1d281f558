"""The compiled path, ``simulate(..., backend="compiled")``: a flow interval integrated in C.

The stepper (hybrid/csrc/stepper.c) is the Dormand-Prince 5(4) pair with scipy's ``RK45`` rules
(same tableau, initial step, error norm and step-size control, same quartic dense output), so a
run takes the steps scipy's RK45 takes, to rounding.  After each accepted step it calls the
mode's per-step check, generated as C by CasADi with the other per-step functions
(hybrid.native) and called through its function pointer; a step the check does not flag is
finished in C (what hybrid/flows.py does with it: the check's previous state, the sample into a
buffer; no guard holds at its end and no event expression changes sign in it, which is why the
check let it pass).  Control comes back to Python at a flagged step, which the scanner of the
scipy path (hybrid.locate) scans and locates on the step's dense output, its root finder
(Brent's method, :meth:`ModeStepper.crossing`) running in C; at the buffer's end (every
``CAPACITY`` steps: the progress bar and ``time_limit`` are served there), at the interval's
end, and on failure.  Jumps, resets, policies and every decision are the scipy path's own code.

The library is compiled once per version of the C file into the cache folder of hybrid.native
and loaded with ctypes; without a compiler :func:`library` raises NativeUnavailable, and
``simulate`` falls back to the scipy path (scipy's RK45, the same method) with a warning.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from scipy.integrate import RK45
# scipy's rtol floor and warning, and its dense output of an RK45 step (which hybrid.interpolant
# evaluates fast, as on the scipy path): private names, checked by tests/test_stepper.py
from scipy.integrate._ivp.common import validate_tol
from scipy.integrate._ivp.rk import RkDenseOutput

from .flows import CRAWL_STEPS
from .native import NativeUnavailable, source_library

SOURCE = Path(__file__).with_name("csrc") / "stepper.c"
FINISHED, EXAMINE, FULL, TOO_SMALL, CRAWLING = range(5)
#: Steps per call into C at most (the progress bar and time_limit are looked at between calls).
CAPACITY = 256

_POINTERS = ("flow", "check", "values", "state", "arg", "res", "iw", "w", "z", "prev", "current", "status",
             "g", "R", "tols", "y", "f", "y_old", "K", "Q", "y_new", "scratch", "ts", "ys", "qs")
_INTS = ("n", "m", "capacity", "store_dense", "count", "crawling", "crawl_steps")
_LONGS = ("nfev", "steps", "steps_left")
_DOUBLES = ("t", "t_old", "h_abs", "t_bound", "rtol", "atol", "max_step", "crawl", "bracket_a", "bracket_b", "xtol",
            "root_rtol")


class Context(ctypes.Structure):
    """The C struct ``Context`` of stepper.c, field for field."""
    _fields_ = ([(name, ctypes.c_void_p) for name in _POINTERS] + [(name, ctypes.c_int) for name in _INTS]
                + [(name, ctypes.c_longlong) for name in _LONGS] + [(name, ctypes.c_double) for name in _DOUBLES])


_LIBRARY: ctypes.CDLL | None = None


def library() -> ctypes.CDLL:
    """The stepper's shared library (compiled on first use; NativeUnavailable without a compiler)."""
    global _LIBRARY
    if _LIBRARY is None:
        path = source_library(SOURCE)
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise NativeUnavailable(f"the compiled stepper {path} could not be loaded: {exc}") from None
        lib.hybrid_flow.argtypes = [ctypes.POINTER(Context), ctypes.c_int]
        lib.hybrid_flow.restype = ctypes.c_int
        lib.hybrid_crossing.argtypes = [ctypes.POINTER(Context), ctypes.c_int, ctypes.c_int] + [ctypes.c_double] * 3
        lib.hybrid_crossing.restype = ctypes.c_double
        _LIBRARY = lib
    return _LIBRARY


def _address(lib: ctypes.CDLL, symbol: str) -> int:
    return ctypes.cast(getattr(lib, symbol), ctypes.c_void_p).value


def _work(lib: ctypes.CDLL, symbol: str) -> tuple[int, int, int, int]:
    sizes = [ctypes.c_longlong(0) for _ in range(4)]
    getattr(lib, f"{symbol}_work")(*[ctypes.byref(s) for s in sizes])
    return tuple(int(s.value) for s in sizes)


_MODE_FUNCTIONS: dict[tuple[str, str], tuple] = {}


def _mode_functions(view, mode: str) -> tuple[ctypes.CDLL, dict[str, int], np.ndarray]:
    """(the model's library, the addresses of a mode's per-step functions in it, their largest
    work sizes): looked up once per library and mode, not at every run."""
    key = (str(view.library), mode)
    if key not in _MODE_FUNCTIONS:
        model = ctypes.CDLL(str(view.library))
        symbols = {"flow": f"flow:{mode}", "check": f"step_check:{mode}", "values": f"relation_values:{mode}",
                   "state": f"relation_state:{mode}"}
        addresses = {name: _address(model, view.symbols[symbol]) for name, symbol in symbols.items()}
        sizes = np.max([_work(model, view.symbols[symbol]) for symbol in symbols.values()], axis=0)
        _MODE_FUNCTIONS[key] = (model, addresses, sizes)
    return _MODE_FUNCTIONS[key]


class ModeStepper:
    """The C context of one mode: its compiled functions' addresses and the arrays the stepper
    works in (kept here, so that they live as long as the context points to them)."""

    def __init__(self, rt, view, z: np.ndarray, nc: int, store_dense: bool) -> None:
        lib = library()
        model, addresses, sizes = _mode_functions(view, rt.name)
        self.lib, self.model = lib, model
        n, m = max(nc, 1), rt.m
        self.arrays = arrays = {
            "arg": np.zeros(max(int(sizes[0]), 2), dtype=np.uintp), "res": np.zeros(max(int(sizes[1]), 2), dtype=np.uintp),
            "iw": np.zeros(max(int(sizes[2]), 1), dtype=np.int64), "w": np.zeros(max(int(sizes[3]), 1)),
            "g": np.zeros(max(m, 1)), "R": np.zeros(max(7 * m, 1)), "tols": rt.tol_in,
"y": np.zeros(n), "f": np.zeros(n),
            "y_old": np.zeros(n), "K": np.zeros(7 * n), "Q": np.zeros(4 * n), "y_new": np.zeros(n),
            "scratch": np.zeros(n), "ts": np.zeros(CAPACITY), "ys": np.zeros(CAPACITY * max(nc, 1)),
            "qs": np.zeros(CAPACITY * 4 * n if store_dense else 1)}
        self.ctx = ctx = Context()
        for name, array in arrays.items():
            setattr(ctx, name, array.ctypes.data)
        ctx.flow = addresses["flow"]
        ctx.z = z.ctypes.data
        if m:
            ctx.check, ctx.values, ctx.state = addresses["check"], addresses["values"], addresses["state"]
            current, status = rt.check.results
            self.buffers = (rt.prev, current, status)
            ctx.prev, ctx.current, ctx.status = rt.prev.ctypes.data, current.ctypes.data, status.ctypes.data
        ctx.n, ctx.m = n, m
        ctx.capacity, ctx.store_dense = CAPACITY, int(store_dense)
        self.ref = ctypes.byref(ctx)
        self.store_dense = store_dense
        self.configured = False  # ctx holds the run's settings (hybrid.workspace resets it)
        # (t_old, t, y_old, Q) of the step load_last gave the C search (None: none since run())
        self.last: tuple | None = None
        self.n, self.nc = n, nc
        self.y, self.f, self.y_old, self.Q = arrays["y"], arrays["f"], arrays["y_old"], arrays["Q"]
        self.scratch, self.R = arrays["scratch"], arrays["R"][:7 * m]
        self.ts, self.ys, self.qs = arrays["ts"], arrays["ys"], arrays["qs"]

    def run(self) -> int:
        self.last = None
        return int(self.lib.hybrid_flow(self.ref, self.nc))

    def load_last(self) -> None:
        """Give the C search the dense output of the step just taken (t_old to t), on which
        :meth:`crossing` works.  Its coefficients are scipy's own product ``K.T @ P`` of the
        step's stages, not the C loop's sum (dense_coefficients): a last-bit difference there moved
        a crossing that lies on an input's break to the float before it, a piece too early (found
        by a review)."""
        Q = self.arrays["K"].reshape(7, self.n).T.dot(RK45.P)
        self.Q[:] = Q.reshape(-1)
        self.last = (self.ctx.t_old, self.ctx.t, self.y_old.copy(), Q)

    def dense_of_last(self) -> RkDenseOutput:
        """The dense output of the step :meth:`load_last` gave the C search."""
        return RkDenseOutput(*self.last)

    def bracket(self, t_a: float, t_b: float, xtol: float, rtol: float) -> bool:
        """Set the bracket [t_a, t_b] that :meth:`crossing` searches and its tolerances; False
        (and nothing set) when it is not in the last step, whose dense output the search reads."""
        step = self.last
        if step is None or not (step[0] <= t_a and t_b <= step[1]):
            return False
        ctx = self.ctx
        ctx.bracket_a, ctx.bracket_b, ctx.xtol, ctx.root_rtol = t_a, t_b, xtol, rtol
        return True

    def crossing(self, k: int, g_a: float, g_b: float, side: float) -> tuple[float, np.ndarray, np.ndarray]:
        """Where relation k crosses in the bracket (:meth:`bracket`, where its values are g_a and
        g_b), as hybrid.locate.Scanner.locate takes it (the zero by Brent's method, as scipy's
        brentq with these tolerances; then locate.far_side and locate.first_far, ``side`` being
        the sign of g_b), on the last step's dense output: (the time, the continuous state and
        the full relation state there).  The state is the C interpolation's, which may differ
        from numpy's (hybrid.interpolant) in the last bit: the decisions at the crossing read this
        state, the one the crossing was decided on."""
        root = self.lib.hybrid_crossing(self.ref, self.nc, k, g_a, g_b, side)
        return root, self.scratch[:self.nc].copy(), self.R.copy()

    def dense_outputs(self, count: int, t_old: float, y_old: np.ndarray) -> list[RkDenseOutput]:
        """The dense outputs of the buffer's first ``count`` steps, the first from (t_old, y_old)."""
        n, nc = self.n, self.nc
        ts = [t_old] + self.ts[:count].tolist()
        starts = np.empty((count, n))
        starts[0] = y_old
        if nc:
            starts[1:] = self.ys[:(count - 1) * nc].reshape(count - 1, nc)
        else:
            starts[1:] = y_old
        Q = self.qs[:4 * n * count].reshape(count, n, 4).copy()
        return [RkDenseOutput(ts[k], ts[k + 1], starts[k], Q[k]) for k in range(count)]


class CompiledFlow:
    """A mixin of hybrid.run.Run (beside hybrid.flows.Flows, whose helpers it uses): the flow
    interval on the compiled stepper."""

    @property
    def stepper_rtol(self) -> float:
        """rtol as scipy's steppers take it: raised to 100 eps with scipy's warning (once a run)."""
        if getattr(self, "_stepper_rtol", None) is None:
            self._stepper_rtol = float(validate_tol(self.options["rtol"], self.options["atol"], 1)[0])
        return self._stepper_rtol

    def flow_compiled(self, rt, t: float, x: np.ndarray, j: int, disarmed: int | None, start: np.ndarray):
        """hybrid.flows.Flows.flow on the compiled stepper: the same arguments and outcome."""
        nc, nd, z = self.nc, self.nd, self.z
        segment, y0, rate, discrete, early = self.start_flow(rt, t, x, j, disarmed)
        if early is not None:
            return early
        stepper = rt.stepper
        keep = self.dense_output or self.t_eval is not None
        if stepper is None or stepper.store_dense != keep:
            stepper = rt.stepper = ModeStepper(rt, self.comp, z, nc, keep)
        ctx = stepper.ctx
        if not stepper.configured:
            # the run's settings, at its first flow in the mode (the stepper is kept with its mode's
            # runtime from run to run: hybrid.workspace)
            ctx.rtol, ctx.atol, ctx.max_step = self.stepper_rtol, self.options["atol"], self.options["max_step"]
            ctx.crawl, ctx.crawl_steps = self.crawl_length(), CRAWL_STEPS
            stepper.configured = True
        ctx.t, ctx.t_bound = t, self.horizon
        stepper.y[:] = y0
        stepper.f[:] = rate
        ctx.crawling, ctx.nfev, ctx.steps = 0, 1, 0
        counts = self.counts
        base = counts["steps"]
        ctx.steps_left = self.max_steps - base if self.max_steps is not None else -1
        first = self.first_step_at(t)
        ctx.h_abs = first if first is not None else -1.0  # (-1: the C stepper selects it, as scipy does)
        if rt.m:
            # (z holds (t, x): start_flow loaded it)
            rt.prev[0] = t
            rt.prev[4:] = start
        t_last, y_last = t, y0.copy()
        mode, rec = self.mode, self.rec
        while True:
            code = stepper.run()
            count = ctx.count
            counts["steps"] = base + ctx.steps
            counts["nfev"] += ctx.nfev
            ctx.nfev = 0
            if count:
                ts = stepper.ts[:count].tolist()
                ys = stepper.ys[:count * nc].reshape(count, nc)
                denses = stepper.dense_outputs(count, t_last, y_last) if keep else None
                if self.t_eval is not None:
                    for k, dense in enumerate(denses):
                        self.finish_segment(segment, dense, ts[k])
                        self.record_flow(float(dense.t_old), ts[k], dense, ys[k].copy(), j, discrete)
                else:
                    if keep:
                        segment.interpolants.extend(denses)
                        segment.times.extend(ts)
                    segment.t_end = ts[-1]
                    rec.t.extend(ts)
                    rec.j.extend([j] * count)
                    rec.mode.extend([mode] * count)
                    if nd:
                        block = np.empty((count, nc + nd))
                        block[:, :nc] = ys
                        block[:, nc:] = discrete
                    else:
                        block = ys
                    rec.x.extend(block.tolist())  # (rows as lists: a quarter of the cost of row views)
                t_last = ts[-1]
                if nc:
                    y_last = ys[-1].copy()
                # The check flags every step at whose end a guard may hold: after a step it did
                # not flag, the held-back transition's guard is false, and it is released (what
                # hybrid.flows.Flows.after_step does on such a step).
                disarmed = None
            if code == EXAMINE:
                t_new, y_new = ctx.t, stepper.y[:nc].copy()
                y_prev = stepper.y_old[:nc].copy()
                if self.max_steps is not None or self.time_limit is not None:
                    self.watch(ctx.t_old, t_new, y_new, discrete, None)
                stepper.load_last()
                outcome, disarmed, dense = self.after_step(rt, segment, ctx.t_old, y_prev, t_new, y_new, discrete,
                                                        disarmed, stepper.dense_of_last, j, checked=True)
                if outcome is not None:
                    return outcome
                if keep:
                    dense = dense or stepper.dense_of_last()
                    self.finish_segment(segment, dense, t_new)
                    self.record_flow(ctx.t_old, t_new, dense, y_new, j, discrete)
                else:
                    segment.t_end = t_new
                    rec.add(t_new, j, mode, np.concatenate([y_new, discrete]))
                t_last, y_last = t_new, stepper.y.copy()
                if t_new < self.horizon:
                    continue
                code = FINISHED
            if self.progress is not None:
                self.show_progress(ctx.t)
            if code == FINISHED:
                return ctx.t, np.concatenate([stepper.y[:nc], discrete]), disarmed, "t_final", None
            state = np.concatenate([stepper.y[:nc], discrete])
            if code == FULL:
                if self.time_limit is not None:
                    self.watch(ctx.t_old, ctx.t, stepper.y[:nc], discrete, None)
                continue
            if code == TOO_SMALL:  # scipy's RK45 message for it
                raise self.step_failed(rt, ctx.t, state, "Required step size is less than spacing between numbers.")
            if code == CRAWLING:
                raise self.fail(self.crawl_message(ctx.t - ctx.t_old, "the compiled Dormand-Prince stepper"), ctx.t,
                                state)
            raise AssertionError(f"unknown return code {code} of the compiled stepper")
