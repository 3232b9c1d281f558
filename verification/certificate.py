"""The independent check of a proof certificate (``Report.certificate``).

It shares with the search only the expression compiler (``verification.problem.build_problem``,
:mod:`verification.tape` and :mod:`verification.derivatives`): the boxes are rebuilt from their paths, the tiling of the
region is checked as a complete binary tree, and every box is re-evaluated here with
mpmath's interval arithmetic (``mpmath.iv``, directed rounding at ``precision`` bits), not
with the search's float-and-arb intervals (the arithmetic is :mod:`verification.mp_intervals`).

>>> import hybrid
>>> from verification import prove_lyapunov
>>> lin = hybrid.Automaton("lin", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-x + y", "y": "-x - y"})], [],
...                        {"mode": "m", "state": {"x": 1.0, "y": 0.0}})
>>> report = prove_lyapunov(lin, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
>>> check_certificate(lin, report.certificate).ok
True
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from mpmath import iv

import hybrid

from .mp_intervals import _evaluate, _intersect, _poly
from .tape import derivative, polynomial

_STEP = re.compile(r"(\d+)([LR])")


@dataclass
class CertificateCheck:
    """``ok``: every condition the certificate claims proved was verified box by box."""

    ok: bool
    conditions: list[dict[str, Any]] = field(default_factory=list)
    message: str = ""

    def __str__(self) -> str:
        lines = [f"certificate {'verified' if self.ok else 'REJECTED'}: {self.message}"]
        for c in self.conditions:
            lines.append(f"  [{c['status']}] {c['subject']} ({c['boxes']} boxes)" + (f": {c['problem']}" if c.get("problem") else ""))
        return "\n".join(lines)


def check_certificate(automaton: hybrid.Automaton, certificate: dict, *, precision: int = 120) -> CertificateCheck:
    """Re-check every box of every proved condition of ``certificate`` (a dict, as
    ``Report.certificate`` or read back from its JSON) against ``automaton``."""
    from .problem import build_problem
    from .prove import CERTIFICATE_FORMAT

    if not isinstance(certificate, dict) or certificate.get("format") != CERTIFICATE_FORMAT:
        return CertificateCheck(False, message="not a proof certificate (format field missing or different)")
    if certificate.get("fingerprint") != hybrid.fingerprint(automaton):
        return CertificateCheck(False, message=f"the certificate is for another model (fingerprint differs from "
                                               f"'{automaton.name}')")
    view = hybrid.symbolic(automaton)
    results, ok = [], True
    old = iv.prec
    iv.prec = precision
    try:
        for condition in certificate.get("conditions", []):
            spec = condition.get("spec", {})
            # the claim is stated from the spec the boxes are checked against, not from the
            # file's own subject text (a review edited one without the other)
            entry = {"subject": describe(spec), "boxes": len(condition.get("leaves", [])), "status": ""}
            if condition.get("outcome") != "proved":
                entry["status"] = f"not a proof ({condition.get('outcome')})"
                ok = False
                results.append(entry)
                continue
            try:
                problem = build_problem(view, spec).problem
            except (hybrid.ModelError, KeyError, TypeError, ValueError, OverflowError, IndexError) as exc:
                problem_text = f"cannot rebuild the condition: {exc}"
            else:
                try:
                    problem_text = _check_condition(problem, condition["leaves"])
                except (KeyError, TypeError, ValueError, OverflowError, IndexError, ZeroDivisionError) as exc:
                    # a malformed box or face (a review wrote one out of range): rejected, not a crash
                    problem_text = f"a malformed box in the certificate ({type(exc).__name__}: {exc})"
            entry["status"] = "verified" if problem_text is None else "REJECTED"
            if problem_text:
                entry["problem"] = problem_text
                ok = False
            results.append(entry)
    finally:
        iv.prec = old
    proved = sum(1 for r in results if r["status"] == "verified")
    if not results:
        return CertificateCheck(False, results, "the certificate holds no condition")
    return CertificateCheck(ok, results, f"{proved} of {len(results)} conditions verified box by box")


def describe(spec: dict) -> str:
    """The claim a condition's spec makes, in words (what the checker verifies)."""
    try:
        region = ", ".join(f"{k} in [{float(a):g}, {float(b):g}]" for k, (a, b) in spec["region"].items())
        kind = spec["kind"]
        if kind == "lyapunov-flow":
            alpha = float(spec.get("alpha", 0.0))
            rel = "<" if spec.get("strict", True) else "<="
            claim = f"mode '{spec['mode']}': V' {'+ ' + repr(alpha) + ' V ' if alpha else ''}{rel} 0, V = {spec['V']}"
        elif kind == "lyapunov-jump":
            claim = f"transition '{spec['name']}': V(reset(x)) <= V(x) on its guard, V = {spec['V']}"
        elif kind == "invariant-flow":
            claim = f"mode '{spec['mode']}': {spec['style']} invariance of h = {spec['h']} (delta {spec.get('delta', 0.0)!r})"
        else:
            claim = f"transition '{spec['name']}': {spec['style']} invariance of h = {spec['h']} across the jump"
        extra = ""
        if spec.get("where"):
            extra += f" where {spec['where']}"
        if spec.get("exclude"):
            extra += f", outside the ball of radius {float(spec['exclude']):g} around {spec.get('equilibrium')}"
        return f"{claim}, for every point of {region}{extra}"
    except (KeyError, TypeError, ValueError, AttributeError):
        return f"an unreadable condition ({spec.get('subject', '?') if isinstance(spec, dict) else '?'})"


