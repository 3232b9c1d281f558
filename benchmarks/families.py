"""How the cost grows with the size of a transition family (docs/performance.md).

    python benchmarks/families.py [--sizes 10 100 300] [--repeats 5] [--switches 5]

With ``--switches k`` each run stops after the first k switches: the first call is then
mostly the build (the curve of docs/performance.md, "Scaling with the size of a family").
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from timing import timed

import hybrid


def family(n: int) -> hybrid.Automaton:
    thresholds = list(np.linspace(0.5, 50.0, n))
    return hybrid.Automaton(
        name=f"family{n}", states=["x", "y"], discrete=["k"], params={"c": thresholds, "w": [1.0] * n},
        modes=[hybrid.Mode("m", {"x": "w[k]", "y": "sin(x) * c[k]"})],
        transitions=[hybrid.Transition("m", "m", "x >= c[j] and k == j", {"k": "j + 1"}, label="pass",
                                       foreach={"j": "c"})],
        initial={"mode": "m", "state": {"x": 0.0, "y": 0.0, "k": 0}})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 300])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--switches", type=int, default=None, help="stop after this many switches (default: all n)")
    args = parser.parse_args()
    print(f"{'n':>5} {'first call s':>13} {'simulation s':>13} {'per jump ms':>12} {'jumps':>6}")
    for n in args.sizes:
        model = family(n)
        # the thresholds are evenly spaced from 0.5 to 50: stop just before switch k + 1
        t_final = 49.9 if args.switches is None or args.switches >= n else float(
            0.5 * (model.params["c"][args.switches - 1] + model.params["c"][args.switches]))
        first, _ = timed(lambda: hybrid.simulate(model, t_final))
        times = []
        for _ in range(args.repeats):
            elapsed, traj = timed(lambda: hybrid.simulate(model, t_final))
            times.append(elapsed)
        run = statistics.median(times)
        print(f"{n:5d} {first:13.2f} {run:13.3f} {1e3 * run / max(1, len(traj.jumps)):12.2f} {len(traj.jumps):6d}")


if __name__ == "__main__":
    main()
