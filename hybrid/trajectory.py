"""The result of a simulation: a hybrid trajectory on the hybrid time domain (t, j)."""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ModelError
from .signals import SIDES, Signal



@dataclass(frozen=True)
class Jump:
    """One discrete transition: at time ``t`` from jump count ``j`` to ``j + 1``."""

    t: float
    j: int
    source: str
    target: str
    label: str
    pre: dict[str, float]
    post: dict[str, float]


@dataclass(frozen=True)
class EventRecord:
    """One recorded crossing of a record-only event (hybrid.Event): at time ``t``,
    jump count ``j``, in ``mode``; ``direction`` +1 (negative to positive, in the
    order of integration) or -1; ``state`` at the crossing."""

    t: float
    j: int
    mode: str
    name: str
    direction: int
    state: dict[str, float]


@dataclass
class Segment:
    """One interval of flow: [t_start, t_end] at jump count j in one mode."""

    j: int
    mode: str
    t_start: float
    t_end: float
    times: list[float]          # step boundaries
    interpolants: list[Any]     # scipy DenseOutput per step
    discrete: np.ndarray        # discrete state values during the segment


class HybridTrajectory:
    """Samples ``t``, ``j``, ``mode``, ``x`` (samples x states), with pre- and
    post-jump samples both kept, plus the jumps and why the run ended.

    ``termination`` is one of ``"t_final"``, ``"terminal"``, ``"zeno"``,
    ``"blocked"``, ``"max_jumps"``; ``status`` is 0 for ``t_final`` and
    ``terminal``, 1 otherwise; ``message`` says more, and for Zeno
    ``zeno_time`` is the estimated accumulation time.  ``stats`` counts the
    solver's work over all flows: accepted ``steps``, and as in ``solve_ivp``
    ``nfev`` (flow evaluations), ``njev`` (Jacobian evaluations), ``nlu``
    (LU decompositions); also ``nfev``, ``njev``, ``nlu`` as attributes.
    """

    def __init__(self, *, t, j, mode, x, state_names, jumps, termination, message,
                 zeno_time=None, segments=None, outputs_fn=None, outputs=None, automaton_name="",
                 stats=None, events=None, discrete=(), output_names=None, inputs=None,
                 input_side: str = "right") -> None:
        self.t = np.asarray(t, dtype=float)
        self.j = np.asarray(j, dtype=int)
        self.mode = np.asarray(mode, dtype=str)
        self.x = np.asarray(x, dtype=float).reshape(len(self.t), len(state_names))
        self.state_names = tuple(state_names)
        self.jumps: list[Jump] = list(jumps)
        self.events: list[EventRecord] = list(events or [])
        self.termination = termination
        self.message = message
        self.zeno_time = zeno_time
        self.automaton_name = automaton_name
        self.stats: dict[str, int] = {"steps": 0, "nfev": 0, "njev": 0, "nlu": 0, **(stats or {})}
        self._segments: list[Segment] = segments or []
        self._outputs_fn = outputs_fn
        self._outputs: dict[str, np.ndarray] = dict(outputs or {})
        #: The integer-valued states (exported as integers).
        self.discrete_names = tuple(n for n in discrete if n in self.state_names)
        self._output_names = list(output_names) if output_names is not None else list(self._outputs)
        #: The signals that drove the automaton's inputs (name -> hybrid.Signal).
        self.inputs = dict(inputs or {})
        # at a break, the piece the run went on with: "left" in a backward run (Signal.__call__)
        self._input_side = input_side

    def input(self, name: str) -> np.ndarray:
        """The value of input ``name`` at every sample (its signal at ``t``; at a break, the value
        the run went on with: the next piece's, in the direction of integration, as the outputs
        and the guards read it)."""
        if name not in self.inputs:
            raise KeyError(f"'{self.automaton_name}' has no input '{name}' (inputs: {', '.join(self.inputs) or 'none'})")
        return np.asarray(self.inputs[name](self.t, side=self._input_side), dtype=float)

    @property
    def output_names(self) -> list[str]:
        """The names of the outputs the modes declare (in the order first declared)."""
        return list(self._output_names)

    @property
    def nfev(self) -> int:
        return self.stats["nfev"]

    @property
    def njev(self) -> int:
        return self.stats["njev"]

    @property
    def nlu(self) -> int:
        return self.stats["nlu"]

    @property
    def status(self) -> int:
        return 0 if self.termination in ("t_final", "terminal", "event") else 1

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def t_final(self) -> float:
        return float(self.t[-1]) if len(self.t) else float("nan")

    @property
    def flow_intervals(self) -> int:
        """How many flow intervals carry a dense output (0 without ``dense_output=True``)."""
        return sum(1 for seg in self._segments if seg.interpolants)

    @property
    def final_state(self) -> dict[str, float]:
        return self._typed(dict(zip(self.state_names, map(float, self.x[-1]))))

    def _typed(self, values: dict) -> dict:
        """{state: value} with the discrete states as ints."""
        return {n: (int(round(v)) if n in self.discrete_names else v) for n, v in values.items()}

    def _rows(self) -> list[list]:
        """The samples as lists, the discrete states' columns as ints (JSON and CSV)."""
        columns = [self.state_names.index(n) for n in self.discrete_names]
        rows = self.x.tolist()
        for row in rows:
            for c in columns:
                row[c] = int(round(row[c]))
        return rows

    @property
    def final_mode(self) -> str:
        return str(self.mode[-1])

    def state(self, name: str) -> np.ndarray:
        """The samples of one state."""
        try:
            return self.x[:, self.state_names.index(name)]
        except ValueError:
            raise KeyError(f"no state '{name}' (states: {', '.join(self.state_names)})") from None

    def output(self, name: str) -> np.ndarray:
        """The samples of a mode output (NaN at samples in modes without it)."""
        if name not in self._outputs:
            if self._outputs_fn is None:
                raise KeyError(f"no output '{name}' on this trajectory")
            self._outputs[name] = self._outputs_fn(self, name)
        return self._outputs[name]

    def at(self, t: float, j: int | None = None) -> dict[str, float]:
        """The state at time ``t`` and jump count ``j`` (default: the last j at
        ``t``), from the solver's dense output, so it needs
        ``simulate(..., dense_output=True)``; at a sample it is exact anyway."""
        t = float(t)
        inside = [s for s in self._segments if s.interpolants and s.t_start <= t <= s.t_end and (j is None or s.j == j)]
        if inside:
            seg = inside[-1]
            if j is None or not self._at_sample(t, j):
                nc = len(self.state_names) - len(seg.discrete)
                k = int(np.clip(np.searchsorted(seg.times, t, side="right") - 1, 0, len(seg.interpolants) - 1))
                cont = np.asarray(seg.interpolants[k](t), dtype=float).reshape(-1)[:nc]
                later = self._at_sample(t, None)
                if j is None and later is not None and self.j[later] > seg.j:
                    return dict(zip(self.state_names, map(float, self.x[later])))
                return dict(zip(self.state_names, map(float, np.concatenate([cont, seg.discrete]))))
        k = self._at_sample(t, j)
        if k is not None:
            return dict(zip(self.state_names, map(float, self.x[k])))
        if self.t.size and self.t[0] <= t <= self.t[-1] and not any(s.interpolants for s in self._segments):
            raise ValueError(f"t = {t} falls between samples and this trajectory has no dense output "
                             "(simulate(..., dense_output=True) keeps it)")
        raise ValueError(f"t = {t} (j = {j}) is not in the hybrid time domain of this trajectory")

    def resample(self, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, j, mode, x) on every flow interval at most ``spacing`` apart, from the dense
        output (each interval's ends included), for plots and measurements along the
        continuous trajectory.  Needs ``simulate(..., dense_output=True)``."""
        if not any(seg.interpolants for seg in self._segments):
            raise ValueError("this trajectory has no dense output (simulate(..., dense_output=True) keeps it)")
        from .interpolant import steps_at  # (scipy: not at import, for the CLI's start-up)

        ts, js, modes, xs = [], [], [], []
        for seg in self._segments:
            if not seg.interpolants or seg.t_end <= seg.t_start:
                continue
            n = max(2, int(np.ceil((seg.t_end - seg.t_start) / spacing)) + 1)
            grid = np.linspace(seg.t_start, seg.t_end, n)
            which = np.clip(np.searchsorted(seg.times, grid, side="right") - 1, 0, len(seg.interpolants) - 1)
            nc = len(self.state_names) - len(seg.discrete)
            cont = steps_at(seg.interpolants, which, grid)[:, :nc]
            ts.append(grid)
            js.append(np.full(n, seg.j))
            modes.append(np.full(n, seg.mode))
            xs.append(np.hstack([cont, np.broadcast_to(seg.discrete, (n, len(seg.discrete)))]))
        return np.concatenate(ts), np.concatenate(js), np.concatenate(modes), np.vstack(xs)

    def _at_sample(self, t: float, j: int | None) -> int | None:
        """Index of the last sample exactly at t (with jump count j)."""
        hits = np.nonzero((self.t == t) & ((self.j == j) if j is not None else True))[0]
        return int(hits[-1]) if hits.size else None

    # ------------------------------------------------------------- files
    def save(self, path: str | Path, outputs: list[str] | None = None) -> None:
        """Write an ``.npz`` file (arrays plus JSON metadata; no pickle): the samples, jumps,
        events, termination and counts, the discrete states' names, the input signals, and the
        ``outputs`` named; not the dense output (a loaded run is sampled only)."""
        meta = {"state_names": list(self.state_names), "jumps": [asdict(jp) for jp in self.jumps],
                "termination": self.termination, "message": self.message, "zeno_time": self.zeno_time,
                "automaton": self.automaton_name, "stats": self.stats,
                "events": [asdict(ev) for ev in self.events], "discrete": list(self.discrete_names),
                # the signals themselves (their samples and hold), so that traj.input survives
                "inputs": {name: asdict(signal) for name, signal in self.inputs.items()},
                "input_side": self._input_side}
        arrays = {"t": self.t, "j": self.j, "mode": self.mode, "x": self.x}
        for name in outputs or []:
            arrays[f"output:{name}"] = self.output(name)
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "HybridTrajectory":
        """Read a file written by :meth:`save`; a malformed one is a ModelError naming the file
        and the field (nothing in it is executed: JSON metadata and arrays, no pickle)."""
        where = f"trajectory file '{path}'"
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
            meta = json.loads(str(arrays["meta"]))
        except KeyError:
            raise ModelError(f"{where}: no 'meta' entry (not a file written by HybridTrajectory.save)") from None
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise ModelError(f"{where}: not a file written by HybridTrajectory.save ({exc})") from None
        if not isinstance(meta, dict):
            raise ModelError(f"{where}: its metadata is not an object")

        def field(key: str, kind: type | tuple, default: Any = None) -> Any:
            value = meta.get(key, default)
            if not isinstance(value, kind):
                raise ModelError(f"{where}: '{key}' must be {getattr(kind, '__name__', kind)}, got {value!r:.80}")
            return value

        def records(key: str, make) -> list:
            out = []
            for k, item in enumerate(field(key, list, [])):
                try:
                    out.append(make(**item))
                except (TypeError, ValueError) as exc:
                    raise ModelError(f"{where}: '{key}'[{k}] is malformed ({exc})") from None
            return out

        missing = [name for name in ("t", "j", "mode", "x") if name not in arrays]
        if missing:
            raise ModelError(f"{where}: missing array(s) {', '.join(missing)}")
        state_names = field("state_names", list)
        discrete = field("discrete", list, [])
        if not all(isinstance(n, str) for n in state_names + discrete) or not set(discrete) <= set(state_names):
            raise ModelError(f"{where}: 'state_names' and 'discrete' must be names, the discrete ones among the states")
        inputs = {}
        for name, signal in field("inputs", dict, {}).items():
            try:
                inputs[name] = Signal(**signal)
            except (TypeError, ValueError) as exc:  # ModelError is a ValueError
                raise ModelError(f"{where}: input '{name}' is malformed ({exc})") from None
        side = field("input_side", str, "right")
        if side not in SIDES:
            raise ModelError(f"{where}: 'input_side' must be 'right' or 'left', got {side!r:.80}")
        outputs = {k.split(":", 1)[1]: v for k, v in arrays.items() if k.startswith("output:")}
        told = dict(jumps=records("jumps", Jump), termination=field("termination", str), message=field("message", str),
                    zeno_time=field("zeno_time", (int, float, type(None))), automaton_name=field("automaton", str, ""),
                    stats=field("stats", dict, {}), events=records("events", EventRecord))
        try:
            return cls(t=arrays["t"], j=arrays["j"], mode=arrays["mode"], x=arrays["x"], state_names=state_names,
                       outputs=outputs, discrete=discrete, inputs=inputs, input_side=side, **told)
        except (TypeError, ValueError) as exc:
            raise ModelError(f"{where}: its arrays do not fit its states ({exc})") from None

    def to_dict(self, outputs: list[str] | None = None) -> dict[str, Any]:
        """Plain data for JSON: samples (discrete states as integers), the modes' outputs
        (``outputs``: which; default all; None where a sample's mode lacks one), the inputs'
        values at the samples, jumps and termination."""
        rows = self._rows()
        names = self.output_names if outputs is None else list(outputs)
        return {"automaton": self.automaton_name, "termination": self.termination, "message": self.message,
                "zeno_time": self.zeno_time, "stats": dict(self.stats), "states": list(self.state_names),
                "discrete": list(self.discrete_names),
                "t": self.t.tolist(), "j": self.j.tolist(), "mode": self.mode.tolist(), "x": rows,
                "outputs": {n: [None if v != v else float(v) for v in self.output(n)] for n in names},
                "inputs": {n: [float(v) for v in self.input(n)] for n in self.inputs},
                "jumps": [dict(asdict(jp), pre=self._typed(jp.pre), post=self._typed(jp.post))
                          for jp in self.jumps],
                "events": [dict(asdict(ev), state=self._typed(ev.state)) for ev in self.events]}

    def to_csv(self, path: str | Path, outputs: list[str] | None = None) -> None:
        """Write the samples as CSV: t, j, mode, the states (discrete ones as integers),
        then the outputs (empty where a sample's mode lacks one), then the inputs' values.
        Pre- and post-jump samples are both rows (same t, consecutive j)."""
        import csv

        names = self.output_names if outputs is None else list(outputs)
        values = [self.output(n) for n in names] + [self.input(n) for n in self.inputs]
        names = names + list(self.inputs)
        with open(path, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(["t", "j", "mode", *self.state_names, *names])
            for k, row in enumerate(self._rows()):
                states = [repr(v) if isinstance(v, float) else v for v in row]
                outs = ["" if v[k] != v[k] else repr(float(v[k])) for v in values]
                writer.writerow([repr(float(self.t[k])), int(self.j[k]), self.mode[k], *states, *outs])

    # -------------------------------------------------------------- views
    def plot(self, states: list[str] | None = None, ax=None, *, shade_modes: bool = True):
        """States against t: one curve per flow interval (smooth from the dense output
        when the run kept it, else the samples), the background shaded by mode, each jump
        drawn once as a dotted step from its pre- to its post-jump value, a Zeno time as one
        line; the y axis names the states, the legend sits outside the curves.  Returns the axes."""
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Patch

        names = list(states or self.state_names)
        unknown = [n for n in names if n not in self.state_names]
        if unknown:
            raise KeyError(f"no state {', '.join(unknown)} (states: {', '.join(self.state_names)})")
        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4), layout="constrained")
        handles = []
        modes = list(dict.fromkeys(self.mode.tolist()))
        if shade_modes and len(modes) > 1:
            shades = {m: plt.get_cmap("Pastel2")(k % 8) for k, m in enumerate(modes)}
            for start, end, mode in self._mode_spans():
                ax.axvspan(start, end, color=shades[mode], alpha=0.5, lw=0, zorder=0)
            handles += [Patch(color=shades[m], alpha=0.5, label=f"mode {m}") for m in modes]
        curves = list(self._flow_curves())
        drawn_steps = 0
        for k, name in enumerate(names):
            column = self.state_names.index(name)
            color = f"C{k % 10}"
            for n, (ts, xs) in enumerate(curves):
                line, = ax.plot(ts, xs[:, column], color=color, lw=1.4)
                if n == 0:
                    line.set_label(name)
                    handles.append(line)
            steps = [[(jp.t, jp.pre[name]), (jp.t, jp.post[name])] for jp in self.jumps
                     if name in jp.pre and jp.pre[name] != jp.post[name]]
            if steps:
                ax.add_collection(LineCollection(steps, colors=color, linestyles=":", linewidths=0.9))
                drawn_steps += len(steps)
        if drawn_steps:  # jumps that change no drawn state show as mode changes only
            handles.append(plt.Line2D([], [], color="0.3", ls=":", label=f"jump ({len(self.jumps)})"))
        if self.zeno_time is not None:
            handles.append(ax.axvline(self.zeno_time, color="0.2", lw=0.8, ls="--",
                                      label=f"Zeno time {self.zeno_time:.4g}"))
        ax.set_xlabel("t")
        ax.set_ylabel(", ".join(names) if len(names) <= 4 else "state")
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
        ax.set_title(f"{self.automaton_name}: {len(self.jumps)} jumps, {self.termination}")
        return ax

    def _mode_spans(self):
        """(start, end, mode) of each stretch of time spent in one mode."""
        spans = []
        for k in range(len(self.t)):
            mode, t = str(self.mode[k]), float(self.t[k])
            if spans and spans[-1][2] == mode:
                spans[-1][1] = t
            else:
                if spans:
                    spans[-1][1] = t
                spans.append([t, t, mode])
        return [tuple(span) for span in spans if span[1] > span[0]]

    def _flow_curves(self, per_step: int = 8):
        """(t, x) of each flow interval: from the dense output where there is
        one (smooth curves), else the samples."""
        if not any(seg.interpolants for seg in self._segments):
            for jj in np.unique(self.j):
                sel = self.j == jj
                yield self.t[sel], self.x[sel]
            return
        span = max(float(self.t[-1] - self.t[0]), 0.0) if len(self.t) else 0.0
        for seg in self._segments:
            if not seg.interpolants:
                continue
            ts, xs = [], []
            for k, interp in enumerate(seg.interpolants):
                # At least per_step points a step, and about 1000 over the whole run, so a
                # long step (a parabola in one step) is still drawn as a curve.
                share = abs(seg.times[k + 1] - seg.times[k]) / span if span > 0 else 0.0
                grid = np.linspace(seg.times[k], seg.times[k + 1], max(per_step, int(math.ceil(1000 * share))) + 1)[:-1]
                ts.append(grid)
                xs.append(np.asarray(interp(grid)).reshape(-1, len(grid)).T)
            end = np.asarray(seg.interpolants[-1](seg.t_end)).reshape(-1)
            ts.append([seg.t_end])
            xs.append(end[None, :])
            cont = np.vstack(xs)[:, :len(self.state_names) - len(seg.discrete)]
            disc = np.broadcast_to(seg.discrete, (len(cont), len(seg.discrete)))
            yield np.concatenate(ts), np.hstack([cont, disc])

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        return (f"HybridTrajectory({self.automaton_name!r}, {len(self.t)} samples, t in "
                f"[{self.t[0]:g}, {self.t[-1]:g}], {len(self.jumps)} jumps, termination={self.termination!r})")

    def _repr_markdown_(self) -> str:
        rows = "\n".join(f"| {jp.t:.6g} | {jp.j} | {jp.source} | {jp.target} | {jp.label} |" for jp in self.jumps[:10])
        more = f"\n\n... and {len(self.jumps) - 10} more jumps" if len(self.jumps) > 10 else ""
        return (f"**HybridTrajectory** `{self.automaton_name}`: {len(self.t)} samples, "
                f"t in [{self.t[0]:g}, {self.t[-1]:g}], termination `{self.termination}` ({self.message})\n\n"
                f"| t | j | source | target | label |\n|---|---|---|---|---|\n{rows}{more}")
