"""The trajectory statistics of docs/verification.md: inequality (17) along 20 runs, and V's jumps.

    python docs/scripts/inequality17.py
"""

import numpy as np

from models.navigation import random_scenario, run
from models.navigation.lyapunov import inequality17_along

results = [run(random_scenario(10, seed)) for seed in range(20)]
print(inequality17_along(results))
up = total = 0
largest = 0.0
for result in results:
    traj = result.trajectory
    theta = traj.output("theta_e")
    for jp in traj.jumps:
        if jp.label in ("adapt v", "adapt w") or jp.target == "target_reached":
            continue
        before = int(np.nonzero(traj.j == jp.j)[0][-1])
        after = int(np.nonzero(traj.j == jp.j + 1)[0][0])
        jump = 0.5 * theta[after] ** 2 - 0.5 * theta[before] ** 2
        total += 1
        if jump > 1e-9:
            up += 1
            largest = max(largest, jump)
print(f"V jumps up at {up} of {total} switches, by up to {largest:.3g}")
