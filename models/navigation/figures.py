"""The navigation figures of docs/navigation.md (the paper's Figs. 4-7), made by
``hybrid figures`` (or ``python -m models.navigation.figures [--out docs/figures]``).

Scenes are chosen by deterministic searches over ``random_scenario`` seeds, described
in docs/navigation.md; the Fig. 6 scene is read from models/navigation/fig6_scenario.json,
which ``--search-fig6`` rewrites.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from models.navigation import Scenario, clearance, random_scenario, run  # noqa: E402
from models.navigation.model import ADAPT_LABELS, APPROACH  # noqa: E402
from models.navigation.plots import draw_run  # noqa: E402
from models.plotting import save_figure  # noqa: E402

FIG6 = Path(__file__).resolve().parent / "fig6_scenario.json"
COLLISION = Path(__file__).resolve().parent / "collision_scene.json"
DOCS_FIGURES = Path(__file__).resolve().parents[2] / "docs" / "figures"
STUDY = Path(__file__).resolve().parents[2] / "results" / "study_safe" / "runs.csv"  # the safe rules, the default
PLANNED = Path(__file__).resolve().parents[2] / "results" / "study_planned" / "runs.csv"


def directions(result) -> set[float]:
    return {jp.post["dir"] for jp in result.trajectory.jumps
            if jp.target == APPROACH and jp.source == "attraction" and jp.label not in ADAPT_LABELS}


def seed_with_direction(n_obstacles: int, direction: float, min_switches: int = 2) -> int:
    """The first seed whose run reaches the target and avoids in the given direction
    (+1 clockwise, -1 counter-clockwise; the direction is kept over one avoidance episode,
    and most runs have a single one)."""
    for seed in range(500):
        result = run(random_scenario(n_obstacles, seed))
        if result.outcome == "reached" and result.switches >= min_switches and directions(result) == {direction}:
            return seed
    raise RuntimeError("no seed found")


def fig4(out: Path) -> dict:
    seeds = {3: seed_with_direction(3, 1.0, 3), 10: seed_with_direction(10, -1.0, 6)}
    names = {3: "clockwise", 10: "counter-clockwise"}
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5))
    for ax, (n, seed) in zip(axes, seeds.items()):
        scenario = random_scenario(n, seed)
        draw_run(ax, scenario, run(scenario))
        # two lines: one would be wider than its panel (a new user saw it cut at the left)
        ax.set_title(f"seed {seed}, {names[n]} avoidance:\n" + ax.get_title(), fontsize=9)
    fig.suptitle("Fig. 4: paths coloured by mode; dashed: the limit-cycle track planned when each obstacle "
                 "is first avoided")
    save_figure(fig, out / "nav_fig4_paths.png", dpi=100)
    return seeds


def resampled_outputs(scenario: Scenario, result, adaptive: bool, safety: bool, names: list[str]):
    import hybrid

    from models.navigation import build

    model = build(scenario, adaptive=adaptive, safety=safety)
    t, _, modes, x = result.trajectory.resample(0.02)
    names_x = result.trajectory.state_names
    out = {n: np.full(len(t), np.nan) for n in names}
    for k in range(len(t)):
        if modes[k] == "target_reached":
            continue
        values = hybrid.evaluate(model, str(modes[k]), dict(zip(names_x, x[k])), t=t[k])
        for n in names:
            out[n][k] = values[n]
    return t, out


def fig5(out: Path, seed: int) -> None:
    scenario = random_scenario(10, seed)
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for col, adaptive in enumerate((False, True)):
        result = run(scenario, adaptive=adaptive)
        t, values = resampled_outputs(scenario, result, adaptive, True, ["v", "w", "G_v", "G_w"])
        label = "with AF" if adaptive else "without AF"
        axes[0, col].plot(t, values["v"], lw=1)
        axes[0, col].set_ylabel("v [m/s]")
        axes[0, col].set_title(f"{label}: I_v = {result.I_v:.3f}, I_w = {result.I_w:.3f}")
        axes[1, col].plot(t, values["w"], lw=1, color="C1")
        axes[1, col].set_ylabel("w [rad/s]")
        axes[2, col].plot(t, values["G_v"], lw=1, label="G_v")
        axes[2, col].plot(t, values["G_w"], lw=1, label="G_w")
        axes[2, col].set_ylabel("adaptive functions")
        axes[2, col].set_xlabel("t [s]")
        axes[2, col].legend(fontsize=8)
        for jp in result.trajectory.jumps:
            if jp.label not in ADAPT_LABELS:
                for ax in axes[:, col]:
                    ax.axvline(jp.t, color="0.8", lw=0.6, zorder=0)
    fig.suptitle(f"Fig. 5: v and w without (left) and with (right) the adaptive function; "
                 f"10 obstacles, seed {seed}; grey lines: switches")
    save_figure(fig, out / "nav_fig5_controls.png", dpi=100)


def search_fig6(max_seed: int = 400, n_obstacles: int = 10) -> dict:
    """The first seed whose run collides without the safety mode and not with it."""
    for seed in tqdm(range(max_seed), desc="searching Fig. 6 scene"):
        scenario = random_scenario(n_obstacles, seed)
        off = run(scenario, safety=False)
        if not off.collided:
            continue
        on = run(scenario, safety=True)
        if not on.collided and on.reached:
            found = {"seed": seed, "n_obstacles": n_obstacles, "clearance_without_safety": off.min_clearance,
                     "clearance_with_safety": on.min_clearance, "scenario": scenario.to_dict(),
                     "how": "first random_scenario seed (from 0) colliding without the safety mode and "
                            "reaching the target without collision with it (models/navigation/figures.py)"}
            FIG6.write_text(json.dumps(found, indent=2) + "\n")
            return found
    raise RuntimeError("no Fig. 6 scene found")


def search_collision() -> dict:
    """Hypothesis search for a scene where the robot collides WITH the safety mode on,
    shrunk to a minimal one (derandomized, so the same scene every time)."""
    from hypothesis import HealthCheck, find, settings

    from models.navigation.strategies import scenes_near_the_line

    import time

    import hypothesis

    tried = {"n": 0}

    def collides(scene) -> bool:
        tried["n"] += 1
        return run(scene, t_final=150.0).collided

    start = time.perf_counter()
    found = find(scenes_near_the_line(), collides,
                 settings=settings(max_examples=2000, deadline=None, database=None, derandomize=True,
                                   suppress_health_check=list(HealthCheck)))
    seconds = time.perf_counter() - start
    result = run(found)
    record = {"scenario": found.to_dict(), "min_clearance": result.min_clearance,
              "how": "hypothesis.find over models.navigation.strategies.scenes_near_the_line(), derandomized, "
                     "no database, property: the run (paper rules) with the safety mode on collides; shrunk by "
                     "Hypothesis (python -m models.navigation.figures --search-collision)",
              "hypothesis": hypothesis.__version__, "examples": tried["n"], "seconds": round(seconds, 1)}
    COLLISION.write_text(json.dumps(record, indent=2) + "\n")
    return record


def collision_figure(out: Path) -> None:
    record = json.loads(COLLISION.read_text())
    scenario = Scenario.from_dict(record["scenario"])
    result = run(scenario)
    fig, ax = plt.subplots(figsize=(9.5, 6.5))  # room for the legend beside the axes
    draw_run(ax, scenario, result, planned=False)
    t, clear = clearance(scenario, result.trajectory)
    where = result.trajectory.at(t[int(np.argmin(clear))])
    ax.add_patch(plt.Circle((where["x"], where["y"]), scenario.params.R_R, fill=False, color="r", lw=1.5, zorder=6))
    ax.set_xlim(where["x"] - 3, where["x"] + 3)
    ax.set_ylim(where["y"] - 3, where["y"] + 3)
    ax.set_title(f"shrunk by Hypothesis: a collision with the safety mode on\n(clearance "
                 f"{result.min_clearance:.3f} m; red: the robot at its closest approach)", fontsize=9)
    save_figure(fig, out / "nav_collision_shrunk.png", dpi=100)


def fig6_and_7(out: Path) -> dict:
    found = json.loads(FIG6.read_text())
    scenario = Scenario.from_dict(found["scenario"])
    fig, axes = plt.subplots(1, 2, figsize=(15, 7))
    results = {}
    for ax, safety in zip(axes, (False, True)):
        result = run(scenario, safety=safety)
        results[safety] = result
        draw_run(ax, scenario, result, planned=False, legend=safety)  # one legend, beside the right panel
        ax.set_title(("with" if safety else "without") + " safety mode: " + ax.get_title(), fontsize=9)
        t, clear = clearance(scenario, result.trajectory)
        where = result.trajectory.at(t[int(np.argmin(clear))])
        ax.add_patch(plt.Circle((where["x"], where["y"]), scenario.params.R_R, fill=False, color="r", lw=1.5,
                                zorder=6, label="robot at its closest approach"))
        if safety:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
        if not safety:
            window = (where["x"] - 2.5, where["x"] + 2.5, where["y"] - 2.5, where["y"] + 2.5)
    for ax in axes:
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
    fig.suptitle(f"Fig. 6: seed {found['seed']}, without and with the safety mode\n(zoom on the closest approach; "
                 "grey: bodies, dotted: influence ellipses)")
    save_figure(fig, out / "nav_fig6_safety.png", dpi=100)

    result = results[True]
    t, values = resampled_outputs(scenario, result, True, True, ["G_v", "G_w", "T", "V"])
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    axes[0].plot(t, values["G_v"], label="G_v")
    axes[0].plot(t, values["G_w"], label="G_w")
    axes[0].set_ylabel("adaptive functions")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, values["T"], color="C2")
    axes[1].set_ylabel("T(d) [s]")
    axes[2].plot(t, values["V"], color="C3")
    axes[2].set_ylabel("V = θ_e²/2")
    axes[2].set_xlabel("t [s]")
    for jp in result.trajectory.jumps:
        if jp.label not in ADAPT_LABELS:
            for ax in axes:
                ax.axvline(jp.t, color="0.8", lw=0.6, zorder=0)
    fig.suptitle("Fig. 7: adaptive functions with the safety mode, T(d), and the Lyapunov function")
    save_figure(fig, out / "nav_fig7_adaptive.png", dpi=100)
    return found


def study_histograms(out: Path, rows_csv: Path = STUDY, name: str = "nav_study_histograms.png",
                     labels: tuple[str, str] = ("with AF", "without AF")) -> bool:
    """The study's histograms, from its saved per-run rows (the study itself takes minutes:
    ``hybrid campaign``); False when no study has been saved."""
    import csv

    from .campaign import study_figures

    if not rows_csv.exists():
        return False
    rows = []
    with open(rows_csv) as handle:
        for row in csv.DictReader(handle):
            for key in ("reached", "collided", "adaptive", "safety", "variant", "planned"):
                if key in row:
                    row[key] = row[key] == "True"
            for key in ("run", "seed", "switches"):
                row[key] = int(row[key])
            for key in ("I_v", "I_w", "time_to_target", "min_clearance"):
                row[key] = float(row[key])
            rows.append(row)
    study_figures(rows, out / name, labels)
    return True


def make_all(out: Path, search_fig6: bool = False, search_collision_again: bool = False) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    import hybrid

    from models.navigation import build

    if search_fig6 or not FIG6.exists():
        search_fig6()
    hybrid.draw(build(random_scenario(10, 0)), str(out / "nav_graph.png"))
    steps = ["fig4", "fig5", "fig6 and fig7", "shrunk collision", "study histograms"]
    seeds = {}
    for step in tqdm(steps, desc="navigation figures"):
        if step == "fig4":
            seeds = fig4(out)
        elif step == "fig5":
            fig5(out, seeds[10])
        elif step == "fig6 and fig7":
            seeds["fig6"] = fig6_and_7(out)["seed"]
        elif step == "shrunk collision":
            if search_collision_again or not COLLISION.exists():
                search_collision()
            collision_figure(out)
        else:
            if not study_histograms(out):
                print(f"no saved study at {STUDY}: run `hybrid campaign --out results/study_safe` for its histograms")
            if not study_histograms(out, PLANNED, "nav_planned_histograms.png", ("planned", "reactive")):
                print(f"no saved study at {PLANNED}: run `hybrid campaign --compare planned --rules paper --out "
                      "results/study_planned` for its histograms")
    return seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(DOCS_FIGURES))
    parser.add_argument("--search-fig6", action="store_true", help="search the Fig. 6 scene again")
    parser.add_argument("--search-collision", action="store_true",
                        help="search (Hypothesis) and shrink a collision with the safety mode on again")
    args = parser.parse_args()
    print("seeds:", make_all(Path(args.out), args.search_fig6, args.search_collision))


if __name__ == "__main__":
    main()
