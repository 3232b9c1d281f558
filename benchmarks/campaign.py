"""Campaign throughput: environments per second with 1 and 2 local worker processes and on a
2-worker Dask LocalCluster, side by side (docs/performance.md).

    python benchmarks/campaign.py [--runs 40] [--repeats 3] [--backends vm compiled] [--study 1000]
                                  [--out results/campaign.json]

Each configuration runs the same environments (10 obstacles, seeds 0..runs-1, with and without
the adaptive function), on each backend (``vm``: scipy's LSODA on CasADi's virtual machine, as
the shipped studies; ``compiled``: hybrid.stepper); the compiled functions are warmed up in
every worker first.  ``--study N`` also times the whole study (N environments, 2 workers) twice
per backend, alternated (vm, compiled, vm, compiled), without progress bars inside the timing:
the medians, and the median ratio of the two pairs.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from models.navigation.campaign import campaign
from timing import timed
from tqdm import tqdm




def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--backends", nargs="+", default=["vm", "compiled"], choices=["vm", "compiled"])
    parser.add_argument("--study", type=int, default=0, metavar="N",
                        help="also time the whole study of N environments on 2 workers, once per backend")
    parser.add_argument("--out", default=None, help="write the figures to this JSON file")
    args = parser.parse_args()
    from dask.distributed import Client, LocalCluster

    rows, study = [], {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        for backend in args.backends:
            # warm every worker: the compiled functions (and, compiled, the library) of the structure
            campaign(4, 10, seed=10_000, scheduler=client, progress=False, backend=backend)
            campaign(2, 10, seed=10_000, workers=2, progress=False, backend=backend)
            results: dict[str, list[float]] = {"1 worker": [], "2 workers": [], "LocalCluster, 2 workers": []}
            for _ in range(args.repeats):
                results["1 worker"].append(timed(lambda: campaign(args.runs, 10, seed=0, workers=1, progress=False,
                                                                  backend=backend))[0])
                results["2 workers"].append(timed(lambda: campaign(args.runs, 10, seed=0, workers=2, progress=False,
                                                                   backend=backend))[0])
                results["LocalCluster, 2 workers"].append(
                    timed(lambda: campaign(args.runs, 10, seed=0, scheduler=client, progress=False,
                                           backend=backend))[0])
            base = statistics.median(results["1 worker"])
            for name, times in results.items():
                t = statistics.median(times)
                cores = 1 if name == "1 worker" else 2
                rows.append({"backend": backend, "configuration": name, "seconds": t,
                             "runs_per_s": 2 * args.runs / t, "runs_per_s_per_core": 2 * args.runs / t / cores,
                             "speedup": base / t})
        if args.study:
            # the whole study once per backend, alternated, twice: the machine's speed drifts over
            # the minutes a study takes, and the ratio of each pair is what the backends change
            for backend in tqdm(2 * list(args.backends), desc=f"the study, {args.study} environments"):
                study.setdefault(backend, []).append(
                    timed(lambda: campaign(args.study, 10, seed=0, workers=2, progress=False, backend=backend))[0])
    print(f"{args.runs} environments (2 runs each), 10 obstacles, medians of {args.repeats}")
    print(f"{'backend':9} {'configuration':26} {'seconds':>8} {'runs/s':>8} {'per core':>9} {'speed-up':>9}")
    for r in rows:
        print(f"{r['backend']:9} {r['configuration']:26} {r['seconds']:8.2f} {r['runs_per_s']:8.2f} "
              f"{r['runs_per_s_per_core']:9.2f} {r['speedup']:9.2f}")
    for backend, seconds in study.items():
        print(f"the study, {args.study} environments on 2 workers, {backend}: "
              f"{', '.join(f'{s:.1f}' for s in seconds)} s")
    ratio = (statistics.median(a / b for a, b in zip(study["vm"], study["compiled"]))
             if {"vm", "compiled"} <= set(study) else None)
    if args.out:
        Path(args.out).write_text(json.dumps({"runs": args.runs, "repeats": args.repeats, "rows": rows,
                                              "study_environments": args.study,
                                              "study_seconds": {b: statistics.median(v) for b, v in study.items()},
                                              "study_runs": study, "study_speedup": ratio}, indent=1) + "\n")


if __name__ == "__main__":
    main()
