"""verification: formal and property-based checks of hybrid automata.

Every check says what it established: ``proved`` (symbolically or structurally, for all
states), ``not falsified`` (searched by optimisation and/or sampling, with the effort and
the worst margin found; not a proof), or ``falsified`` (with a concrete counterexample).
This package is generic: it imports no model.
"""

from .falsify import FalsifyResult, falsify
from .lyapunov import check_invariant, check_lyapunov, lie_derivative
from .monitors import Signal, always, eventually, until
from .report import Finding, Report
from .structure import check_structure
from . import strategies

__all__ = ["lie_derivative", "check_lyapunov", "check_invariant", "check_structure", "falsify", "FalsifyResult",
           "always", "eventually", "until", "Signal", "Report", "Finding", "strategies"]
