"""The collision analyses of docs/navigation.md and docs/navigation_beyond.md: which obstacle is
hit, whether it is the one avoided, whether it moves towards the robot, and the narrowest gap
between two bodies of each environment.

    python docs/scripts/collisions.py results/study_safety [--moving 0.3] [--kp 5 10]
"""

import argparse
import collections
import csv

import numpy as np

from models.navigation import random_scenario, run
from models.navigation.geometry import obstacle_distance
from models.navigation.plots import ellipse_xy


def narrowest_gap(scenario) -> float:
    best = np.inf
    for a, o in enumerate(scenario.obstacles):
        xs, ys = ellipse_xy(o.h, o.k, o.A, o.B, o.omega, n=360)
        for b, q in enumerate(scenario.obstacles):
            if a != b:
                best = min(best, float(obstacle_distance(q, xs, ys).min()))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("study")
    parser.add_argument("--moving", type=float, default=0.0)
    parser.add_argument("--kp", type=float, nargs="*", default=[],
                        help="re-run the first 20 colliding environments with these K_p values")
    args = parser.parse_args()
    rows = [r for r in csv.DictReader(open(f"{args.study}/runs.csv")) if r["adaptive"] == "True"]
    kinds, gaps_hit, gaps_ok = collections.Counter(), [], []
    for r in rows:
        scenario = random_scenario(10, int(r["seed"]), moving=args.moving)
        if r["collided"] != "True":
            if len(gaps_ok) < 300:
                gaps_ok.append(narrowest_gap(scenario))
            continue
        gaps_hit.append(narrowest_gap(scenario))
        result = run(scenario)
        t, _, modes, x = result.trajectory.resample(0.02)
        names = result.trajectory.state_names
        X, Y, I = x[:, names.index("x")], x[:, names.index("y")], x[:, names.index("i")]
        d = np.array([obstacle_distance(o, X, Y, t) for o in scenario.obstacles]) - scenario.params.R_R
        hit, when = np.unravel_index(np.argmin(d), d.shape)
        o = scenario.obstacles[hit]
        avoided = int(I[when]) if modes[when] != "attraction" else None
        kind = "the avoided one" if avoided == hit else "not the avoided one"
        if o.vx or o.vy:
            h, k = o.centre(t[when])
            closing = (o.vx * (X[when] - h) + o.vy * (Y[when] - k)) > 0
            kind = f"moving, {'closing on the robot' if closing else 'receding'}, {kind}"
        else:
            kind = f"static, {kind}"
        kinds[kind] += 1
    print(f"{sum(kinds.values())} collisions:", dict(kinds))
    colliding = [int(r["seed"]) for r in rows if r["collided"] == "True"][:20]
    for kp in args.kp:
        still = sum(run(random_scenario(10, seed, moving=args.moving).with_params(K_p=kp)).collided for seed in colliding)
        print(f"K_p = {kp:g}: {still} of the first {len(colliding)} colliding environments still collide")
    print(f"narrowest gap < robot diameter: {np.mean(np.array(gaps_hit) < 0.6):.0%} of colliding environments "
          f"(median {np.median(gaps_hit):.2f} m), {np.mean(np.array(gaps_ok) < 0.6):.0%} of the first "
          f"{len(gaps_ok)} others (median {np.median(gaps_ok):.2f} m)")


if __name__ == "__main__":
    main()
