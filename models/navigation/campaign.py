"""The statistical study: many random environments, each run with and without the
adaptive function, on all cores, seeded, streamed to disk as runs finish.

    python -m models.navigation.campaign --runs 1000 --obstacles 10 --out results/study

>>> rows = campaign(2, n_obstacles=3, seed=0, workers=1, progress=False)
>>> sorted({(r["run"], r["adaptive"]) for r in rows})
[(0, False), (0, True), (1, False), (1, True)]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from functools import partial
from io import StringIO
from pathlib import Path
from typing import Any

import numpy as np

import hybrid
from hybrid.campaign import atomic_write, run_campaign

from ..plotting import save_figure
from .model import build
from .run import run
from .scenario import DEFAULT_RULES, RULES, random_scenario, rules_params

FIELDS = ["run", "seed", "n_obstacles", "rules", "variant", "adaptive", "planned", "safety", "outcome", "reached", "collided", "time_to_target",
          "I_v", "I_w", "min_clearance", "path_length", "switches", "negative_v_fraction", "termination"]


LABELS = {"adaptive": ("with AF", "without AF"), "planned": ("planned", "reactive"),
          "perceived": ("perceived", "known")}


def variant(row: dict[str, Any]) -> bool:
    """The side of the pair a row is on (True: with AF, or planned)."""
    return bool(row.get("variant", row["adaptive"]))


def run_pair(seed: int, n_obstacles: int, safety: bool, t_final: float, moving: float = 0.0,
             compare: str = "adaptive", rules: str = DEFAULT_RULES, backend: str = "vm") -> list[dict[str, Any]]:
    """One environment (seed), run twice: with and without the adaptive function
    (``compare="adaptive"``), planned and reactive (``"planned"``), or on perceived and on
    known obstacles (``"perceived"``), the last two with the adaptive function; under the
    rule set ``rules`` (``"safe"`` or ``"paper"``, scenario.RULES); ``backend``: hybrid.simulate's
    (``"compiled"``: the compiled stepper)."""
    scenario = random_scenario(n_obstacles, seed, moving=moving, params=rules_params(rules))
    rows = []
    for side in (True, False):
        adaptive, planned = (side, False) if compare == "adaptive" else (True, side and compare == "planned")
        if compare == "perceived" and side:
            from .perception import run_perceived

            result = run_perceived(scenario, safety=safety, t_final=t_final)
        else:
            result = run(scenario, adaptive=adaptive, safety=safety, t_final=t_final, planned=planned, backend=backend)
        row = {k: v for k, v in result.row().items() if k in FIELDS}
        row.update(seed=seed, n_obstacles=n_obstacles, rules=rules, variant=side, adaptive=adaptive,
                   planned=planned, safety=safety)
        rows.append(row)
    return rows


def _pair(k: int, seed: int, n_obstacles: int, safety: bool, t_final: float, moving: float,
          compare: str, rules: str = DEFAULT_RULES, backend: str = "vm") -> list[dict[str, Any]]:
    """Run k of a campaign: the environment of seed ``seed + k``."""
    rows = run_pair(seed + k, n_obstacles, safety, t_final, moving, compare, rules, backend)
    for row in rows:
        row["run"] = k
    return rows


def structure(n_obstacles: int, seed: int, safety: bool, moving: float, rules: str = DEFAULT_RULES) -> str:
    """The fingerprint of the automaton of the campaign's first environment, with the
    adaptive function: it changes when the model does, so a campaign folder is never
    resumed with runs of another model."""
    scenario = random_scenario(n_obstacles, seed, moving=moving, params=rules_params(rules))
    return hybrid.fingerprint(build(scenario, adaptive=True, safety=safety))


def campaign(n_runs: int, n_obstacles: int = 10, seed: int = 0, workers: int | None = None, safety: bool = True,
             t_final: float = 200.0, out: str | Path | None = None, progress: bool = True,
             scheduler: str | Any | None = None, moving: float = 0.0,
             compare: str = "adaptive", force: bool = False, rules: str = DEFAULT_RULES,
             backend: str = "vm") -> list[dict[str, Any]]:
    """Run k uses the environment of seed ``seed + k``.  Rows come back sorted by
    (run, adaptive), so the result does not depend on ``workers`` (default: all cores) or
    on the scheduler.  With ``out`` (a directory), the campaign is kept there
    (:func:`hybrid.campaign.run_campaign`: a manifest of these parameters and of the model's
    fingerprint, one checksummed file per environment written as it finishes, a lock), a
    rerun computes only the environments missing (an interrupted campaign resumes), a rerun
    with other parameters is refused unless ``force``, and ``out/runs.csv`` is written at
    the end.  ``scheduler``: the address of a Dask distributed scheduler (or a ``Client``)
    to run on instead of the local process pool.  ``moving``: the share of moving obstacles
    (``random_scenario(..., moving=...)``).  ``compare``: ``"adaptive"`` (with / without the
    adaptive function), ``"planned"`` (the planned mode against the reactive one) or
    ``"perceived"``.  ``rules``: ``"safe"`` (the default) or ``"paper"`` (scenario.RULES).
    ``backend``: ``"vm"`` (scipy's LSODA, the shipped studies) or ``"compiled"`` (hybrid.simulate's
    compiled stepper, Dormand-Prince 5(4) in C: the same outcomes to the solver's tolerance, not
    bit for bit, so a campaign folder records it and is never resumed with the other)."""
    if backend not in ("vm", "compiled"):
        raise hybrid.ModelError(f"campaign: backend is 'vm' or 'compiled', not {backend!r}")
    if backend == "compiled" and compare == "perceived":
        raise hybrid.ModelError("campaign: compare='perceived' runs on the vm backend only")
    if rules not in RULES:
        raise hybrid.ModelError(f"campaign: rules are one of {', '.join(RULES)}, not {rules!r}")
    if compare not in LABELS:
        raise hybrid.ModelError(f"campaign: compare is one of {', '.join(LABELS)}, not {compare!r}")
    for name, value in (("n_obstacles", n_obstacles), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise hybrid.ModelError(f"campaign: {name} must be a non-negative integer, not {value!r}")
    if not (isinstance(t_final, (int, float)) and math.isfinite(t_final) and t_final > 0):
        raise hybrid.ModelError(f"campaign: t_final must be a positive number, not {t_final!r}")
    if not (isinstance(moving, (int, float)) and 0.0 <= moving <= 1.0):
        raise hybrid.ModelError(f"campaign: moving is a share between 0 and 1, not {moving!r}")
    parameters = {"study": "navigation", "n_obstacles": n_obstacles, "seed": seed, "safety": bool(safety),
                  "t_final": float(t_final), "moving": float(moving), "compare": compare, "rules": rules}
    if backend != "vm":
        parameters["backend"] = backend  # only then: folders made before the backend existed stay valid
    if out is not None:
        parameters["model"] = structure(n_obstacles, seed, safety, moving, rules)
    task = partial(_pair, seed=seed, n_obstacles=n_obstacles, safety=safety, t_final=t_final, moving=moving,
                   compare=compare, rules=rules, backend=backend)
    # Build the compiled functions of the environments' structure once, before the pool's workers
    # are forked from this process: they inherit them instead of each building its own (3 s a
    # worker at 10 obstacles, the parent then idle while they run).
    warm_up = partial(run_pair, seed, n_obstacles, safety, 1e-3, moving, compare, rules, backend)
    pairs = run_campaign(task, n_runs, parameters=parameters, out=out, workers=workers, scheduler=scheduler,
                         progress=progress, force=force, prepare=warm_up,
                         desc=f"{n_obstacles} obstacles, safety {'on' if safety else 'off'}")
    rows = [row for pair in pairs for row in pair]
    rows.sort(key=lambda r: (r["run"], not variant(r)))
    if out is not None:
        buffer = StringIO()
        writer = csv.DictWriter(buffer, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
        _atomic_write(Path(out) / "runs.csv", buffer.getvalue())
    return rows


def _atomic_write(path: Path, text: str) -> None:
    try:
        atomic_write(path, text)
    except OSError as exc:
        raise hybrid.ModelError(f"campaign: cannot write {path}: {exc.strerror or exc}") from None


def _mean_ci(values: np.ndarray) -> tuple[float, float, float]:
    n = len(values)
    if n == 0:
        return math.nan, math.nan, math.nan
    mean = float(np.mean(values))
    half = 1.96 * float(np.std(values, ddof=1)) / math.sqrt(n) if n > 1 else math.nan
    return mean, mean - half, mean + half


def summarize(rows: list[dict[str, Any]], bootstrap: int = 2000, seed: int = 0) -> dict[str, Any]:
    """The study's table: per variant (with / without AF) success, collisions, means; and
    the smoothness gains 1 - I_AF / I_noAF over the environments where both runs reached
    the target, as the mean of per-run gains and as the ratio of means, with 95 % CIs
    (normal for the mean, a seeded bootstrap for the ratio of means)."""
    table: dict[str, Any] = {}
    for side in (True, False):
        sel = [r for r in rows if variant(r) == side]
        key = "with_af" if side else "without_af"
        reached = [r for r in sel if r["reached"] and not r["collided"]]
        table[key] = {
            "runs": len(sel),
            "success_rate": len(reached) / len(sel) if sel else math.nan,
            "collisions": sum(1 for r in sel if r["collided"]),
            "timeouts": sum(1 for r in sel if r["outcome"] == "timeout"),
            "stuck": sum(1 for r in sel if r["outcome"] == "stuck"),
            "mean_time_to_target": float(np.mean([r["time_to_target"] for r in sel if r["reached"]]))
            if any(r["reached"] for r in sel) else math.nan,
            "mean_I_v": float(np.mean([r["I_v"] for r in reached])) if reached else math.nan,
            "mean_I_w": float(np.mean([r["I_w"] for r in reached])) if reached else math.nan,
            "mean_switches": float(np.mean([r["switches"] for r in sel])) if sel else math.nan,
            "mean_path_length": float(np.mean([float(r["path_length"]) for r in reached])) if reached and
            "path_length" in reached[0] else math.nan,
            "mean_min_clearance": float(np.mean([c for c in (float(r["min_clearance"]) for r in sel)
                                                 if math.isfinite(c)] or [math.nan])) if sel and
            "min_clearance" in sel[0] else math.nan,
        }
    pairs: dict[int, dict[bool, dict[str, Any]]] = {}
    for r in rows:
        pairs.setdefault(r["run"], {})[variant(r)] = r
    both = [p for p in pairs.values() if len(p) == 2 and all(p[a]["reached"] and not p[a]["collided"] for a in p)]
    table["paired_runs"] = len(both)
    rng = np.random.default_rng(seed)
    for name in ("I_v", "I_w"):
        with_af = np.array([p[True][name] for p in both])
        without = np.array([p[False][name] for p in both])
        valid = without > 0
        per_run = 1.0 - with_af[valid] / without[valid]
        mean, low, high = _mean_ci(per_run)
        if len(both):
            ratio = 1.0 - with_af.mean() / without.mean()
            idx = rng.integers(0, len(both), size=(bootstrap, len(both)))
            boot = 1.0 - with_af[idx].mean(axis=1) / without[idx].mean(axis=1)
            ratio_ci = (float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5)))
        else:
            ratio, ratio_ci = math.nan, (math.nan, math.nan)
        table[f"gain_{name}"] = {"mean_of_per_run_gains": mean, "ci95": (low, high),
                                 "ratio_of_means": float(ratio), "ratio_ci95": ratio_ci}
    return table


def format_table(table: dict[str, Any], labels: tuple[str, str] = LABELS["adaptive"]) -> str:
    a, b = table["with_af"], table["without_af"]
    lines = [f"{'':28}{labels[0]:>12}{labels[1]:>12}"]
    for key, label, fmt in (("runs", "runs", "{:.0f}"), ("success_rate", "success rate", "{:.3f}"),
                            ("collisions", "collisions", "{:.0f}"), ("timeouts", "timeouts", "{:.0f}"),
                            ("stuck", "stuck (Zeno/blocked)", "{:.0f}"),
                            ("mean_time_to_target", "mean time to target [s]", "{:.2f}"),
                            ("mean_I_v", "mean I_v", "{:.4f}"), ("mean_I_w", "mean I_w", "{:.4f}"),
                            ("mean_switches", "mean switches", "{:.2f}"),
                            ("mean_path_length", "mean path length [m]", "{:.2f}"),
                            ("mean_min_clearance", "mean min clearance [m]", "{:.3f}")):
        lines.append(f"{label:28}{fmt.format(a[key]):>12}{fmt.format(b[key]):>12}")
    lines.append(f"paired runs (both reached): {table['paired_runs']}")
    for name in ("I_v", "I_w"):
        g = table[f"gain_{name}"]
        lines.append(f"gain {name} ({labels[0]} over {labels[1]}): mean of per-run gains {100 * g['mean_of_per_run_gains']:.1f} % "
                     f"(95 % CI {100 * g['ci95'][0]:.1f} to {100 * g['ci95'][1]:.1f}); ratio of means "
                     f"{100 * g['ratio_of_means']:.1f} % (95 % CI {100 * g['ratio_ci95'][0]:.1f} to "
                     f"{100 * g['ratio_ci95'][1]:.1f})")
    return "\n".join(lines)


def study_figures(rows: list[dict[str, Any]], path: str | Path, labels: tuple[str, str] = LABELS["adaptive"]) -> None:
    """Histograms of I_v and I_w with and without the adaptive function, and of the
    paired differences, over the environments where both runs succeeded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs: dict[int, dict[bool, dict[str, Any]]] = {}
    for r in rows:
        pairs.setdefault(r["run"], {})[variant(r)] = r
    both = [p for p in pairs.values() if len(p) == 2 and all(p[a]["reached"] and not p[a]["collided"] for a in p)]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for col, name in enumerate(("I_v", "I_w")):
        a = np.array([p[True][name] for p in both])
        b = np.array([p[False][name] for p in both])
        top = np.percentile(np.concatenate([a, b]), 99) if len(both) else 1.0
        bins = np.linspace(0, top, 40)
        axes[0, col].hist(b, bins=bins, alpha=0.6, label=labels[1])
        axes[0, col].hist(a, bins=bins, alpha=0.6, label=labels[0])
        axes[0, col].set_xlabel(f"{name} (99th percentile and below)")
        axes[0, col].legend()
        diff = b - a
        axes[1, col].hist(np.clip(diff, *np.percentile(diff, [1, 99])) if len(diff) else diff, bins=40, color="C2")
        axes[1, col].axvline(0, color="k", lw=0.8)
        axes[1, col].set_xlabel(f"paired difference {name}({labels[1]}) - {name}({labels[0]})")
    fig.suptitle(f"{len(both)} environments where both runs reached the target")
    save_figure(fig, path, dpi=100)


