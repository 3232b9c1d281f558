"""Shared by the benchmark scripts (run as `python benchmarks/<name>.py`)."""

import time


def timed(fn):
    """(seconds, result) of one call."""
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def cpu_timed(fn):
    """(CPU seconds of this process, result) of one call."""
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out
