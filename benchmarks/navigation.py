"""Navigation benchmarks (docs/navigation.md, "Performance").

    python benchmarks/navigation.py                # one 10-obstacle run, and 1 / 10 / 100 obstacles
    python benchmarks/navigation.py --study        # also the whole study: 2 x 1000 runs on all cores
    python benchmarks/navigation.py --jacobian     # also exact against finite-difference Jacobian
    python benchmarks/navigation.py --rules        # only the safe rules against the paper's, side by side

Medians over seeds; the machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import statistics

from timing import timed
from tqdm import tqdm

from models.navigation import random_scenario, run
from models.navigation.campaign import campaign, format_table, summarize


def scene(n: int, seed: int):
    """A random scene; 100 obstacles need a wider box to fit between start and target."""
    return random_scenario(n, seed, box=(3.0, 17.0) if n <= 10 else (2.0, 18.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=21)
    parser.add_argument("--study", action="store_true")
    parser.add_argument("--jacobian", action="store_true",
                        help="also time the exact and the finite-difference Jacobian side by side")
    parser.add_argument("--rules", action="store_true",
                        help="only time the safe rules against the paper's, side by side (issue 12: <= 1.10)")
    args = parser.parse_args()
    if args.rules:
        rules_ratio(args.seeds)
        return

    print("one run, 10 obstacles, adaptive function and safety mode on (LSODA, rtol 1e-7)")
    warm, _ = timed(lambda: run(random_scenario(10, 10_000)))  # builds the CasADi functions once
    print(f"  first call (parses and compiles the 10-obstacle automaton, then runs): {warm:.2f} s")
    # Scenes are drawn before the clock starts: placing 100 obstacles by rejection takes ~0.6 s.
    scenes = [random_scenario(10, seed) for seed in range(args.seeds)]
    times = [timed(lambda sc=sc: run(sc))[0] for sc in tqdm(scenes, desc="10 obstacles", leave=False)]
    times.sort()
    print(f"  median {1e3 * statistics.median(times):.1f} ms over {len(times)} seeds "
          f"(min {1e3 * times[0]:.1f}, max {1e3 * times[-1]:.1f})\n")

    print(f"{'obstacles':>9} {'first call s':>13} {'median run s':>13} {'median samples':>15} {'ms per 100 samples':>19}")
    for n in (1, 10, 100):
        first, _ = timed(lambda: run(scene(n, 10_000)))
        rows = []
        for sc in tqdm([scene(n, seed) for seed in range(5)], desc=f"{n} obstacles", leave=False):
            elapsed, result = timed(lambda sc=sc: run(sc))
            rows.append((elapsed, len(result.trajectory.t)))
        elapsed = statistics.median(r[0] for r in rows)
        samples = statistics.median(r[1] for r in rows)
        per = statistics.median(1e5 * r[0] / r[1] for r in rows)
        print(f"{n:9d} {first:13.2f} {elapsed:13.3f} {samples:15.0f} {per:19.2f}")

    if args.jacobian:
        print("\nexact against finite-difference Jacobian (LSODA), side by side, medians over seeds")
        for n, seeds in ((10, args.seeds), (100, 5)):
            rows = []
            for seed in tqdm(range(seeds), desc=f"{n} obstacles, Jacobians", leave=False):
                scenario = scene(n, seed)
                rows.append((timed(lambda sc=scenario: run(sc, jacobian="exact"))[0],
                             timed(lambda sc=scenario: run(sc, jacobian="finite-difference"))[0]))
            exact, approx = statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows)
            print(f"  {n:3d} obstacles: exact {1e3 * exact:.1f} ms, finite differences {1e3 * approx:.1f} ms, "
                  f"ratio {statistics.median(r[0] / r[1] for r in rows):.3f}")

    if args.study:
        print("\nthe study: 1000 environments x (with, without AF), safety on, all cores")
        elapsed, rows = timed(lambda: campaign(1000, 10, seed=0))
        print(f"  {elapsed:.1f} s end to end")
        print(format_table(summarize(rows)))


def rules_ratio(seeds: int) -> None:
    """Per-run cost of the safe rules against the paper's: each seed run under both, in
    alternating order, in this process; the median of the per-seed ratios and the ratio of
    the medians.  The paths differ (that is the point), so the time per solver sample is
    reported as well."""
    from models.navigation.scenario import rules_params

    for rules in ("safe", "paper"):  # build (and cache) both automata before timing
        run(random_scenario(10, 10_000, params=rules_params(rules)))
    rows = []
    for seed in tqdm(range(seeds), desc="safe against paper", leave=False):
        order = ("safe", "paper") if seed % 2 == 0 else ("paper", "safe")
        timing = {}
        for rules in order:
            elapsed, result = timed(lambda r=rules: run(random_scenario(10, seed, params=rules_params(r))))
            timing[rules] = (elapsed, len(result.trajectory.t))
        rows.append(timing)
    ratio = statistics.median(r["safe"][0] / r["paper"][0] for r in rows)
    medians = {k: statistics.median(r[k][0] for r in rows) for k in ("safe", "paper")}
    per_sample = statistics.median((r["safe"][0] / r["safe"][1]) / (r["paper"][0] / r["paper"][1]) for r in rows)
    print(f"safe against paper rules, 10 obstacles, {seeds} seeds: median per-seed ratio {ratio:.3f}, "
          f"ratio of medians {medians['safe'] / medians['paper']:.3f} ({1e3 * medians['safe']:.1f} against "
          f"{1e3 * medians['paper']:.1f} ms), per solver sample {per_sample:.3f}")


if __name__ == "__main__":
    main()
