"""Shared by the benchmark scripts (run as `python benchmarks/<name>.py`)."""

import time


def timed(fn):
    """(seconds, result) of one call."""
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out
