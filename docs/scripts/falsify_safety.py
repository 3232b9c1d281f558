"""Search for a collision with the safety mode on, under each rule set (issue 12).

    python docs/scripts/falsify_safety.py [--examples 2000] [--rules safe paper]

Hypothesis (derandomized, no database) searches ``models.navigation.strategies.scenes_to_falsify()``
(scenes near the start-target line, pairs of bodies closer than the robot's diameter, the spec's
random environments) for a run that collides, and shrinks what it finds."""

from __future__ import annotations

import argparse
import time

from models.navigation import run
from models.navigation.scenario import rules_params
from models.navigation.strategies import scenes_to_falsify
from verification import falsify


def search(rules: str, examples: int):
    params = rules_params(rules)

    def safe(scene) -> bool:
        return not run(scene.with_params(**{k: getattr(params, k) for k in ("choice",)}), t_final=150.0).collided

    start = time.perf_counter()
    result = falsify(safe, scenes_to_falsify(), max_examples=examples)
    return result, time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--examples", type=int, default=2000)
    ap.add_argument("--rules", nargs="+", default=["safe", "paper"])
    args = ap.parse_args()
    for rules in args.rules:
        result, seconds = search(rules, args.examples)
        print(f"{rules}: {result.message} ({result.examples} examples, {seconds:.0f} s)")


if __name__ == "__main__":
    main()
