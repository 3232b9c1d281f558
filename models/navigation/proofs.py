"""Proofs of the paper's claims on the navigation model (docs/verification.md, "Proofs").

* Decrease of V = theta_e^2 / 2 in the attraction mode, on stated regions where
  inequality (17) holds with margin: there K_p |theta_e| - |G| >= 0.1, because
  |theta_e| >= 0.25 (the heading is at least 0.25 rad off the target direction, on one side)
  and |A_w| <= 0.4 bounds the adaptive term |G| (K_p = 2).
* The scaled limit-cycle field keeps its ellipse invariant in the delta-sense and
  attracts towards it; the printed field (eqs. 7-8) does not keep it.

>>> from verification import check_certificate
>>> model = limit_cycle("scaled")
>>> report = prove_limit_cycle(model, delta=0.05)  # doctest: +SKIP
>>> [f.outcome for f in report.findings]  # doctest: +SKIP
['proved', 'proved']
>>> check_certificate(model, report.certificate).ok  # doctest: +SKIP
True

(Skipped as a doctest for the test run's time: tests/test_verification_navigation.py,
``test_the_scaled_field_keeps_its_ellipse_in_the_delta_sense_and_the_printed_one_does_not``,
runs exactly these lines and checks the same results.)
"""

from __future__ import annotations

import hybrid
from verification import Report, prove_invariant, prove_lyapunov

from .lyapunov import V
from .model import ATTRACTION, _field, build
from .scenario import Scenario

#: Regions of the attraction mode (target at (19, 19), states not named at their initial
#: values) on which (17) holds with margin 0.1: theta_e in [0.25, 2.9] or [-2.9, -0.25].
DECREASE_REGIONS = {
    "theta_e > 0": {"x": (0.0, 18.0), "y": (0.0, 18.0), "th": (-1.28, -0.2), "A_w": (-0.4, 0.4), "sig": (0.0, 1.0)},
    "theta_e < 0": {"x": (0.0, 18.0), "y": (0.0, 18.0), "th": (1.77, 2.85), "A_w": (-0.4, 0.4), "sig": (0.0, 1.0)},
}
#: The ellipse's level function for the limit-cycle automaton: h = x^2/a^2 + y^2/b^2 - 1.
ELLIPSE = "x**2/a**2 + y**2/b**2 - 1"


def prove_decrease(scenario: Scenario, *, workers: int = 1, time_limit: float = 60.0,
                   max_boxes: int = 200_000) -> dict[str, Report]:
    """prove_lyapunov of V = theta_e^2/2 in the attraction mode on each of
    :data:`DECREASE_REGIONS` (the scenario's target must be (19, 19), as in the
    benchmark environments)."""
    model = build(scenario)
    return {name: prove_lyapunov(model, V, region, modes=[ATTRACTION], jumps=False, workers=workers,
                                 time_limit=time_limit, max_boxes=max_boxes)
            for name, region in DECREASE_REGIONS.items()}


def limit_cycle(kind: str = "scaled", a: float = 2.0, b: float = 1.0, m: float = 1.0) -> hybrid.Automaton:
    """The limit-cycle field of the model (``kind`` "scaled" or "printed") in the
    ellipse frame, as a one-mode automaton with states x, y: the very expressions the
    navigation model prints into its avoidance modes."""
    from hybrid.expr import to_text

    (fx, fy, *_), _unused = _field(kind)
    names = {"xe": "x", "ye": "y"}
    flow = {"x": _rename(to_text(fx, "field"), names), "y": _rename(to_text(fy, "field"), names)}
    return hybrid.Automaton(f"limit_cycle_{kind}", ["x", "y"], {"a": a, "b": b, "m": m},
                            [hybrid.Mode("orbit", flow)], [], {"mode": "orbit", "state": {"x": a, "y": 0.0}})


def _rename(text: str, names: dict[str, str]) -> str:
    import re

    return re.sub(r"\b(" + "|".join(names) + r")\b", lambda mt: names[mt.group(1)], text)


def prove_limit_cycle(model: hybrid.Automaton, *, delta: float = 0.05, band: float = 0.5,
                      region: dict | None = None, **options) -> Report:
    """|h'| <= 3 delta on |h| <= delta (the scaled field's exact rate is h' = -2 h (h + 1),
    at most 2 delta (1 + delta) there, so the bound has room and shrinks to 0 with delta: the
    ellipse itself is invariant) and h h' < 0 on delta <= |h| <= band (attractive)."""
    region = region or {"x": (-3.0, 3.0), "y": (-2.0, 2.0)}
    rate = 3 * delta
    level = prove_invariant(model, "orbit", ELLIPSE, region, "level", delta=delta, rate=rate, **options)
    attract = prove_invariant(model, "orbit", ELLIPSE, region, "attractive", delta=delta, band=band, **options)
    level.findings.extend(attract.findings)
    level.certificate["conditions"].extend(attract.certificate["conditions"])
    level.title = f"Limit cycle '{model.name}': the ellipse {ELLIPSE} = 0 in the delta-sense (delta = {delta:g})"
    return level
