import os

import pytest
from hypothesis import HealthCheck, settings

# CI: derandomized and bounded, so the default run is reproducible and short.
settings.register_profile("ci", derandomize=True, max_examples=40, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", help="also run long campaigns and benchmarks")


# A compiled run that silently fell back to scipy would pass every comparison with scipy: the
# fallback's warning fails the test (tests that expect it catch it with pytest.warns).
FALLBACK = pytest.mark.filterwarnings("error:simulate. backend='(c|compiled)' is not available:RuntimeWarning")


def pytest_collection_modifyitems(config, items):
    import shutil

    from hybrid.native import compiler

    # tests marked "cc" need the C compiler the compiled backends use ($CC or cc)
    no_cc = None if shutil.which(compiler()) else pytest.mark.skip(reason=f"no C compiler ('{compiler()}') on this machine")
    for item in items:
        item.add_marker(FALLBACK)
        if no_cc is not None and "cc" in item.keywords:
            item.add_marker(no_cc)
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
