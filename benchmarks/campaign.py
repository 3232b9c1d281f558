"""Campaign throughput: environments per second with 1 and 2 local worker processes and on a
2-worker Dask LocalCluster, side by side (docs/performance.md).

    python benchmarks/campaign.py [--runs 40] [--repeats 3]

Each configuration runs the same environments (10 obstacles, seeds 0..runs-1, with and without
the adaptive function); the compiled functions are warmed up in every worker first.
"""

from __future__ import annotations

import argparse
import statistics

from models.navigation.campaign import campaign
from timing import timed




def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    from dask.distributed import Client, LocalCluster

    results: dict[str, list[float]] = {"1 worker": [], "2 workers": [], "LocalCluster, 2 workers": []}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        campaign(4, 10, seed=10_000, scheduler=client, progress=False)  # warm the cluster's workers
        for _ in range(args.repeats):
            results["1 worker"].append(timed(lambda: campaign(args.runs, 10, seed=0, workers=1, progress=False))[0])
            results["2 workers"].append(timed(lambda: campaign(args.runs, 10, seed=0, workers=2, progress=False))[0])
            results["LocalCluster, 2 workers"].append(
                timed(lambda: campaign(args.runs, 10, seed=0, scheduler=client, progress=False))[0])
    base = statistics.median(results["1 worker"])
    print(f"{args.runs} environments (2 runs each), 10 obstacles, medians of {args.repeats}")
    print(f"{'configuration':26} {'seconds':>8} {'envs/s':>8} {'speed-up':>9}")
    for name, times in results.items():
        t = statistics.median(times)
        print(f"{name:26} {t:8.2f} {args.runs / t:8.2f} {base / t:9.2f}")


if __name__ == "__main__":
    main()
