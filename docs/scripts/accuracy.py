"""The closed-form accuracy figures of docs/semantics.md and docs/models.md: bouncing-ball impact
and Zeno times, thermostat switching times (rtol 1e-10, atol 1e-12).

    python docs/scripts/accuracy.py
"""

import numpy as np

import hybrid
from models import bouncing_ball, thermostat

OPTIONS = {"rtol": 1e-10, "atol": 1e-12}

ball = bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0))
exact = np.array(bouncing_ball.impact_times(ball, 35))
for method in ("LSODA", "RK45", "DOP853", "Radau"):
    traj = hybrid.simulate(ball, 100.0, method=method, **OPTIONS)
    times = np.array([jp.t for jp in traj.jumps[:35]])
    print(f"ball e = 0.8, {method:6}: largest error of the first 35 impact times {np.abs(times - exact).max():.1e}")
for e in (0.8, 0.9):
    ball = bouncing_ball.build(e=e, height=bouncing_ball.hybrid_height(1.0))
    for method in ("LSODA", "RK45"):
        traj = hybrid.simulate(ball, 100.0, method=method, **OPTIONS)
        print(f"ball e = {e}, {method:6}: {traj.termination}, Zeno time error "
              f"{abs(traj.zeno_time - bouncing_ball.zeno_time(ball)):.1e}")
model = thermostat.build()
traj = hybrid.simulate(model, 1000.0, **OPTIONS)
switches = np.array([jp.t for jp in traj.jumps])
print(f"thermostat: {len(switches)} switches in 1000 s, largest error "
      f"{np.abs(switches - thermostat.switch_times(model, len(switches))).max():.1e}")
