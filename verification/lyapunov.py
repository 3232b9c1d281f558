"""Lyapunov decrease along flows and across jumps, and invariance of sets, checked by
falsification: optimisation (CasADi nlpsol / IPOPT, multi-start) and Hypothesis sampling.
Neither proves anything: a condition that survives both is reported "not falsified", with
the worst margin found and the effort spent."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import hybrid
import numpy as np
from hypothesis import HealthCheck, find, settings
from hypothesis.errors import NoSuchExample

from hybrid.conditions import RelationKinds, condition_holds, relations

from .nlp import maximize
from .report import Finding, Report
from .strategies import Region, states

TOL = 1e-9


def lie_derivative(automaton: hybrid.Automaton, mode: str, expr: Any) -> ca.SX:
    """d/dt of ``expr`` along the mode's flow, explicit time dependence included: a
    CasADi expression of the automaton's symbols (``hybrid.symbolic(a).symbols``).

    >>> import casadi as ca, hybrid
    >>> from models import bouncing_ball
    >>> ball = bouncing_ball.build()
    >>> view = hybrid.symbolic(ball)
    >>> energy_rate = ca.Function("dE", [view.x, view.parameters], [lie_derivative(ball, "flight", "g*x + v**2/2")])
    >>> float(energy_rate([0.3, -1.7], [9.81, 0.8]))
    0.0
    """
    view = hybrid.symbolic(automaton)
    e = view.expression(mode, expr)
    moving = ca.vertcat(view.t, view.x)
    rate = ca.vertcat(ca.SX(1.0), view.flow(mode))
    # inputs at their value at the instant (view.inputs): the rate of an expression reading an
    # input would need the input's own rate, which no signal is given here
    return view.instant(ca.jtimes(e, moving, rate))


def _with_inputs(automaton, region: Region, strategy):
    """States drawn by ``strategy`` together with the inputs drawn over their ranges (or the
    region's narrower ones)."""
    if not automaton.inputs:
        return strategy
    from hypothesis import strategies as st

    values = st.fixed_dictionaries({u: st.floats(*map(float, region.get(u, bounds)), allow_nan=False)
                                    for u, bounds in automaton.inputs.items()})
    return st.tuples(strategy, values).map(lambda pair: {**pair[0], **pair[1]})


def _box(view, region: Region) -> tuple[list[str], ca.SX, np.ndarray, np.ndarray, dict[str, float]]:
    names = [n for n in region if n in view.continuous]
    # inputs range over their declared ranges (a region may narrow one): the check covers every
    # value the inputs may take, as prove_* does
    inputs = [u for u in view.inputs if u not in names]
    bounds = {**{u: view.automaton.inputs[u] for u in inputs}, **region}
    names = names + inputs
    x = ca.vertcat(*[view.symbols[n] for n in names]) if names else ca.SX(0, 1)
    lower = np.array([bounds[n][0] for n in names], dtype=float)
    upper = np.array([bounds[n][1] for n in names], dtype=float)
    fixed = {n: float(v) for n, v in view.automaton.initial["state"].items() if n not in names}
    for n in region:
        if n in view.discrete:
            fixed[n] = float(region[n][0])  # discrete states are fixed in the optimisation
    return names, x, lower, upper, fixed


def _fix(view, expr: ca.SX, fixed: Mapping[str, float], t: float = 0.0) -> ca.SX:
    """Parameters, the states outside the region and t replaced by numbers."""
    expr = view.numeric(expr)
    syms = [view.symbols[n] for n in fixed] + [view.t]
    vals = [fixed[n] for n in fixed] + [t]
    return ca.substitute(expr, ca.vertcat(*syms), ca.DM(vals))


def _sample_max(margin_fn, strategy, samples: int, seed: int, threshold: float):
    """Hypothesis search for margin > threshold; returns (counterexample or None, worst, worst point, n)."""
    seen = {"worst": -math.inf, "point": None, "n": 0}

    def violates(state):
        value = margin_fn(state)
        seen["n"] += 1
        if math.isfinite(value) and value > seen["worst"]:
            seen["worst"], seen["point"] = value, dict(state)
        return math.isfinite(value) and value > threshold

    try:
        found = find(strategy, violates, settings=settings(max_examples=samples, database=None, derandomize=True,
                                                           deadline=None, suppress_health_check=list(HealthCheck)))
    except NoSuchExample:
        found = None
    return found, seen["worst"], seen["point"], seen["n"]


def _sampled(finding: Finding, margin_of, strategy, samples: int, seed: int, threshold: float, names,
             worst: float, point):
    """Run the sampling search, record its effort and counterexample on the finding, and
    return the worst margin and point over what the optimisation had found and the samples."""
    found, s_worst, s_point, n = _sample_max(margin_of, strategy, samples, seed, threshold)
    finding.effort["samples"] = n
    if s_worst > worst:
        worst, point = s_worst, ({k: s_point[k] for k in names} if s_point else None)
    if found is not None:
        finding.counterexample = {k: float(found[k]) for k in names}
    return worst, point


def check_lyapunov(automaton: hybrid.Automaton, V: Any, region: Region, modes: Sequence[str] | None = None, *,
                   alpha: float = 0.0, equilibrium: Mapping[str, float] | None = None, exclude: float = 1e-3,
                   starts: int = 20, samples: int = 300, seed: int = 0, jumps: bool = True,
                   methods: Sequence[str] = ("nlp", "sampling"), strict: bool | None = None) -> Report:
    """For each mode: V' < 0 (``alpha = 0``) or V' <= -alpha V (``strict=False``: V' <= 0
    when ``alpha = 0``; by default strict exactly when alpha is 0) on ``region`` (name -> (lo, hi)
    for continuous states; the others at their initial value) minus the ball of radius
    ``exclude`` around ``equilibrium`` (default: the origin of the region's states); for each
    transition out of those modes: V(reset(x)) <= V(x) on its guard within the region.

    >>> import hybrid
    >>> stable = hybrid.Automaton("lin", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-x + y", "y": "-x - y"})], [],
    ...                           {"mode": "m", "state": {"x": 1.0, "y": 0.0}})
    >>> check_lyapunov(stable, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, starts=4, samples=50).ok
    True
    """
    view = hybrid.symbolic(automaton)
    names, x, lower, upper, fixed = _box(view, region)
    # the excluded ball is around the equilibrium in the states; the inputs range freely
    around = [n for n in names if n not in view.inputs]
    eq = {n: 0.0 for n in around} if equilibrium is None else {n: float(equilibrium.get(n, 0.0)) for n in around}
    centre = ca.vertcat(*[eq[n] for n in around]) if around else ca.SX(0, 1)
    x_around = ca.vertcat(*[view.symbols[n] for n in around]) if around else ca.SX(0, 1)
    strategy = _with_inputs(automaton, region, states(automaton, {k: v for k, v in region.items()
                                                                 if k not in automaton.inputs}))
    report = Report(f"Lyapunov check of V = {hybrid.expr.to_text(V) if not isinstance(V, str) else V} on "
                    f"'{automaton.name}'")
    chosen = [m for m in (modes or view.modes()) if not view.is_terminal(m)]
    strict = (alpha == 0.0) if strict is None else bool(strict)
    threshold = -TOL if strict else TOL
    for mode in chosen:
        V_m = view.expression(mode, V)
        margin = lie_derivative(automaton, mode, V) + alpha * V_m
        condition = (("V' < 0" if strict else "V' <= 0") if alpha == 0.0 else
                     (f"V' < -{alpha:g} V" if strict else f"V' <= -{alpha:g} V"))
        numeric = _fix(view, margin, fixed)
        away = ca.sumsqr(x_around - centre)
        finding = Finding("flow", f"mode '{mode}': {condition}", "not falsified", method=" + ".join(methods))
        worst, point = -math.inf, None
        if "nlp" in methods and names:
            best, best_x, feasible = maximize(numeric, x, lower, upper, [(away, exclude ** 2, math.inf)], starts, seed)
            finding.effort["starts"] = starts
            finding.effort["converged"] = feasible
            if best_x is not None and best > worst:
                worst, point = best, dict(zip(names, map(float, best_x)))
        if "sampling" in methods:
            fn = ca.Function("margin", [x], [numeric])

            def margin_of(state):
                xv = [state[n] for n in names]
                if sum((state[n] - eq[n]) ** 2 for n in around) < exclude ** 2:
                    return -math.inf
                return float(fn(xv)) if names else float(ca.evalf(numeric))

            worst, point = _sampled(finding, margin_of, strategy, samples, seed, threshold, names, worst, point)
        finding.worst, finding.worst_point = worst, point
        if worst > threshold:
            finding.outcome = "falsified"
            finding.counterexample = finding.counterexample or point
            at = ca.Function("margin", [x], [numeric])([finding.counterexample[n] for n in names]) if names else numeric
            finding.detail = (f"V'{' + alpha V' if alpha else ''} = {float(at):.6g} at the counterexample"
                              + (f" (largest seen: {worst:.6g}, at another point)" if finding.counterexample != point else ""))
        report.findings.append(finding)
        if jumps:
            for tr in view.transitions(mode):
                report.findings.append(_jump(view, tr, V, names, x, lower, upper, fixed, strategy, region,
                                             starts, samples, seed, methods))
    return report


def _conjuncts(node) -> list | None:
    from hybrid.conditions import And, Relation

    if isinstance(node, Relation):
        return [node]
    if isinstance(node, And):
        out = []
        for item in node.items:
            part = _conjuncts(item)
            if part is None:
                return None
            out.extend(part)
        return out
    return None


def _jump(view, tr, V, names, x, lower, upper, fixed, strategy, region, starts, samples, seed, methods) -> Finding:
    V_src = view.expression(tr.source, V)
    V_tgt = view.expression(tr.target, V)
    states_all = view.continuous + view.discrete
    after = ca.substitute(V_tgt, ca.vertcat(*[view.symbols[s] for s in states_all]),
                          ca.vertcat(*[tr.reset[s] for s in states_all]))
    margin = _fix(view, after - V_src, fixed)
    finding = Finding("jump", f"transition '{tr.name}' ({tr.source} -> {tr.target}): V(reset(x)) <= V(x) on its guard",
                      "not falsified", method="")
    worst, point = -math.inf, None
    conjuncts = _conjuncts(tr.guard)
    used = []
    if "nlp" in methods and names and conjuncts is not None:
        cons = []
        for rel in conjuncts:
            g = _fix(view, rel.g, fixed)
            cons.append((g, 0.0, 0.0) if rel.kind == "eq" else (g, -math.inf, 0.0))
        if all(rel.kind in ("le", "lt", "eq") for rel in conjuncts):
            best, best_x, feasible = maximize(margin, x, lower, upper, cons, starts, seed)
            finding.effort.update(starts=starts, converged=feasible)
            used.append("nlp")
            if best_x is not None:
                worst, point = best, dict(zip(names, map(float, best_x)))
    if "sampling" in methods:
        used.append("sampling")
        rels = relations(tr.guard)
        guard_fn = ca.Function("g", [x], [ca.vertcat(*[_fix(view, r.g, fixed) for r in rels]) if rels else ca.SX(0, 1)])
        kinds = RelationKinds([r.kind for r in rels], TOL)
        m_fn = ca.Function("m", [x], [margin])

        def margin_of(state):
            xv = [state[n] for n in names]
            truth = kinds.truth(np.asarray(guard_fn(xv)).reshape(-1))
            return float(m_fn(xv)) if condition_holds(tr.guard, truth) else -math.inf

        worst, point = _sampled(finding, margin_of, strategy, samples, seed, TOL, names, worst, point)
    finding.method = " + ".join(used)
    finding.worst, finding.worst_point = worst, point
    if worst > TOL:
        finding.outcome = "falsified"
        finding.counterexample = finding.counterexample or point
        finding.detail = f"V jumps up by {worst:.6g}"
    elif worst == -math.inf:
        finding.outcome = "not falsified"
        finding.detail = "no state of the region satisfied the guard in the search"
    return finding


def check_invariant(automaton: hybrid.Automaton, mode: str, h: Any, region: Region, *, kind: str = "level",
                    starts: int = 20, seed: int = 0, tol: float = 1e-7) -> Report:
    """Is {h = 0} (``kind="level"``: h' = 0 on h = 0) or {h <= 0} (``kind="sublevel"``:
    h' <= 0 on h = 0) invariant under the mode's flow?  Searched by optimisation on the
    surface h = 0 within the region (the surface has measure zero, so sampling cannot see it)."""
    if kind not in ("level", "sublevel"):
        raise hybrid.ModelError("check_invariant: kind is 'level' or 'sublevel'")
    view = hybrid.symbolic(automaton)
    names, x, lower, upper, fixed = _box(view, region)
    h_expr = _fix(view, view.expression(mode, h), fixed)
    rate = _fix(view, lie_derivative(automaton, mode, h), fixed)
    objective = rate ** 2 if kind == "level" else rate
    best, best_x, feasible = maximize(objective, x, lower, upper, [(h_expr, 0.0, 0.0)], starts, seed)
    what = "h' = 0 on h = 0" if kind == "level" else "h' <= 0 on h = 0"
    finding = Finding("invariance", f"mode '{mode}': {what}", "not falsified", method="nlp",
                      effort={"starts": starts, "converged": feasible})
    report = Report(f"Invariance of {{{'h = 0' if kind == 'level' else 'h <= 0'}}} in '{automaton.name}'", [finding])
    if best_x is None:
        finding.outcome, finding.detail = "skipped", "no start reached the surface h = 0 inside the region"
        return report
    value = math.sqrt(max(best, 0.0)) if kind == "level" else best
    finding.worst = value
    finding.worst_point = dict(zip(names, map(float, best_x)))
    if value > tol:
        finding.outcome = "falsified"
        finding.counterexample = finding.worst_point
        finding.detail = f"{'|h′|' if kind == 'level' else 'h′'} = {value:.6g} on the surface"
    return report
