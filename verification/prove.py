"""Proofs by branch and bound with outward-rounded interval arithmetic
(docs/verification.md, "Proofs").

``prove_lyapunov`` certifies V' < 0 (or V' <= -alpha V, or V' <= 0 with
``strict=False``) in each mode and V(reset(x)) <= V(x) on each guard;
``prove_invariant`` certifies that a set {h <= 0} (or the level set h = 0 in the
delta-sense, or its attractivity) is invariant.  Each condition ends ``proved`` (every
box of the region certified), ``falsified`` (a point checked in plain floating point) or
``undecided`` (with the share of the region's volume left and the largest open boxes);
the report carries a certificate (:mod:`verification.certificate` checks it).

>>> import hybrid
>>> lin = hybrid.Automaton("lin", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-x + y", "y": "-x - y"})], [],
...                        {"mode": "m", "state": {"x": 1.0, "y": 0.0}})
>>> report = prove_lyapunov(lin, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
>>> [f.outcome for f in report.findings]
['proved']
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

import hybrid

from .boxes import Problem, SearchResult, search_parallel
from .problem import build_problem, float_check, region_bounds, surface_of
from .report import Finding, Report
from .tape import TapeError

CERTIFICATE_FORMAT = "hybrid-proof-certificate"
CERTIFICATE_VERSION = 1


# ------------------------------------------------------------------ running a condition


def _prove_one(view, spec: dict, *, max_boxes: int, time_limit: float, workers: int, progress: bool) -> Finding:
    finding = Finding(spec["check"], spec["subject"], "undecided", method="interval branch and bound")
    try:
        compiled = build_problem(view, spec)
    except TapeError as exc:
        finding.outcome, finding.detail = "skipped", f"no interval enclosure: {exc}"
        return finding
    problem = compiled.problem
    problem.float_check = float_check(compiled)
    problem.surface = surface_of(compiled)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=max_boxes, desc=spec["subject"][:40], unit="box", leave=False)
    try:
        result = search_parallel(problem, workers=workers, max_boxes=max_boxes, time_limit=time_limit,
                                 progress=(bar.update if bar is not None else None))
    finally:
        if bar is not None:
            bar.close()
    _fill(finding, spec, problem, result)
    return finding


def _fill(finding: Finding, spec: dict, problem: Problem, result: SearchResult) -> None:
    names = problem.names
    volume = _volume(problem.lower, problem.upper)
    finding.effort = {"boxes": result.boxes, "certified boxes": len(result.leaves),
                      "milliseconds": int(result.seconds * 1000)}
    finding.outcome = result.outcome
    if result.outcome == "proved":
        rules = {r: sum(1 for leaf in result.leaves if leaf[1] == r) for r in ("bound", "outside", "excluded")}
        finding.detail = (f"every box certified: {rules['bound']} by the enclosure"
                          + (f", {rules['outside']} outside the domain" if rules["outside"] else "")
                          + (f", {rules['excluded']} inside the excluded ball" if rules["excluded"] else ""))
        if math.isfinite(result.worst_upper):
            finding.worst = result.worst_upper
    elif result.outcome == "falsified":
        finding.counterexample = dict(zip(names, result.counterexample))
        finding.worst = result.counter_margin
        finding.detail = f"margin {result.counter_margin:.6g} at the counterexample (plain floating point)"
    else:
        left = sum(_volume(lo, hi) for _, lo, hi in result.undecided)
        share = left / volume if volume > 0 else 1.0
        largest = sorted(result.undecided, key=lambda u: -_volume(u[1], u[2]))[:3]
        finding.volume_left = share
        finding.undecided_boxes = [{n: [a, b] for n, a, b in zip(names, lo, hi)} for _, lo, hi in largest]
        finding.detail = (f"{100 * share:.3g}% of the region's volume undecided ({len(result.undecided)} boxes; "
                          f"largest: " + "; ".join(", ".join(f"{n} in [{a:.4g}, {b:.4g}]" for n, (a, b) in box.items())
                                                  for box in finding.undecided_boxes[:1]) + ")")
    finding.certificate = {"spec": spec, "outcome": result.outcome,
                           "leaves": [[p, r, (None if u is None else float(u).hex()), faces]
                                      for p, r, u, faces in result.leaves]}


def _volume(lo, hi) -> float:
    widths = [b - a for a, b in zip(lo, hi) if b > a]
    return float(np.prod(widths)) if widths else 0.0


def _specs_region(region, view) -> dict[str, list[float]]:
    """The region as the certificate records it: every input the region leaves out over its
    declared range, so that the claim is stated in full and checked on its own."""
    out = {str(n): [float(b) for b in bounds] for n, bounds in region.items()}
    for name, (lo, hi) in view.automaton.inputs.items():
        out.setdefault(name, [lo, hi])
    return out


def _text(expr: Any, where: str) -> str:
    return hybrid.expr.to_text(expr, where) if not isinstance(expr, str) else expr


def _report(title: str, automaton, view, specs: list[dict], *, max_boxes, time_limit, workers, progress) -> Report:
    report = Report(title)
    deadline = time.monotonic() + time_limit
    for spec in specs:
        left = max(0.0, deadline - time.monotonic())
        report.findings.append(_prove_one(view, spec, max_boxes=max_boxes, time_limit=left, workers=workers,
                                          progress=progress))
    report.certificate = {"format": CERTIFICATE_FORMAT, "version": CERTIFICATE_VERSION,
                          "automaton": automaton.name, "fingerprint": hybrid.fingerprint(automaton),
                          "conditions": [f.certificate for f in report.findings if f.certificate is not None]}
    return report


# ------------------------------------------------------------------ the public checks


def _modes(view, modes) -> list[str]:
    if modes is None:
        return [m for m in view.modes() if not view.is_terminal(m)]
    if isinstance(modes, str):
        modes = [modes]
    for m in modes:
        view.is_terminal(m)  # raises ModelError naming an unknown mode
    return list(modes)


def prove_lyapunov(automaton: hybrid.Automaton, V: Any, region: Mapping[str, Sequence[float]],
                   modes: Sequence[str] | None = None, *, equilibrium: Mapping[str, float] | None = None,
                   exclude: float = 0.0, alpha: float = 0.0, strict: bool = True, where: str | None = None,
                   jumps: bool = True, max_boxes: int = 100_000, time_limit: float = 60.0, workers: int = 1,
                   progress: bool = False) -> Report:
    """Prove, for every point of ``region`` (name -> (low, high); other states at their
    initial values, t = 0 unless given) that satisfies ``where`` and lies at distance >=
    ``exclude`` from ``equilibrium`` (default: the origin of the region's states):

    * in each mode, V' + alpha V < 0 (``strict=True``) or <= 0 (``strict=False``: energy
      conservation is ``alpha=0, strict=False``);
    * for each transition out of those modes (``jumps=True``), V(reset(x)) <= V(x) on its
      guard (the guard's relations taken exactly, with no tolerance).

    Parameters are the automaton's values (as floats).  ``max_boxes`` and ``time_limit``
    (seconds, for the whole report) bound the search; ``workers`` processes share it.
    Each finding is ``proved``, ``falsified`` (a counterexample checked in plain floating
    point) or ``undecided`` (``volume_left``, ``undecided_boxes``); ``report.certificate``
    holds the boxes, for :func:`verification.check_certificate`.

    >>> import hybrid
    >>> from models import bouncing_ball
    >>> ball = bouncing_ball.build()
    >>> r = prove_lyapunov(ball, "g*x + v**2/2", {"x": (0, 10), "v": (-15, 15)}, strict=False)
    >>> [f.outcome for f in r.findings]
    ['proved', 'proved']
    """
    view = hybrid.symbolic(automaton)
    if not (isinstance(exclude, (int, float)) and exclude >= 0 and math.isfinite(exclude)):
        raise hybrid.ModelError(f"prove_lyapunov: exclude must be a finite number >= 0, got {exclude!r}")
    names, _, _ = region_bounds(view, region)
    centre = {n: 0.0 for n in names} if equilibrium is None else {n: float(equilibrium.get(n, 0.0)) for n in names}
    V_text = _text(V, "V")
    base = {"region": _specs_region(region, view), "V": V_text, "where": where, "equilibrium": centre,
            "exclude": float(exclude)}
    specs = []
    condition = ("V' < 0" if strict else "V' <= 0") if alpha == 0 else \
        (f"V' < -{alpha:g} V" if strict else f"V' <= -{alpha:g} V")
    all_transitions = view.transitions()
    for mode in _modes(view, modes):
        specs.append(dict(base, kind="lyapunov-flow", check="flow", mode=mode, alpha=float(alpha), strict=bool(strict),
                          subject=f"mode '{mode}': {condition}"))
        if jumps:
            for k, tr in enumerate(all_transitions):
                if tr.source == mode:
                    specs.append(dict(base, kind="lyapunov-jump", check="jump", transition=k, name=tr.name,
                                      source=tr.source, strict=False,
                                      subject=f"transition '{tr.name}' ({tr.source} -> {tr.target}): "
                                              "V(reset(x)) <= V(x) on its guard"))
    return _report(f"Proof of V = {V_text} on '{automaton.name}'", automaton, view, specs, max_boxes=max_boxes,
                   time_limit=time_limit, workers=workers, progress=progress)


def prove_invariant(automaton: hybrid.Automaton, mode: str | Sequence[str] | None, h: Any,
                    region: Mapping[str, Sequence[float]], kind: str = "sublevel", *, delta: float = 0.0,
                    band: float | None = None, rate: float | None = None, strict: bool | None = None, where: str | None = None,
                    jumps: bool = True, max_boxes: int = 100_000, time_limit: float = 60.0, workers: int = 1,
                    progress: bool = False) -> Report:
    """Prove that a set is invariant in ``mode`` (a name, a list, or None for every
    non-terminal mode), for the points of ``region`` (and ``where``):

    * ``kind="sublevel"``: {h <= 0} is invariant.  Flow: h' < 0 on {h = 0}
      (``delta = 0``), or h' <= 0 on the band {0 <= h <= delta}; jumps: h(reset(x)) <= 0
      on the guard within {h <= 0}, for transitions between the modes given.
    * ``kind="level"`` (the delta-sense): |h'| <= rate (default delta) on {|h| <= delta}; jumps:
      |h(reset(x))| <= delta on the guard within {|h| <= delta}.
    * ``kind="attractive"``: h h' < 0 on {delta <= |h| <= band} (the flow moves towards
      the level set everywhere in the band).

    Flow conditions are needed only where the mode can flow: its invariant holds and no
    guard of its (urgent) transitions does; boxes where that fails are discharged.  The
    region bounds the claim: it speaks of trajectories while they stay in the region.

    >>> from models import thermostat
    >>> r = prove_invariant(thermostat.build(), None, "abs(x - 20) - 2.5", {"x": (17.5, 22.5)})
    >>> sorted({f.outcome for f in r.findings})
    ['proved']
    """
    if kind not in ("sublevel", "level", "attractive"):
        raise hybrid.ModelError(f"prove_invariant: kind is 'sublevel', 'level' or 'attractive', not {kind!r}")
    if not (isinstance(delta, (int, float)) and math.isfinite(delta) and delta >= 0):
        raise hybrid.ModelError(f"prove_invariant: delta must be a finite number >= 0, got {delta!r}")
    if kind == "attractive" and (band is None or not band > delta):
        raise hybrid.ModelError("prove_invariant: kind='attractive' needs band > delta (the band delta <= |h| <= band)")
    view = hybrid.symbolic(automaton)
    region_bounds(view, region)
    h_text = _text(h, "h")
    chosen = _modes(view, mode)
    strict_flow = (delta == 0.0 if kind == "sublevel" else kind == "attractive") if strict is None else bool(strict)
    what = {"sublevel": ("h' < 0 on h = 0" if delta == 0 else f"h' <= 0 on 0 <= h <= {delta:g}"),
            "level": f"|h'| <= {delta if rate is None else rate:g} on |h| <= {delta:g}",
            "attractive": f"h h' < 0 on {delta:g} <= |h| <= {band if band is not None else math.nan:g}"}[kind]
    base = {"region": _specs_region(region, view), "h": h_text, "where": where, "style": kind, "delta": float(delta),
            "band": None if band is None else float(band), "rate": float(delta if rate is None else rate)}
    specs = []
    all_transitions = view.transitions()
    for m in chosen:
        specs.append(dict(base, kind="invariant-flow", check="invariance", mode=m, strict=strict_flow,
                          subject=f"mode '{m}': {what}"))
        if jumps and kind != "attractive":
            for k, tr in enumerate(all_transitions):
                if tr.source == m and tr.target in chosen:
                    keeps = "h(reset(x)) <= 0" if kind == "sublevel" else f"|h(reset(x))| <= {delta:g}"
                    specs.append(dict(base, kind="invariant-jump", check="jump", transition=k, name=tr.name,
                                      source=tr.source, strict=False,
                                      subject=f"transition '{tr.name}' ({tr.source} -> {tr.target}): {keeps} on its guard"))
    set_text = {"sublevel": f"{{{h_text} <= 0}}", "level": f"{{{h_text} = 0}}",
                "attractive": f"{{{h_text} = 0}} (attractivity)"}[kind]
    return _report(f"Proof that {set_text} is invariant in '{automaton.name}'", automaton, view, specs,
                   max_boxes=max_boxes, time_limit=time_limit, workers=workers, progress=progress)
