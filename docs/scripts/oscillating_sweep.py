"""Randomised oscillating guards against their closed-form crossing times, on all six methods:
the by-hand run behind docs/semantics.md, "The condition under which no crossing is missed".

    python docs/scripts/oscillating_sweep.py SEED EXAMPLES      # e.g. 1 200

Guards A sin(w v + phi) >= c, v the time or a state with x' = 1 (so x = t), A in [0.5, 2],
w in [3, 60], c = f A with f in [-0.9, 0.9]; a self-loop counts the upward crossings, its guard
held back after each jump until seen false.  Prints every miss and the count.
"""

import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))

import hybrid  # noqa: E402
from hybrid import Mode, Transition  # noqa: E402
from test_semantics import METHODS, _upward_crossings, automaton  # noqa: E402


def main(seed: int, examples: int) -> int:
    rng = np.random.default_rng(seed)
    misses = 0
    for _ in tqdm(range(examples), desc=f"seed {seed}"):
        amplitude, omega, phase = rng.uniform(0.5, 2), rng.uniform(3, 60), rng.uniform(0, 2 * math.pi)
        level, variable = rng.uniform(-0.9, 0.9) * amplitude, str(rng.choice(["t", "x"]))
        if min(abs(amplitude * math.sin(omega * t + phase) - level) for t in (0.0, 6.0)) <= 1e-9:
            continue  # on the boundary at t0 or t_final: rounding decides
        guard = f"{amplitude!r}*sin({omega!r}*{variable} + {phase!r}) >= {level!r}"
        model = automaton(["x"], [Mode("m", {"x": "1"})], [Transition("m", "m", guard, {"k": "k + 1"})],
                          discrete=["k"], x=0.0, k=0)
        exact = _upward_crossings(amplitude, omega, phase, level, 6.0)
        for method in METHODS:
            times = np.array([jp.t for jp in hybrid.simulate(model, 6.0, method=method).jumps])
            if len(times) != len(exact) or (len(times) and np.max(np.abs(times - exact)) > 1e-11 * max(1, 6 * omega) / omega):
                misses += 1
                print(f"MISS {method}: {guard} found {len(times)} of {len(exact)}", flush=True)
    print(f"{examples} examples x {len(METHODS)} methods, {misses} missed")
    return misses


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
