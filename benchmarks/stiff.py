"""Implicit methods with the exact (CasADi) Jacobian against scipy's finite differences.

A stiff hybrid model: a rod of n cells conducting heat (a method-of-lines chain, stiffness
ratio ~ n^2), heated at its left end by a heater that a hysteresis thermostat on the
right-end temperature switches on and off.  Both variants run side by side in one process
with the same method and tolerances; prints median times, their ratio, the solver's flow and
Jacobian evaluations (``traj.stats``) and the largest difference of the switching times.

    python benchmarks/stiff.py [--cells 10 40] [--methods Radau BDF LSODA] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from timing import timed
from tqdm import tqdm

import hybrid


def heated_rod(cells: int) -> hybrid.Automaton:
    names = [f"T{k}" for k in range(cells)]

    def flows(heating: bool) -> dict[str, str]:
        out = {}
        for k, name in enumerate(names):
            left = names[k - 1] if k else ("T_heat" if heating else names[0])
            right = names[k + 1] if k + 1 < cells else names[k]
            out[name] = f"kappa*({left} - 2*{name} + {right}) - loss*({name} - T_amb)"
        return out

    return hybrid.Automaton(
        name=f"rod{cells}", states=names,
        params={"kappa": float(cells * cells), "loss": 0.05, "T_heat": 100.0, "T_amb": 20.0,
                "low": 30.0, "high": 32.0},
        modes=[hybrid.Mode("heating", flows(True)), hybrid.Mode("idle", flows(False))],
        transitions=[hybrid.Transition("heating", "idle", f"{names[-1]} >= high", label="off"),
                     hybrid.Transition("idle", "heating", f"{names[-1]} <= low", label="on")],
        initial={"mode": "heating", "state": {name: 20.0 for name in names}})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cells", type=int, nargs="+", default=[10, 40])
    parser.add_argument("--methods", nargs="+", default=["Radau", "BDF", "LSODA"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--t-final", type=float, default=200.0)
    args = parser.parse_args()
    options = {"rtol": 1e-6, "atol": 1e-8}
    header = (f"{'cells':>5} {'method':>6} {'exact s':>9} {'fin.diff s':>11} {'ratio':>6} {'nfev exact':>11} "
              f"{'nfev f.d.':>10} {'njev':>5} {'switches':>9} {'max |dt| of switches':>21}")
    print(header)
    print("-" * len(header))
    for cells in args.cells:
        model = heated_rod(cells)
        for method in args.methods:
            def run(jacobian):
                return hybrid.simulate(model, args.t_final, method=method, jacobian=jacobian, **options)
            exact, approx = run("exact"), run("finite-difference")  # warm-up, and the switch times
            times = {"exact": [], "finite-difference": []}
            ratios = []
            for _ in tqdm(range(args.repeats), desc=f"{cells} cells, {method}", leave=False):
                t_exact, _ = timed(lambda: run("exact"))
                t_approx, _ = timed(lambda: run("finite-difference"))
                times["exact"].append(t_exact)
                times["finite-difference"].append(t_approx)
                ratios.append(t_exact / t_approx)
            a, b = [jp.t for jp in exact.jumps], [jp.t for jp in approx.jumps]
            gap = np.max(np.abs(np.subtract(a, b))) if len(a) == len(b) and a else float("nan")
            count = f"{len(a)}" if len(a) == len(b) else f"{len(a)}/{len(b)}"
            print(f"{cells:5d} {method:>6} {statistics.median(times['exact']):9.3f} "
                  f"{statistics.median(times['finite-difference']):11.3f} {statistics.median(ratios):6.2f} "
                  f"{exact.nfev:11d} {approx.nfev:10d} {exact.njev:5d} {count:>9} {gap:21.2e}")


if __name__ == "__main__":
    main()