# ------------------------------------------------------------------ tiling


def _tiling_problem(paths: list[str]) -> str | None:
    """None when the paths are the leaves of one complete binary tree of halvings."""
    root: dict = {}
    for path in paths:
        steps = _STEP.findall(path)
        if "".join(d + s for d, s in steps) != path:
            return f"malformed box path '{path}'"
        node = root
        for dim, side in steps:
            if node.get("leaf"):
                return f"box '{path}' lies inside another certified box"
            if node.setdefault("dim", dim) != dim:
                return f"box '{path}' halves a box across a different side than its sibling"
            node = node.setdefault(side, {})
        if node.get("leaf") or "dim" in node:
            return f"box '{path}' is listed twice or overlaps smaller boxes"
        node["leaf"] = True
    stack = [("", root)]
    while stack:
        path, node = stack.pop()
        if node.get("leaf"):
            continue
        if "dim" not in node:
            return "no box covers the region" if not path else f"nothing covers box '{path}'"
        for side in "LR":
            if side not in node:
                return f"nothing covers box '{path}{node['dim']}{side}'"
            stack.append((f"{path}{node['dim']}{side}", node[side]))
    return None


def _box(path: str, lower, upper):
    lo, hi = list(lower), list(upper)
    for dim, side in _STEP.findall(path):
        d = int(dim)
        span = hi[d] - lo[d]
        mid = lo[d] + span / 2.0 if span != float("inf") else lo[d] / 2.0 + hi[d] / 2.0
        if side == "L":
            hi[d] = mid
        else:
            lo[d] = mid
    return lo, hi


# ------------------------------------------------------------------ one condition