def write_study(rows: list[dict[str, Any]], out: str | Path, meta: dict[str, Any],
                labels: tuple[str, str] = LABELS["adaptive"]) -> str:
    """Save the table (CSV, JSON and text) and the figures of a finished study; return the text."""
    out = Path(out)
    table = summarize(rows)
    text = format_table(table, labels)
    _atomic_write(out / "table.json", json.dumps({**meta, "table": table}, indent=2) + "\n")
    lines = ["metric,with_af,without_af"]
    for key in table["with_af"]:
        lines.append(f"{key},{table['with_af'][key]},{table['without_af'][key]}")
    for name in ("I_v", "I_w"):
        g = table[f"gain_{name}"]
        lines.append(f"gain_{name}_mean_of_per_run,{g['mean_of_per_run_gains']},")
        lines.append(f"gain_{name}_mean_of_per_run_ci95,{g['ci95'][0]},{g['ci95'][1]}")
        lines.append(f"gain_{name}_ratio_of_means,{g['ratio_of_means']},")
        lines.append(f"gain_{name}_ratio_of_means_ci95,{g['ratio_ci95'][0]},{g['ratio_ci95'][1]}")
    lines.append(f"paired_runs,{table['paired_runs']},")
    _atomic_write(out / "table.csv", "\n".join(lines) + "\n")
    _atomic_write(out / "table.txt", text + "\n")
    study_figures(rows, out / "histograms.png", labels)
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="The navigation statistical study.")
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--obstacles", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--scheduler", default=None, help="address of a Dask scheduler")
    parser.add_argument("--t-final", type=float, default=200.0)
    parser.add_argument("--no-safety", action="store_true")
    parser.add_argument("--moving", type=float, default=0.0, help="share of moving obstacles")
    parser.add_argument("--compare", choices=sorted(LABELS), default="adaptive",
                        help="adaptive: with/without AF; planned: planned vs reactive; perceived: perceived vs known "
                             "obstacles (the last two with AF)")
    parser.add_argument("--out", default="results/study", help="output directory (resumable)")
    parser.add_argument("--force", action="store_true", help="start afresh in a folder started with other parameters")
    parser.add_argument("--rules", choices=sorted(RULES), default=DEFAULT_RULES,
                        help="safe: avoid the nearest influence ellipse (default); paper: the spec's nearest centre")
    args = parser.parse_args(argv)
    safety = not args.no_safety
    try:
        rows = campaign(args.runs, args.obstacles, args.seed, args.workers, safety, args.t_final, out=args.out,
                        scheduler=args.scheduler, moving=args.moving, compare=args.compare, force=args.force,
                        rules=args.rules)
    except hybrid.ModelError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(write_study(rows, args.out, {"runs": args.runs, "obstacles": args.obstacles, "seed": args.seed,
                                       "safety": safety, "moving": args.moving, "compare": args.compare,
                                       "rules": args.rules},
                      LABELS[args.compare]))


if __name__ == "__main__":
    main()
