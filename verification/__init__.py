"""verification: formal and property-based checks of hybrid automata.

Every check says what it established: ``proved`` (symbolically, structurally, or by
``prove_lyapunov`` / ``prove_invariant``: branch and bound with outward-rounded interval
arithmetic, for every point of the stated region), ``undecided`` (a proof that ran out of
budget, with the share of the region left), ``not falsified`` (searched by optimisation and/or sampling, with the effort and
the worst margin found; not a proof), or ``falsified`` (with a concrete counterexample).
This package is generic: it imports no model.
"""

from .falsify import FalsifyResult, falsify
from .certificate import CertificateCheck, check_certificate
from .lyapunov import check_invariant, check_lyapunov, lie_derivative
from .prove import prove_invariant, prove_lyapunov
from .monitors import Signal, always, eventually, until
from .report import Finding, Report
from .structure import check_structure
from . import strategies

__all__ = ["prove_lyapunov", "prove_invariant", "check_certificate", "CertificateCheck", "lie_derivative", "check_lyapunov", "check_invariant", "check_structure", "falsify", "FalsifyResult",
           "always", "eventually", "until", "Signal", "Report", "Finding", "strategies"]
