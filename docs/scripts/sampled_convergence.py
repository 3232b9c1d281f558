"""The sampled-data convergence table of docs/navigation_beyond.md.

    python docs/scripts/sampled_convergence.py
"""

import statistics

import numpy as np

from models.navigation import random_scenario, run

rows = {dt: [] for dt in (0.1, 0.05, 0.01)}
for seed in range(10):
    scenario = random_scenario(10, seed)
    continuous = run(scenario)
    if continuous.outcome != "reached":
        continue
    tc, _, _, xc = continuous.trajectory.resample(0.05)
    for dt in rows:
        sampled = run(scenario, sample_time=dt)
        if sampled.outcome != "reached":
            continue
        ts, _, _, xs = sampled.trajectory.resample(0.05)
        grid = tc[tc <= min(tc[-1], ts[-1])]
        gap = np.max(np.hypot(np.interp(grid, tc, xc[:, 0]) - np.interp(grid, ts, xs[:, 0]),
                              np.interp(grid, tc, xc[:, 1]) - np.interp(grid, ts, xs[:, 1])))
        rows[dt].append((abs(sampled.time_to_target - continuous.time_to_target), gap,
                         abs(sampled.I_v - continuous.I_v) / continuous.I_v,
                         abs(sampled.I_w - continuous.I_w) / continuous.I_w, sampled.switches == continuous.switches))
print(f"{'dt':>6} {'n':>3} {'|dT| s':>9} {'path gap m':>11} {'I_v rel':>8} {'I_w rel':>8} {'same switches':>14}")
for dt, values in rows.items():
    med = [statistics.median(v[i] for v in values) for i in range(4)]
    print(f"{dt:6.2f} {len(values):3d} {med[0]:9.4f} {med[1]:11.4f} {100 * med[2]:7.1f}% {100 * med[3]:7.1f}% "
          f"{sum(v[4] for v in values):14d}")
