"""Core simulator benchmark: hybrid.simulate against a hand-written solve_ivp loop.

Both run side by side in one process, on the same problems, with the same
scipy method and tolerances; the hand loop's event functions are written
by hand as plain Python.  Prints per-problem median times, the median of
the per-repeat time ratios (hybrid / hand), and the event-time errors of
both against the closed forms.

    python benchmarks/core.py [--repeats 15] [--method LSODA] [--rtol 1e-9]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from scipy.integrate import solve_ivp
from timing import timed
from tqdm import tqdm

import hybrid
from models import bouncing_ball, thermostat


def hand_ball(e, g, x0, bounces, method, rtol, atol):
    def flow(t, y):
        return [y[1], -g]

    def impact(t, y):
        return y[0]

    impact.terminal, impact.direction = True, -1
    t, y, times = 0.0, [x0, 0.0], []
    while len(times) < bounces:
        sol = solve_ivp(flow, (t, 1e3), y, method=method, rtol=rtol, atol=atol, events=impact)
        t = float(sol.t_events[0][0])
        pre = sol.y_events[0][0]
        y = [pre[0], -e * pre[1]]
        times.append(t)
    return times


def hand_thermostat(p, x0, t_final, method, rtol, atol):
    a, hot, amb, low, high = p["a"], p["T_heat"], p["T_amb"], p["low"], p["high"]

    def heating(t, y):
        return [a * (hot - y[0])]

    def idle(t, y):
        return [a * (amb - y[0])]

    def too_hot(t, y):
        return y[0] - high

    def too_cold(t, y):
        return y[0] - low

    too_hot.terminal, too_hot.direction = True, 1
    too_cold.terminal, too_cold.direction = True, -1
    t, y, on, times = 0.0, [x0], True, []
    while t < t_final:
        sol = solve_ivp(heating if on else idle, (t, t_final), y, method=method, rtol=rtol, atol=atol,
                        events=too_hot if on else too_cold)
        if sol.status != 1:
            break
        t = float(sol.t_events[0][0])
        y = list(sol.y_events[0][0])
        times.append(t)
        on = not on
    return times




def small_problems(**simulate_options) -> dict[str, tuple]:
    """The two small problems of the core and compiled benchmarks: name -> (``run()``: the
    trajectory of ``hybrid.simulate(model, t_final, **simulate_options)``, ``hand(method, rtol,
    atol)``: the hand loop's event times, the closed-form event times of the whole run)."""
    ball = bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0))
    g, e, x0 = ball.params["g"], ball.params["e"], ball.initial["state"]["x"]
    therm = thermostat.build()
    return {
        "ball (40 bounces)": (
            lambda: hybrid.simulate(ball, 100.0, max_jumps=40, **simulate_options),
            lambda method, rtol, atol: hand_ball(e, g, x0, 40, method, rtol, atol),
            bouncing_ball.impact_times(ball, 40)),
        "thermostat (1000 s)": (
            lambda: hybrid.simulate(therm, 1000.0, **simulate_options),
            lambda method, rtol, atol: hand_thermostat(therm.params, therm.initial["state"]["x"], 1000.0, method,
                                                       rtol, atol),
            [t for t in thermostat.switch_times(therm, 400) if t < 1000.0]),
    }


def jump_times(traj: hybrid.HybridTrajectory) -> list[float]:
    return [jp.t for jp in traj.jumps]


def event_error(name: str, times, exact) -> float:
    """The largest event-time error against the closed form; a run with another number of
    events than the closed form stops the benchmark (it would compare the wrong events)."""
    if len(times) != len(exact):
        raise SystemExit(f"{name}: {len(times)} events, the closed form has {len(exact)}")
    return float(np.max(np.abs(np.asarray(times) - np.asarray(exact))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--method", default="LSODA")
    parser.add_argument("--rtol", type=float, default=1e-9)
    parser.add_argument("--atol", type=float, default=1e-12)
    args = parser.parse_args()
    method, rtol, atol = args.method, args.rtol, args.atol

    problems = {name: (run, lambda hand=hand: hand(method, rtol, atol), exact) for name, (run, hand, exact)
                in small_problems(method=method, rtol=rtol, atol=atol).items()}
    for fw, hand, _ in problems.values():  # warm-up: compile the CasADi functions once
        fw(), hand()
    print(f"method {method}, rtol {rtol:g}, atol {atol:g}, {args.repeats} repeats (medians)\n")
    header = f"{'problem':22} {'hybrid ms':>10} {'hand ms':>10} {'ratio':>7} {'events':>7} {'err hybrid':>11} {'err hand':>11}"
    print(header)
    print("-" * len(header))
    for name, (fw, hand, exact) in problems.items():
        fw_times, hand_times, ratios = [], [], []
        for _ in tqdm(range(args.repeats), desc=name, leave=False):
            t_fw, ev_fw = timed(fw)
            t_hand, ev_hand = timed(hand)
            fw_times.append(t_fw)
            hand_times.append(t_hand)
            ratios.append(t_fw / t_hand)
        n = len(exact)
        err_fw, err_hand = event_error(name, jump_times(ev_fw), exact), event_error(f"{name}, hand loop", ev_hand, exact)
        print(f"{name:22} {1e3 * statistics.median(fw_times):10.2f} {1e3 * statistics.median(hand_times):10.2f} "
              f"{statistics.median(ratios):7.3f} {n:7d} {err_fw:11.2e} {err_hand:11.2e}")


if __name__ == "__main__":
    main()
