"""The safety figures docs/navigation.md quotes, computed from the studies in results/ (issue 12).

    python docs/scripts/safety_study.py [--out results/safety_summary.json]

For each study folder (results/study_safe: the safe rules; results/study_safety: the paper's,
both with the safety mode on) and each arm (with / without the adaptive function): runs,
collisions, success (reached without collision), timeouts, stuck, the environments where a
collision-free path exists (``planner.collision_free_path_exists``: the visibility graph of the
bodies grown by the robot's radius) and the success rate among them; and which seeds collide in
one arm only.  tests/test_docs.py checks the docs against the file and the file against runs.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parent.parent.parent
STUDIES = {"safe": "study_safe", "paper": "study_safety"}


def read_runs(folder: Path) -> list[dict]:
    with open(folder / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


def arm_figures(rows: list[dict], feasible: dict[int, bool]) -> dict:
    seeds = [int(r["seed"]) for r in rows]
    success = [r["reached"] == "True" and r["collided"] == "False" for r in rows]
    ok = [s for s, good in zip(seeds, success) if good and feasible[s]]
    n_feasible = sum(feasible[s] for s in seeds)
    return {"runs": len(rows), "collisions": sum(r["collided"] == "True" for r in rows),
            "success": sum(success), "success_rate": sum(success) / len(rows),
            "timeouts": sum(r["outcome"] == "timeout" for r in rows),
            "stuck": sum(r["outcome"] == "stuck" for r in rows),
            "feasible": n_feasible, "success_among_feasible": len(ok) / n_feasible if n_feasible else None,
            "colliding_seeds": sorted(s for s, r in zip(seeds, rows) if r["collided"] == "True")}


def summary(root: Path = ROOT, feasible: dict[int, bool] | None = None) -> dict:
    from models.navigation import random_scenario
    from models.navigation.planner import collision_free_path_exists

    out = {}
    for rules, name in STUDIES.items():
        rows = read_runs(root / "results" / name)
        seeds = sorted({int(r["seed"]) for r in rows})
        n_obstacles = int(rows[0]["n_obstacles"])
        if feasible is None:
            feasible = {s: collision_free_path_exists(random_scenario(n_obstacles, s))
                        for s in tqdm(seeds, desc="collision-free path?", leave=False)}
        arms = {side: arm_figures([r for r in rows if r["adaptive"] == flag], feasible)
                for side, flag in (("with_af", "True"), ("without_af", "False"))}
        a, b = set(arms["with_af"]["colliding_seeds"]), set(arms["without_af"]["colliding_seeds"])
        out[rules] = {**arms, "collide_in_both": len(a & b), "collide_only_with_af": sorted(a - b),
                      "collide_only_without_af": sorted(b - a)}
    out["feasible"] = {str(s): v for s, v in feasible.items()}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "results" / "safety_summary.json"))
    args = ap.parse_args()
    figures = summary()
    Path(args.out).write_text(json.dumps(figures, indent=1) + "\n")
    for rules in STUDIES:
        for arm in ("with_af", "without_af"):
            f = figures[rules][arm]
            print(f"{rules:5} {arm:10} collisions {f['collisions']:3d}  success {f['success_rate']:.3f}  "
                  f"feasible {f['feasible']}  success among feasible {f['success_among_feasible']:.3f}  "
                  f"timeouts {f['timeouts']}  stuck {f['stuck']}")
        print(f"{rules:5} collide in both arms {figures[rules]['collide_in_both']}, only with AF "
              f"{figures[rules]['collide_only_with_af']}, only without {figures[rules]['collide_only_without_af']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
