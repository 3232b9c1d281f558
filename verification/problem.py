"""Conditions of a proof as interval problems: V, h, the flow and the resets of a model,
with the condition's region and domain, compiled to the tapes the branch and bound
(:mod:`verification.boxes`) evaluates (``build_problem``), and the plain floating-point
checks that confirm a counterexample.  Shared by the search (:mod:`verification.prove`) and
the independent checker (:mod:`verification.certificate`); docs/verification.md, "Proofs".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

import hybrid
from hybrid.conditions import And, Const, IfElse, Not, Or, Relation, condition_holds, relations

from .boxes import Problem
from .intervals import polynomial_terms
from .derivatives import TapeBuilder, jacobian_tape, to_casadi
from .tape import Tape, compile_tape, derivative, polynomial

def _tree(node, index: dict[int, int]):
    if isinstance(node, Relation):
        return ("rel", index[id(node)], node.kind)
    if isinstance(node, And):
        return ("and", [_tree(i, index) for i in node.items])
    if isinstance(node, Or):
        return ("or", [_tree(i, index) for i in node.items])
    if isinstance(node, Not):
        return ("not", _tree(node.item, index))
    if isinstance(node, IfElse):
        return ("if", _tree(node.cond, index), _tree(node.then, index), _tree(node.other, index))
    if isinstance(node, Const):
        return ("const", bool(node.value))
    raise hybrid.ModelError(f"cannot use {type(node).__name__} in a proof's domain")


def _conjunction(parts: list) -> Any:
    parts = [p for p in parts if p is not None]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def region_bounds(view, region: Mapping[str, Sequence[float]]) -> tuple[list[str], list[float], list[float]]:
    if not isinstance(region, Mapping) or not region:
        raise hybrid.ModelError("region: expected a mapping NAME -> (low, high) with at least one state")
    allowed = ["t"] + view.continuous + view.discrete + list(view.inputs)
    names, lower, upper = [], [], []
    for name, bounds in region.items():
        if name not in allowed:
            raise hybrid.ModelError(f"region: '{name}' is not a state or t of '{view.automaton.name}' "
                                    f"(states: {', '.join(allowed[1:])})")
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise hybrid.ModelError(f"region: '{name}' needs (low, high), got {bounds!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise hybrid.ModelError(f"region: '{name}' = ({lo}, {hi}) is unbounded; a proof covers bounded boxes only")
        if lo > hi:
            raise hybrid.ModelError(f"region: '{name}' has low {lo} above high {hi}")
        names.append(name)
        lower.append(lo)
        upper.append(hi)
    # An input the region does not narrow ranges over its whole declared range: a claim
    # about the automaton holds for every value its inputs may take.
    for name, (lo, hi) in view.automaton.inputs.items():
        if name not in names:
            names.append(name)
            lower.append(lo)
            upper.append(hi)
    return names, lower, upper


def _fixed(view, names: Sequence[str]) -> dict[str, float]:
    """Values of the states (and t) outside the region: their initial values, t = 0."""
    fixed = {n: float(v) for n, v in view.automaton.initial["state"].items() if n not in names}
    if "t" not in names:
        fixed["t"] = 0.0
    return fixed


@dataclass
class CompiledCondition:
    """A condition compiled: the problem for the search, the box symbols, and CasADi
    expressions of exactly what the margin's and the domain's tapes compute (for the
    plain floating-point check of a counterexample), with the domain condition."""

    problem: Problem
    xs: list
    margin: ca.SX
    domain: Any
    domain_g: list


class _TapeWriter:
    """Writes a condition's tapes over the box's states, from the model's own
    expressions: the parameters and the states held fixed enter as constants of the tape
    (CasADi's substitution would fold them into other constants), and V' or h' is the
    exact directional derivative along the flow (:mod:`verification.derivatives`)."""

    def __init__(self, view, names: list[str], fixed: Mapping[str, float]) -> None:
        self.view = view
        self.all_names = ["t"] + view.continuous + view.discrete
        self.symbols = [view.symbols[n] for n in self.all_names] + \
                       [view.parameters[k] for k in range(view.parameters.numel())]
        self.builder = TapeBuilder(len(names))
        b = self.builder
        self.args = [b.input(names.index(n)) if n in names else b.const(fixed.get(n, math.nan))
                     for n in self.all_names] + [b.const(float(v)) for v in view.parameter_values]
        # An input is its value, a box dimension, at every instant: its piece's slope and start
        # (hybrid.signals) are 0 here, and no margin may differentiate it (build_problem refuses).
        z = view._analysis.z
        for name, slot in view._analysis.input_slots.items():
            self.symbols += [z[slot], z[slot + 1], z[slot + 2]]
            self.args += [b.input(names.index(name)), b.const(0.0), b.const(0.0)]

    def tape(self, exprs: Sequence[ca.SX], extra: Sequence[ca.SX] = ()) -> Tape:
        return compile_tape(self.symbols + list(extra), list(exprs))

    def inline(self, exprs, extra=(), extra_args=(), args=None) -> list[int]:
        return self.builder.inline(self.tape(exprs, extra), list(args or self.args) + list(extra_args))

    def rate(self, mode: str, expr: ca.SX) -> int:
        """The register of d expr/dt along the mode's flow (explicit time included)."""
        b = self.builder
        flow = self.view.flow(mode)
        velocity = self.inline([flow[k] for k in range(flow.numel())])
        n_cont = len(self.view.continuous)
        seeds = [b.const(1.0)] + velocity + [None] * (len(self.args) - 1 - n_cont)
        (_,), (rate,) = b.jvp(self.tape([expr]), self.args, seeds)
        return b.const(0.0) if rate is None else rate

    def finish(self, outputs: Sequence[int]) -> Tape:
        return self.builder.finish(outputs)


def build_problem(view, spec: Mapping[str, Any]) -> CompiledCondition:
    """A condition's spec (what a certificate records) -> the problem to certify, with its
    box symbols and float-evaluable margin and domain.  This, :mod:`verification.tape` and
    :mod:`verification.derivatives` are all the search and the checker share."""
    names, lower, upper = region_bounds(view, spec["region"])
    fixed = _fixed(view, names)
    xs = [view.symbols[n] for n in names]
    kind = spec["kind"]
    domain_parts = []
    writer = _TapeWriter(view, names, fixed)
    where_mode = spec.get("mode") or spec.get("source")
    if spec.get("where"):
        domain_parts.append(view.condition(where_mode, spec["where"]))
    placeholder = ca.SX.sym("placeholder")
    if kind in ("lyapunov-flow", "invariant-flow"):
        mode = spec["mode"]
        target = spec.get("V") if kind == "lyapunov-flow" else spec["h"]
        value = view.expression(mode, target)
        _no_inputs(view, value, spec)
        if kind == "lyapunov-flow":
            alpha = float(spec.get("alpha", 0.0))
            if not math.isfinite(alpha):
                raise hybrid.ModelError(f"{spec.get('subject', 'condition')}: alpha must be a finite number, got {alpha}")
            of_rate = placeholder + alpha * value
        else:
            h = value
            delta = float(spec.get("delta", 0.0))
            style = spec["style"]
            if style == "sublevel":
                of_rate = placeholder
                domain_parts.append(view.condition(mode, f"({target}) == 0" if delta == 0.0 else
                                                   f"({target}) >= 0 and ({target}) <= {delta!r}"))
            elif style == "level":
                bound = float(spec.get("rate", delta))
                of_rate = ca.fabs(placeholder) - bound
                domain_parts.append(view.condition(mode, f"abs({target}) <= {delta!r}"))
            else:  # attractive
                of_rate = h * placeholder
                domain_parts.append(view.condition(mode, f"abs({target}) >= {delta!r} and "
                                                   f"abs({target}) <= {float(spec['band'])!r}"))
            invariant = view.invariant(mode)
            # the flow never continues where an urgent guard holds; it may where a may transition's does
            guards = [tr.guard for tr in view.transitions(mode) if tr.urgent]
            domain_parts.append(invariant)
            if guards:
                domain_parts.append(Not(guards[0] if len(guards) == 1 else Or(tuple(guards))))
        margin_register = writer.inline([of_rate], [placeholder], [writer.rate(mode, value)])[0]
    else:  # a jump: lyapunov-jump or invariant-jump
        tr = _transition(view, spec)
        states = view.continuous + view.discrete
        target = spec.get("V") if kind == "lyapunov-jump" else spec["h"]
        before = view.expression(tr.source, target)
        after_of_state = view.expression(tr.target, target)
        domain_parts.append(tr.guard)
        if kind == "lyapunov-jump":
            of_after = placeholder - before
        else:
            delta = float(spec.get("delta", 0.0))
            if spec["style"] == "sublevel":
                of_after = placeholder
                domain_parts.append(view.condition(tr.source, f"({target}) <= 0"))
            else:
                of_after = ca.fabs(placeholder) - delta
                domain_parts.append(view.condition(tr.source, f"abs({target}) <= {delta!r}"))
        reset = writer.inline([tr.reset[s] for s in states])
        after_args = [writer.args[0]] + reset + writer.args[1 + len(states):]
        after_register = writer.inline([after_of_state], args=after_args)[0]
        margin_register = writer.inline([of_after], [placeholder], [after_register])[0]
    margin_tape = writer.finish([margin_register])
    domain = _conjunction(domain_parts)
    tree, domain_tape = None, None
    if domain is not None:
        rels = relations(domain)
        tree = _tree(domain, {id(r): k for k, r in enumerate(rels)})
        if rels:
            domain_writer = _TapeWriter(view, names, fixed)
            domain_tape = domain_writer.finish(domain_writer.inline([r.g for r in rels]))
        else:
            tree = ("const", bool(condition_holds(domain, [])))
    gradient = jacobian_tape(margin_tape)
    problem = Problem(names, lower, upper, margin_tape, gradient, bool(spec.get("strict", True)),
                      hessian=jacobian_tape(gradient), domain=domain_tape, tree=tree)
    poly = polynomial(problem.margin)
    if poly is not None:
        problem.poly = polynomial_terms(poly)
        problem.poly_gradient = [polynomial_terms(derivative(poly, d)) for d in range(len(xs))]
    centre = spec.get("equilibrium")
    if spec.get("exclude", 0.0) and centre is not None:
        problem.ball = ([float(centre.get(n, 0.0)) for n in names], float(spec["exclude"]))
    x = ca.vertcat(*xs)
    gs = to_casadi(domain_tape, x) if domain_tape is not None else []
    return CompiledCondition(problem, xs, to_casadi(margin_tape, x)[0], domain, gs)


def _no_inputs(view, value: ca.SX, spec) -> None:
    read = [u for u, sym in view.inputs.items() if ca.depends_on(value, sym)]
    if read:
        raise hybrid.ModelError(f"{spec.get('subject', 'condition')}: it reads the input(s) {', '.join(read)}; a "
                                "certificate along the flow cannot bound how fast an input changes (write V or h "
                                "over the states only)")


def _transition(view, spec):
    transitions = view.transitions()
    k = int(spec["transition"])
    if not 0 <= k < len(transitions) or transitions[k].name != spec["name"]:
        raise hybrid.ModelError(f"{spec['subject']}: transition {k} ('{spec['name']}') is not in the model")
    return transitions[k]


def float_check(compiled: CompiledCondition):
    """(margin, domain holds) at a point in plain floating point, relations exactly."""
    x = ca.vertcat(*compiled.xs)
    margin_fn = ca.Function("margin", [x], [compiled.margin])
    g_fn = ca.Function("domain", [x], [ca.vertcat(*compiled.domain_g)]) if compiled.domain_g else None
    kinds = [r.kind for r in relations(compiled.domain)] if compiled.domain is not None else []

    def check(point):
        value = float(margin_fn(point))
        if compiled.domain is None:
            return value, True
        g = np.asarray(g_fn(point)).reshape(-1) if g_fn is not None else np.zeros(0)
        truth = [(v <= 0) if k == "le" else (v < 0) if k == "lt" else (v == 0) if k == "eq" else (v != 0)
                 for v, k in zip(g, kinds)]
        return value, condition_holds(compiled.domain, truth)

    return check


def surface_of(compiled: CompiledCondition):
    """The domain's equality relations' g at a point, or None when it has none."""
    if compiled.domain is None:
        return None
    eqs = [g for g, r in zip(compiled.domain_g, relations(compiled.domain)) if r.kind == "eq"]
    if not eqs:
        return None
    fn = ca.Function("surface", [ca.vertcat(*compiled.xs)], [ca.vertcat(*eqs)])
    return lambda point: [float(v) for v in np.asarray(fn(point)).reshape(-1)]
