"""Start-up time of the command line (issue 15): reported, not a timed test.

    python benchmarks/startup.py [--repeats 9] [--out results/startup.json]

Each command is started as a fresh process, side by side with the baseline
`python -c pass` (the interpreter's own start-up, which the machine's load moves as much
as ours): medians over the repeats, and each command's time over the baseline's.
`tests/test_front_door.py` checks, without timing, that `import hybrid` and the parser
load no heavy module (scipy, CasADi, networkx, matplotlib).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "import hybrid": [sys.executable, "-c", "import hybrid"],
    "hybrid --help": [shutil.which("hybrid") or "hybrid", "--help"],
    "import hybrid; hybrid.simulate (loads scipy, CasADi)": [sys.executable, "-c", "import hybrid; hybrid.simulate"],
}


def measure(repeats: int) -> dict:
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(repeats):
        for name, command in COMMANDS.items():  # interleaved, so load changes hit all alike
            start = time.perf_counter()
            subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
            times[name].append(time.perf_counter() - start)
    base = statistics.median(times["python -c pass"])
    return {name: {"seconds": statistics.median(ts), "over_python": statistics.median(ts) / base}
            for name, ts in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--out", default=None, help="write the figures as JSON")
    args = ap.parse_args()
    figures = measure(args.repeats)
    for name, values in figures.items():
        print(f"{name:55s} {values['seconds']:.3f} s  ({values['over_python']:.2f}x python -c pass)")
    if args.out:
        Path(args.out).write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
