"""Parameter sweeps: one simulation per point of a grid of parameter values, on all cores
through the campaign machinery (:mod:`hybrid.campaign`: streamed to a folder, resumable,
a progress bar), gathered into one table.

>>> import hybrid
>>> decay = hybrid.Automaton("decay", ["x"], {"k": 1.0}, [hybrid.Mode("m", {"x": "-k*x"})], [],
...                          {"mode": "m", "state": {"x": 1.0}})
>>> rows = sweep(decay, {"k": [0.5, 1.0]}, 2.0, workers=1, progress=False)
>>> [(row["k"], row["termination"], round(row["final x"], 6)) for row in rows]
[(0.5, 't_final', 0.367879), (1.0, 't_final', 0.135335)]
"""

from __future__ import annotations

import csv
import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .campaign import run_campaign
from .errors import ModelError, SimulationError
from .io import fingerprint
from .model import Automaton, from_dict

#: Columns every row has, before the parameters' and the final state's.
COLUMNS = ("run", "status", "termination", "message", "jumps", "t_final", "zeno_time", "final_mode", "steps")


def parse_grid(items: Sequence[str]) -> dict[str, list[float]]:
    """``["k=0.1:1.0:10", "c=1,2"]`` -> ``{"k": [0.1, ..., 1.0], "c": [1.0, 2.0]}``
    (N evenly spaced values, both ends included, or a list).

    >>> parse_grid(["k=0:1:3", "c=2,5"])
    {'k': [0.0, 0.5, 1.0], 'c': [2.0, 5.0]}
    """
    grid: dict[str, list[float]] = {}
    for item in items:
        if "=" not in item:
            raise ModelError(f"--param '{item}': expected NAME=LOW:HIGH:N or NAME=V1,V2,...")
        name, spec = (part.strip() for part in item.split("=", 1))
        values = parse_values(spec, f"--param '{item}'")
        if name in grid:
            raise ModelError(f"--param '{item}': '{name}' is given twice")
        grid[name] = values
    return grid


def parse_values(text: str, where: str) -> list[float]:
    """``"LOW:HIGH:N"`` (N evenly spaced values, both ends included) or ``"V1,V2,..."``.

    >>> parse_values("0:1:5", "--t-eval")
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    try:
        if ":" in text:
            low, high, count = text.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            # 15 significant digits: 0.05 + 0.05 k reads 0.15, not 0.15000000000000002
            values = [float(f"{float(low) + (float(high) - float(low)) * k / max(n - 1, 1):.15g}") for k in range(n)]
        else:
            values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ModelError(f"{where}: expected LOW:HIGH:N (N >= 1) or V1,V2,... with numbers, got '{text}'") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ModelError(f"{where}: the values must be finite numbers, got '{text}'")
    return values


def grid_points(grid: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The cartesian product of the grid, the last parameter varying fastest."""
    names = list(grid)
    return [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))]


def _one_run(model: dict, points: list, t_span, options: dict, k: int) -> dict[str, Any]:
    automaton = from_dict(model).with_params(**points[k])
    from .simulate import simulate

    try:
        traj = simulate(automaton, t_span, **options)
        message = traj.message
    except SimulationError as exc:
        traj, message = exc.trajectory, str(exc)
    row = {"run": k, "status": traj.status if message == traj.message else 2, "termination": traj.termination,
           "message": message, "jumps": len(traj.jumps), "t_final": traj.t_final,
           "zeno_time": None if traj.zeno_time is None else float(traj.zeno_time),
           "final_mode": traj.final_mode,
           "steps": traj.stats["steps"], **points[k]}
    row.update({f"final {n}": v for n, v in traj.final_state.items()})
    return row


def sweep(automaton: Automaton, grid: Mapping[str, Sequence[float]], t_span: float | Sequence[float], *,
          out: str | Path | None = None, workers: int | None = None, progress: bool = True, force: bool = False,
          **options: Any) -> list[dict[str, Any]]:
    """One ``hybrid.simulate(automaton.with_params(**point), t_span, **options)`` per point
    of ``grid`` (parameter -> values; their cartesian product), on ``workers`` processes
    (default: all cores).  With ``out`` the runs go to a campaign folder and a repeated
    call computes only the missing ones.  Returns one row per point: the point, how the
    run ended (``status`` 0 fine, 1 ended early, 2 a simulation error), its jumps, final
    time, mode and state."""
    if not isinstance(grid, Mapping) or not grid:
        raise ModelError("sweep: give at least one parameter and its values")
    unknown = [n for n in grid if n not in automaton.params]
    if unknown:
        raise ModelError(f"sweep: unknown parameter(s) {', '.join(unknown)} of '{automaton.name}' "
                         f"(parameters: {', '.join(automaton.params) or 'none'})")
    points = grid_points(grid)
    automaton.with_params(**points[0])  # a bad value fails here, in one line, before any worker starts
    task = functools.partial(_one_run, automaton.to_dict(), points, t_span, dict(options))
    parameters = {"task": "hybrid.sweep", "model": fingerprint(automaton), "grid": {k: list(v) for k, v in grid.items()},
                  "t_span": t_span, "options": {k: repr(v) for k, v in sorted(options.items())}}
    return run_campaign(task, len(points), parameters=parameters, out=out, workers=workers, progress=progress,
                        force=force, desc=f"sweep {automaton.name}", name="sweep")


def table_columns(automaton: Automaton, grid: Mapping[str, Sequence[float]]) -> list[str]:
    """The table's columns: how each run ended, the grid point, the final state."""
    return list(COLUMNS) + list(grid) + [f"final {s}" for s in automaton.all_states]


def write_table(rows: Sequence[Mapping[str, Any]], path: str | Path, columns: Sequence[str] | None = None) -> None:
    """The sweep's rows as one CSV table (``columns``: their order; default the first row's).
    A resumed sweep reads its rows back from the campaign folder: give the columns so the
    table is the same as the first time."""
    columns = list(columns) if columns is not None else (list(rows[0]) if rows else list(COLUMNS))
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(float(v)) if isinstance(v, float) else v) for k, v in row.items()})