class _Checker:
    def __init__(self, problem) -> None:
        self.p = problem
        self.poly = polynomial(problem.margin)
        n = len(problem.names)
        self.poly_grad = [derivative(self.poly, d) for d in range(n)] if self.poly is not None else None

    def gradient(self, box: list, centre: list):
        n = len(box)
        grads, gradient_jumps = _evaluate(self.p.gradient, box)
        if self.poly_grad is not None:
            grads = [_intersect(g, _poly(pg, box)) for g, pg in zip(grads, self.poly_grad)]
        # The Hessian only tightens a gradient whose sign is open; where every sign is decided
        # (or the gradient jumps) it is not evaluated, as in the search.
        open_sign = any(g is None or not (g.a > 0 or g.b < 0) for g, x in zip(grads, box) if x.a != x.b)
        if self.p.hessian is None or gradient_jumps or not open_sign:
            return grads
        hess, jumps = _evaluate(self.p.hessian, box)
        if not jumps:
            at_centre, _ = _evaluate(self.p.gradient, centre)
            for i in range(n):
                if at_centre[i] is None:
                    continue
                total = at_centre[i]
                for j in range(n):
                    if box[j].a == box[j].b:
                        continue
                    hij = hess[i * n + j]
                    if hij is None:
                        total = None
                        break
                    total = total + hij * (box[j] - centre[j])
                grads[i] = _intersect(grads[i], total)
        return grads

    def bound(self, box: list):
        """An interval holding the margin on the box (None: undefined somewhere)."""
        (value,), jumps = _evaluate(self.p.margin, box)
        value = _intersect(value, _poly(self.poly, box))
        if value is None or jumps or self.certified(value):  # the natural enclosure suffices
            return value
        centre = [iv.mpf(x.mid) for x in box]
        (at_centre,), _ = _evaluate(self.p.margin, centre)
        grads = self.gradient(box, centre)
        if at_centre is None or any(g is None for g, x in zip(grads, box) if x.a != x.b):
            return value
        mvf = at_centre
        for g, x, c in zip(grads, box, centre):
            if x.a != x.b:
                term = g * (x - c)
                mvf = mvf + term
        return _intersect(value, mvf)

    def certified(self, value) -> bool:
        if value is None:
            return False
        return bool(value.b < 0) if self.p.strict else bool(value.b <= 0)

    def leaf(self, leaf: list) -> str | None:
        path, rule, _, faces = leaf
        lo, hi = _box(path, self.p.lower, self.p.upper)
        box = [iv.mpf([a, b]) for a, b in zip(lo, hi)]
        if rule == "excluded":
            if self.p.ball is None:
                return f"box '{path}' claims the excluded ball, but the condition has none"
            centre, radius = self.p.ball
            dist = sum(((x - c) ** 2 for x, c in zip(box, centre)), iv.mpf(0))
            return None if dist < iv.mpf(radius) ** 2 else f"box '{path}' is not inside the excluded ball"
        if rule == "outside":
            if self.p.domain is None:
                return f"box '{path}' claims to be outside a domain the condition does not have"
            values, _ = _evaluate(self.p.domain, box)
            return None if _tree(self.p.tree, values) is False else f"box '{path}' is not outside the domain"
        if rule != "bound":
            return f"box '{path}': unknown rule '{rule}'"
        for level in faces:
            # The face argument needs a margin defined and continuous on the box.
            (value,), jumps = _evaluate(self.p.margin, box)
            if value is None or jumps:
                return f"box '{path}': a face is claimed where the margin is undefined or jumps"
            centre = [iv.mpf(x.mid) for x in box]
            grads = self.gradient(box, centre)
            for d, side in level:
                g = grads[d]
                if g is None or not ((side == "R" and g.a > 0) or (side == "L" and g.b < 0)):
                    return f"box '{path}': the margin is not monotone in dimension {d} as claimed"
            box = list(box)
            for d, side in level:
                end = box[d].b if side == "R" else box[d].a
                box[d] = iv.mpf([end, end])
        value = self.bound(box)
        if not self.certified(value):
            shown = "undefined" if value is None else f"up to {float(value.b):.3g}"
            return f"box '{path}': the margin is {shown} there, not {'< 0' if self.p.strict else '<= 0'}"
        return None


def _tree(tree, values):
    kind = tree[0]
    if kind == "rel":
        g = values[tree[1]]
        if g is None:
            return None
        rel = tree[2]
        if rel == "le":
            return True if g <= 0 else False if g > 0 else None
        if rel == "lt":
            return True if g < 0 else False if g >= 0 else None
        eq = True if (g.a == 0 and g.b == 0) else False if (g > 0 or g < 0) else None
        return eq if rel == "eq" else (None if eq is None else not eq)
    if kind == "const":
        return tree[1]
    if kind == "not":
        v = _tree(tree[1], values)
        return None if v is None else not v
    if kind == "if":
        c, a, b = _tree(tree[1], values), _tree(tree[2], values), _tree(tree[3], values)
        return (a if a == b else None) if c is None else (a if c else b)
    items = [_tree(t, values) for t in tree[1]]
    if kind == "and":
        return False if False in items else True if all(v is True for v in items) else None
    return True if True in items else False if all(v is False for v in items) else None


def _check_condition(problem, leaves: list) -> str | None:
    if not isinstance(leaves, list) or not leaves:
        return "no boxes"
    problem_text = _tiling_problem([leaf[0] for leaf in leaves])
    if problem_text:
        return problem_text
    checker = _Checker(problem)
    for leaf in leaves:
        problem_text = checker.leaf(leaf)
        if problem_text:
            return problem_text
    return None


