"""The help texts of the ``hybrid`` command (examples per subcommand, the navigate fields)."""

EXAMPLES = {
    "navigate": """examples:
  hybrid navigate
  hybrid navigate --obstacles 10 --seed 3 --plot run.png
  hybrid navigate --no-adaptive --no-safety""",
    "campaign": """examples:
  hybrid campaign --runs 1000 --obstacles 10 --out results/study
  hybrid campaign --runs 100 --workers 1 --out results/small
  hybrid campaign --runs 1000 --scheduler tcp://127.0.0.1:8786 --out results/cluster
  (rerun the same command after an interruption: finished environments are kept)""",
    "figures": """examples:
  hybrid figures --out docs/figures/""",
    "simulate": """examples:
  hybrid simulate bouncing_ball --t-final 10
  hybrid simulate models/thermostat.toml --t-final 100 --param a=0.2 --plot thermostat.png
  hybrid simulate my_model.toml --json trajectory.json --csv trajectory.csv
  hybrid simulate bouncing_ball --x0 x=2 --x0 v=0 --t-eval 0:5:501 --method Radau --jacobian exact""",
    "sweep": """examples:
  hybrid sweep bouncing_ball --param e=0.5:0.9:5 --t-final 5 --table ball.csv
  hybrid sweep thermostat --param a=0.05:0.2:4 --param high=21,22 --t-final 100 --out results/sweep""",
    "verify": """examples:
  hybrid verify thermostat
  hybrid verify my_model.toml --lyapunov "x**2 + y**2" --region x=-1:1 --region y=-1:1 --json report.json
  hybrid verify my_model.toml --lyapunov "x**2" --region x=-2:2 --alpha 0.5 --mode m
  hybrid verify bouncing_ball --lyapunov "g*x + v**2/2" --non-strict --region x=0:10 --region v=-15:15 --prove --certificate ball.json
  hybrid verify bouncing_ball --check-certificate ball.json
  hybrid verify thermostat --invariant "abs(x - 20) - 2.5" --region x=17.5:22.5 --prove""",
    "graph": """examples:
  hybrid graph thermostat --out thermostat.dot
  hybrid graph models/thermostat.toml --out thermostat.png""",
}


NAVIGATE_FIELDS = """One run of the navigation architecture on a random environment (start (1, 1), target (19, 19)).

printed fields:
  outcome             reached (at the target, no collision), collided (the body was touched at
                      some point, whether or not the run then reached the target), timeout
                      (t-final passed) or stuck (the run ended otherwise, e.g. a solver error)
  reached             at the target without any collision (a collided run is never reached)
  time to target [s]  when the target was reached (nan otherwise)
  I_v, I_w            total variation of the applied v and w: the flow integral of |v'| (|w'|)
                      plus every jump of the applied control (eq. 19)
  min clearance [m]   smallest distance from the robot's body to an obstacle body (< 0: collision)
  switches            adaptation events (controller, obstacle or phase changes)
  path length [m]     length of the path travelled"""
