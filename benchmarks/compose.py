"""Composition (issue 14): reported, not timed tests.

    python benchmarks/compose.py [--repeats 7] [--out results/compose.json]

1. Simulation: thermostat || clock, composed by hybrid.compose, against the same
   automaton written flat by hand, side by side in this process (medians; ratio
   composed / flat).  The product is an ordinary Automaton, so the ratio measures only
   that nothing of the composition is left in the simulated model.
2. Building: 10 components of 3 modes (59,049 mode tuples) in lockstep on a shared
   label (3 reachable product modes), and 2, 4, 6 independent such components (9, 81,
   729 reachable modes): seconds to compose.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import hybrid
from hybrid import Automaton, Mode, Transition

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from models import thermostat  # noqa: E402


def clock() -> Automaton:
    return Automaton("clock", ["c"], {}, [Mode("wait", {"c": "1"})],
                     [Transition("wait", "wait", "c >= 1.0", reset={"c": "0"}, label="tick")],
                     {"mode": "wait", "state": {"c": 0.0}})


def flat() -> Automaton:
    """thermostat || clock written by hand."""
    t = thermostat.build()
    heating, idle = (m for m in t.modes)
    modes = [Mode("heating|wait", dict(heating.flow, c="1"), heating.invariant),
             Mode("idle|wait", dict(idle.flow, c="1"), idle.invariant)]
    transitions = []
    for tr in t.transitions:
        transitions.append(Transition(f"{tr.source}|wait", f"{tr.target}|wait", tr.guard, dict(tr.reset), tr.priority, tr.label))
        transitions.append(Transition(f"{tr.source}|wait", f"{tr.source}|wait", "c >= 1.0", {"c": "0"}, 0, "tick"))
    # the product lists transitions mode by mode: the same order
    by_source = sorted(transitions, key=lambda tr: [m.name for m in modes].index(tr.source))
    return Automaton("thermostat|clock", ["x", "c"], dict(t.params), modes, by_source,
                     {"mode": "heating|wait", "state": {"x": t.initial["state"]["x"], "c": 0.0}},
                     description="parallel composition of thermostat, clock")


def _cycle(k: int, label: str | None, guard: str) -> Automaton:
    state = f"s{k}"
    return Automaton(f"C{k}", [state], {}, [Mode(f"m{i}", {state: "1"}) for i in range(3)],
                     [Transition(f"m{i}", f"m{(i + 1) % 3}", guard.replace("S", state), reset={state: "0"}, label=label)
                      for i in range(3)], {"mode": "m0", "state": {state: 0.0}})


def simulation(repeats: int) -> dict:
    composed = hybrid.compose(thermostat.build(), clock())
    by_hand = flat()
    assert [m.name for m in composed.modes] == [m.name for m in by_hand.modes]
    times: dict[str, list[float]] = {"composed": [], "flat": []}
    for model in (composed, by_hand):  # warm: compiled functions built once
        hybrid.simulate(model, 10.0)
    for _ in range(repeats):
        for name, model in (("composed", composed), ("flat", by_hand)):
            start = time.perf_counter()
            traj = hybrid.simulate(model, 500.0, rtol=1e-8, atol=1e-10)
            times[name].append(time.perf_counter() - start)
    composed_s, flat_s = statistics.median(times["composed"]), statistics.median(times["flat"])
    return {"composed_seconds": composed_s, "flat_seconds": flat_s, "ratio": composed_s / flat_s,
            "jumps": len(traj.jumps)}


def building() -> dict:
    out = {}
    start = time.perf_counter()
    lockstep = hybrid.compose(*[_cycle(k, "step", "S >= 1" if k == 0 else "True") for k in range(10)])
    out["lockstep_10x3"] = {"modes": len(lockstep.modes), "seconds": time.perf_counter() - start}
    for n in (2, 4, 6):
        start = time.perf_counter()
        product = hybrid.compose(*[_cycle(k, None, "S >= 1") for k in range(n)])
        out[f"independent_{n}x3"] = {"modes": len(product.modes), "transitions": len(product.transitions),
                                     "seconds": time.perf_counter() - start}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    figures = {"simulation": simulation(args.repeats), "building": building()}
    print(json.dumps(figures, indent=2))
    if args.out:
        Path(args.out).write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
