"""Proof speed (issue 13): reported, not timed tests.

    python benchmarks/proofs.py [--repeats 5] [--out results/verification.json]

1. A 2-state polynomial system on a box minus a ball (x' = -x + y, y' = -x - y^3,
   V = x^2 + y^2, region [-1, 1]^2 minus the ball of radius 0.1): median seconds.
2. The navigation decrease regions (models/navigation/proofs.py) on 1 and 2 workers:
   boxes, seconds, milliseconds per box.
3. The two interval libraries side by side on the same boxes of the navigation margin:
   the search's (IEEE floats rounded outward + python-flint arb for elementary functions)
   and mpmath.iv (the certificate checker's), microseconds per box evaluation.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import hybrid
from mpmath import iv

from models.navigation import random_scenario
from models.navigation.lyapunov import V
from models.navigation.model import ATTRACTION, build
from models.navigation.proofs import DECREASE_REGIONS, prove_decrease
from verification import prove_lyapunov
from verification.boxes import box_of
from verification.certificate import _evaluate as mp_evaluate
from verification.intervals import evaluate
from verification.problem import build_problem

POLY = hybrid.Automaton("poly", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-x + y", "y": "-x - y**3"})], [],
                        {"mode": "m", "state": {"x": 1.0, "y": 0.0}})


def polynomial(repeats: int) -> dict:
    times, boxes = [], 0
    for _ in range(repeats):
        start = time.perf_counter()
        report = prove_lyapunov(POLY, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
        times.append(time.perf_counter() - start)
        assert report.proved
        boxes = report.findings[0].effort["boxes"]
    return {"seconds": statistics.median(times), "boxes": boxes}


def navigation(workers: int) -> dict:
    start = time.perf_counter()
    reports = prove_decrease(random_scenario(3, seed=4), workers=workers)
    seconds = time.perf_counter() - start
    boxes = sum(r.findings[0].effort["boxes"] for r in reports.values())
    assert all(r.proved for r in reports.values())
    return {"seconds": seconds, "boxes": boxes, "ms_per_box": 1000 * seconds / boxes}


def libraries(n_boxes: int = 300) -> dict:
    model = build(random_scenario(3, seed=4))
    view = hybrid.symbolic(model)
    region = DECREASE_REGIONS["theta_e > 0"]
    spec = {"kind": "lyapunov-flow", "mode": ATTRACTION, "V": V, "alpha": 0.0, "strict": True,
            "region": {k: list(v) for k, v in region.items()}, "subject": "navigation", "where": None}
    problem = build_problem(view, spec).problem
    paths = [""]
    while len(paths) < n_boxes:  # boxes of the sizes the search meets
        paths = [p + f"{len(p) // 2 % len(problem.names)}{side}" for p in paths for side in "LR"]
    boxes = [box_of(p, problem.lower, problem.upper) for p in paths[:n_boxes]]
    start = time.perf_counter()
    for lo, hi in boxes:
        evaluate(problem.margin, lo, hi)
    search = (time.perf_counter() - start) / len(boxes)
    old = iv.prec
    iv.prec = 53
    try:
        start = time.perf_counter()
        for lo, hi in boxes:
            mp_evaluate(problem.margin, [iv.mpf([a, b]) for a, b in zip(lo, hi)])
        checker = (time.perf_counter() - start) / len(boxes)
    finally:
        iv.prec = old
    return {"ops": len(problem.margin.ops), "float_arb_us": 1e6 * search, "mpmath_iv_us": 1e6 * checker,
            "ratio": checker / search}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None, help="write the figures as JSON")
    args = ap.parse_args()
    figures = {"polynomial": polynomial(args.repeats), "navigation_1_worker": navigation(1),
               "navigation_2_workers": navigation(2), "libraries": libraries()}
    for name, values in figures.items():
        print(f"{name:22s} " + "  ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                        for k, v in values.items()))
    if args.out:
        Path(args.out).write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
