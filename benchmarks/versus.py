"""This tree against another commit, side by side in one run.

Two versions of the package cannot share one process, so each measurement is a
short child process on one tree or the other (a git worktree of ``--baseline``
in a temporary folder), alternated round by round so that the machine's load
falls on both alike.  Each child times its own work after a warm-up (the CasADi
build is not timed) and prints one number; the script prints, per workload,
the median time of each version and the median of the per-round ratios
(this tree / baseline).

    python benchmarks/versus.py --baseline 5bde436 [--rounds 7]

Workloads: ten 10-obstacle navigation runs (seeds 0-9, the shipped default
architecture), and the core problems of benchmarks/core.py (ball, thermostat)
under every method.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]

CHILD = {
    "navigation 10 obstacles x 10 seeds": """
from models.navigation import random_scenario, run
scenes = [random_scenario(10, seed) for seed in range(10)]
run(scenes[0])
import time
start = time.perf_counter()
for sc in scenes:
    run(sc)
print(time.perf_counter() - start)
""",
}
for method in ("LSODA", "RK45", "DOP853", "Radau", "BDF", "RK23"):
    CHILD[f"ball + thermostat, {method}"] = f"""
import hybrid, time
from models import bouncing_ball, thermostat
ball, thermo = bouncing_ball.build(e=0.8, height=1.0), thermostat.build()
hybrid.simulate(ball, 3.0, method="{method}"); hybrid.simulate(thermo, 50.0, method="{method}")
start = time.perf_counter()
for _ in range(5):
    hybrid.simulate(ball, 3.9, method="{method}", rtol=1e-9, atol=1e-11)
    hybrid.simulate(thermo, 200.0, method="{method}", rtol=1e-9, atol=1e-11)
print(time.perf_counter() - start)
"""


def measure(tree: Path, code: str) -> float:
    """Seconds the child reports, or NaN when it fails (the baseline may crash where this
    tree was fixed: Radau and BDF on one-state models before 5bde436's successor)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONWARNINGS": "ignore"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        return float("nan")
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", required=True, help="a commit, e.g. 5bde436")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--only", default="", help="run only workloads whose name contains this")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        base = Path(scratch) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.baseline], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            print(f"{'workload':40} {'this tree s':>12} {'baseline s':>12} {'ratio':>7}")
            for name, code in CHILD.items():
                if args.only not in name:
                    continue
                rows = []
                for _ in tqdm(range(args.rounds), desc=name, leave=False):
                    rows.append((measure(ROOT, code), measure(base, code)))
                ours = statistics.median(r[0] for r in rows)
                if any(r[1] != r[1] for r in rows):  # NaN: the baseline failed
                    print(f"{name:40} {ours:12.3f} {'fails':>12} {'-':>7}", flush=True)
                    continue
                theirs = statistics.median(r[1] for r in rows)
                ratio = statistics.median(r[0] / r[1] for r in rows)
                print(f"{name:40} {ours:12.3f} {theirs:12.3f} {ratio:7.3f}", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True)


if __name__ == "__main__":
    main()
