"""The compiled path (``backend="compiled"``, hybrid.stepper) against hand-written ``solve_ivp``
loops and against the scipy path, side by side in one process (docs/performance.md, "The
compiled stepper"; issue 16's targets).

    python benchmarks/compiled.py [--repeats 9] [--out results/compiled.json]

* ball (40 bounces) and thermostat (1000 s), rtol 1e-9, atol 1e-12: the hand loops of
  benchmarks/core.py with LSODA and with RK45 (the compiled stepper's method), and the compiled
  path; per repeat each runs once, alternated; the speed-up is the median of the per-repeat
  ratios hand / compiled; the errors are the largest event-time errors against the closed forms
  (equal accuracy: RK45 by hand and compiled take the same steps).  Hand LSODA is less accurate
  at these tolerances, so it is also timed at equal accuracy ("LSODA_equal"): at the loosest
  rtol of LADDER (1, 1/2, 1/5 of each decade from 1e-9 to 1e-14; atol scaled with it) whose error
  is at most the compiled path's, so at least as accurate.
* navigation, 10 obstacles, 200 s (five scenes, seeds 1-5): the scipy path as shipped (LSODA on
  CasADi's virtual machine), LSODA on compiled functions (``backend="c"``) and the compiled path;
  each timed max(3, repeats // 3) times, alternated; the speed-up is the median over those
  repeats of (sum over scenes, scipy path) / (sum, compiled);
  and the largest difference of jump times from scipy's RK45 (the same method) on these scenes.

CPU seconds (``time.process_time``), medians; the first call of each (building and compiling) is
made before the timing.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from core import event_error, jump_times, small_problems
from timing import cpu_timed as cpu
from tqdm import tqdm

import hybrid

RTOL, ATOL = 1e-9, 1e-12


#: The tolerances tried for hand LSODA at equal accuracy (atol scaled with rtol, as RTOL and ATOL):
#: 1, 1/2 and 1/5 of each decade, so the one taken is at most 2.5 times tighter than needed (a
#: ladder of whole decades timed LSODA up to 10 times more accurate than the compiled path).
LADDER = (1e-9, 5e-10, 2e-10, 1e-10, 5e-11, 2e-11, 1e-11, 5e-12, 2e-12, 1e-12, 5e-13, 2e-13, 1e-13, 5e-14, 2e-14, 1e-14)


def equal_accuracy(hand, exact, target: float) -> float | None:
    """The loosest rtol of LADDER at which ``hand(rtol, atol)`` is as accurate as ``target`` (the
    compiled path's error), or None."""
    for rtol in LADDER:
        if event_error("hand LSODA", hand(rtol, ATOL * rtol / RTOL), exact) <= target:
            return rtol
    return None


def small_models(repeats: int) -> list[dict]:
    cases = small_problems(backend="compiled", rtol=RTOL, atol=ATOL)
    rows = []
    for name, (compiled_run, hand_loop, exact) in cases.items():
        first = compiled_run()
        target = event_error(name, jump_times(first), exact)
        # hand LSODA at the tolerances of the compiled path is less accurate: it is also timed at the
        # loosest tolerance of LADDER that is as accurate (a work-precision comparison)
        equal = equal_accuracy(lambda rtol, atol: hand_loop("LSODA", rtol, atol), exact, target)
        hands = {m: (lambda m=m, loop=hand_loop: loop(m, RTOL, ATOL)) for m in ("LSODA", "RK45")}
        if equal is None:
            raise SystemExit(f"{name}: hand LSODA is not as accurate as the compiled path at any rtol of LADDER")
        hands["LSODA_equal"] = lambda loop=hand_loop, rtol=equal: loop("LSODA", rtol, ATOL * rtol / RTOL)
        seconds = {"compiled": [], **{m: [] for m in hands}}
        ratios = {m: [] for m in hands}
        results = {}
        for _ in tqdm(range(repeats), desc=name, leave=False):
            t_compiled, results["compiled"] = cpu(compiled_run)
            seconds["compiled"].append(t_compiled)
            for m, hand in hands.items():
                t_hand, results[m] = cpu(hand)
                seconds[m].append(t_hand)
                ratios[m].append(t_hand / t_compiled)
        row = {"problem": name, "events": len(exact), "steps": first.stats["steps"], "hand_LSODA_equal_rtol": equal,
               "compiled_seconds": statistics.median(seconds["compiled"]),
               "compiled_error": event_error(name, jump_times(results["compiled"]), exact)}
        for m in hands:
            row[f"hand_{m}_seconds"] = statistics.median(seconds[m])
            row[f"hand_{m}_error"] = event_error(f"{name}, hand {m}", results[m], exact)
            row[f"speedup_vs_hand_{m}"] = statistics.median(ratios[m])
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def navigation(repeats: int) -> dict:
    from models.navigation import model as nav, scenario as scenarios

    models = [nav.build(scenarios.random_scenario(10, seed)) for seed in range(1, 6)]
    configurations = {"scipy path": {}, "compiled functions": {"backend": "c"}, "compiled": {"backend": "compiled"}}
    for options in configurations.values():
        for model in models:
            hybrid.simulate(model, 200.0, max_jumps=10**6, **options)
    totals = {name: [] for name in configurations}
    for _ in tqdm(range(repeats), desc="navigation", leave=False):
        for name, options in configurations.items():
            totals[name].append(sum(cpu(lambda m=m: hybrid.simulate(m, 200.0, max_jumps=10**6, **options))[0]
                                    for m in models))
    runs = {name: [hybrid.simulate(m, 200.0, max_jumps=10**6, **options) for m in models]
            for name, options in {"scipy path": {}, "compiled": {"backend": "compiled"},
                                  "scipy RK45": {"method": "RK45"}}.items()}
    jumps = {name: [len(traj.jumps) for traj in trajs] for name, trajs in runs.items()}
    # the same jumps (labels) as scipy's RK45, and how far apart in time
    same = all([jp.label for jp in a.jumps] == [jp.label for jp in b.jumps]
               for a, b in zip(runs["compiled"], runs["scipy RK45"]))
    apart = max(max((abs(x.t - y.t) for x, y in zip(a.jumps, b.jumps)), default=0.0)
                for a, b in zip(runs["compiled"], runs["scipy RK45"]))
    row = {"problem": "navigation, 10 obstacles, 5 scenes", "repeats": repeats, "jumps": jumps["compiled"],
           "scipy_jumps": jumps["scipy path"], "same_jumps_as_rk45": same, "jump_time_difference_vs_rk45": apart,
           **{f"{name.replace(' ', '_')}_seconds": statistics.median(v) for name, v in totals.items()},
           "speedup_vs_scipy_path": statistics.median(a / b for a, b in zip(totals["scipy path"], totals["compiled"])),
           "speedup_vs_compiled_functions": statistics.median(a / b for a, b in zip(totals["compiled functions"],
                                                                                 totals["compiled"]))}
    print(json.dumps(row), flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    result = {"repeats": args.repeats, "rtol": RTOL, "atol": ATOL, "rows": small_models(args.repeats),
              "navigation": navigation(max(3, args.repeats // 3))}
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
