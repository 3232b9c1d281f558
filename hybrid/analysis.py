"""The analysis of an automaton's text: parsing and validation into the compiled run's index.

Every function of a mode takes the same input vector
``z = [t, continuous states, discrete states, parameters (arrays flattened), inputs,
deadlines]`` so that one numpy buffer feeds them all (hybrid.compile).  An input ``u``
takes three entries, ``(value, slope, start)`` of its signal's current piece, and reads
``value + slope * (t - start)`` (hybrid.signals); a non-urgent transition takes one, the
earliest time its policy lets it fire, and its guard reads ``guard and t >= deadline``.
:func:`analyse` parses every expression once, numbers the modes, transitions and relations
(:class:`Analysis`, :class:`ModeInfo`, :class:`TransitionInfo`); hybrid.compile builds the
CasADi functions on it.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from . import limits
from .errors import ModelError
from .conditions import And, BoolExpr, Relation, relations
from .expr import Scope, parse_condition, parse_number

if TYPE_CHECKING:
    from .model import Automaton


@dataclass
class TransitionInfo:
    """One concrete transition (a family is expanded to one per index)."""

    number: int               # position among all concrete transitions
    template: int             # position in automaton.transitions
    family_index: int | None
    name: str
    source: str
    target: str
    priority: int
    guard: BoolExpr           # as compiled: a may transition's includes ``t >= deadline``
    reset: ca.SX              # new values of all states (continuous then discrete)
    urgent: bool = True
    written: BoolExpr | None = None  # the guard as the model writes it


@dataclass
class ModeInfo:
    name: str
    number: int
    terminal: bool
    flow: ca.SX               # derivatives of the continuous states
    outputs: dict[str, ca.SX]
    invariant: BoolExpr | None
    transitions: list[TransitionInfo]
    relations: list[Relation] = field(default_factory=list)
    # positions in ``relations`` of the record-only events' zero-crossing functions
    event_relations: list[int] = field(default_factory=list)
    event_specs: list = field(default_factory=list)      # hybrid.Event, in event_relations order
    event_atoms: list[Relation] = field(default_factory=list)
    output_arrays: dict[str, list[ca.SX]] = field(default_factory=dict)
    scope: Scope | None = None
    # id(relation atom of the invariant or a guard) -> its position in ``relations`` (atoms of
    # different guards with the same kind and g share one position)
    atom_index: dict[int, int] = field(default_factory=dict)


@dataclass
class Analysis:
    z: ca.SX                  # the input vector of every compiled function
    names: list[str]          # names of z's entries
    n_continuous: int
    n_discrete: int
    param_slices: dict[str, slice]
    modes: dict[str, ModeInfo]
    transitions: list[TransitionInfo]
    #: parameter arrays used as lookup-table grids (the automaton checks they increase)
    table_grids: frozenset = frozenset()
    #: input name -> position in z of its (value, slope, start)
    input_slots: dict = field(default_factory=dict)
    #: number of a concrete non-urgent transition -> position in z of its deadline
    deadline_slots: dict = field(default_factory=dict)

    @functools.cached_property
    def parameters_end(self) -> int:
        """Where the parameters end in z (inputs and deadlines follow); remembered (a CasADi
        shape costs microseconds, and every run asks)."""
        return self.z.shape[0] - 3 * len(self.input_slots) - len(self.deadline_slots)


def analyse(automaton: "Automaton", reverse: bool = False) -> Analysis:
    """Parse every expression of the automaton; raises ModelError on any problem.

    ``reverse=True`` builds the time-reversed automaton for backward runs: z[0] is
    tau = -t, every expression reads t = -tau, and the flows are negated."""
    tau = ca.SX.sym("t")
    t = -tau if reverse else tau
    state_syms = {s: ca.SX.sym(s) for s in automaton.states}
    discrete_syms = {s: ca.SX.sym(s) for s in automaton.discrete}
    scalar_params: dict[str, ca.SX] = {}
    arrays: dict[str, list[ca.SX]] = {}
    param_slices: dict[str, slice] = {}
    z_parts = [tau, *state_syms.values(), *discrete_syms.values()]
    names = ["t", *state_syms, *discrete_syms]
    for pname, value in automaton.params.items():
        start = len(z_parts)
        if isinstance(value, tuple):
            arrays[pname] = [ca.SX.sym(f"{pname}[{k}]") for k in range(len(value))]
            z_parts.extend(arrays[pname])
            names.extend(f"{pname}[{k}]" for k in range(len(value)))
        else:
            scalar_params[pname] = ca.SX.sym(pname)
            z_parts.append(scalar_params[pname])
            names.append(pname)
        param_slices[pname] = slice(start, len(z_parts))
    inputs: dict[str, ca.SX] = {}
    input_slots: dict[str, int] = {}
    for uname in automaton.inputs:
        value, slope, begin = ca.SX.sym(uname), ca.SX.sym(f"{uname}.slope"), ca.SX.sym(f"{uname}.start")
        input_slots[uname] = len(z_parts)
        z_parts.extend((value, slope, begin))
        names.extend((uname, f"{uname}.slope", f"{uname}.start"))
        inputs[uname] = value + slope * (t - begin)
    # One deadline per concrete may transition (a family's members are chosen one by one),
    # keyed by its number among the concrete transitions (the order of the loop below).
    deadlines: dict[int, ca.SX] = {}
    deadline_slots: dict[int, int] = {}
    number = 0
    for tr in automaton.transitions:
        for _ in _members(automaton, tr):
            if not tr.urgent:
                deadlines[number] = ca.SX.sym(f"deadline[{number}]")
                deadline_slots[number] = len(z_parts)
                z_parts.append(deadlines[number])
                names.append(f"deadline[{number}]")
            number += 1
    z = ca.vertcat(*z_parts)
    base = {"t": t, **state_syms, **discrete_syms, **scalar_params, **inputs}
    all_states = list(automaton.states) + list(automaton.discrete)
    current = {**state_syms, **discrete_syms}

    modes: dict[str, ModeInfo] = {}
    grids: set[str] = set()  # filled by the parser as it meets interp/interp2
    for number, mode in enumerate(automaton.modes):
        where = f"mode '{mode.name}'"
        scope = Scope(names=dict(base), arrays=dict(arrays), grids=grids)
        outputs: dict[str, ca.SX] = {}
        output_arrays: dict[str, list[ca.SX]] = {}
        for oname in _output_order(mode, where):
            text = mode.outputs[oname]
            if isinstance(text, str):
                outputs[oname] = parse_number(text, scope, f"{where}, output '{oname}'")
                scope.names[oname] = outputs[oname]
                continue
            (index, over), = text["foreach"].items()
            if index in scope.names or index in scope.arrays:
                raise ModelError(f"{where}, output '{oname}': foreach index '{index}' clashes with another name")
            if isinstance(over, str) and (over not in automaton.params or not isinstance(automaton.params[over], tuple)):
                raise ModelError(f"{where}, output '{oname}': foreach '{index}' ranges over '{over}', "
                                 "which is not a parameter array")
            count = _family_size(automaton, over)
            elements = []
            for k in range(count):
                scope.names[index] = ca.SX(float(k))
                elements.append(parse_number(text["value"], scope, f"{where}, output '{oname}[{k}]'"))
            scope.names.pop(index, None)
            output_arrays[oname] = elements
            scope.arrays[oname] = elements
        flow = [parse_number(mode.flow[s], scope, f"{where}, flow of '{s}'") if s in mode.flow else ca.SX(0.0)
                for s in automaton.states]
        if reverse:
            flow = [-f for f in flow]
        invariant = None
        if mode.invariant is not None:
            invariant = parse_condition(mode.invariant, scope, f"{where}, invariant")
        event_specs = list(mode.events) + list(automaton.events)
        event_atoms = []
        for spec in event_specs:
            g = parse_number(spec.expr, scope, f"{where}, event '{spec.name}'")
            event_atoms.append(Relation(g, "eq", spec.name, g == 0, ca.fabs(g)))
        modes[mode.name] = ModeInfo(mode.name, number, mode.terminal, ca.vertcat(*flow) if flow else ca.SX(0, 1),
                                    outputs, invariant, [], output_arrays=output_arrays, scope=scope,
                                    event_specs=event_specs, event_atoms=event_atoms)

    transitions: list[TransitionInfo] = []
    for template, tr in enumerate(automaton.transitions):
        source = modes[tr.source]
        index_name = next(iter(tr.foreach)) if tr.foreach is not None else None
        for k in _members(automaton, tr):
            scope = Scope(names=dict(base), arrays={**arrays, **source.output_arrays}, grids=grids)
            scope.names.update(source.outputs)
            label = tr.name if k is None else f"{tr.name}[{k}]"
            if k is not None:
                scope.names[index_name] = ca.SX(float(k))
            where = f"transition '{label}'"
            guard = written = parse_condition(tr.guard, scope, f"{where}, guard")
            if len(transitions) in deadlines:
                # A may transition: the policy's deadline is one more relation of its guard, located
                # like any other (hybrid.signals does the same for inputs' pieces).
                when = deadlines[len(transitions)]
                guard = And((guard, Relation(when - t, "le", f"t >= deadline of '{tr.name}'", t >= when,
                                             ca.fabs(t) + ca.fabs(when))))
            new_values = []
            for s in all_states:
                if s in tr.reset:
                    new_values.append(parse_number(tr.reset[s], scope, f"{where}, reset of '{s}'"))
                else:
                    new_values.append(current[s])
            info = TransitionInfo(len(transitions), template, k, label, tr.source, tr.target, tr.priority,
                                  guard, ca.vertcat(*new_values) if new_values else ca.SX(0, 1), tr.urgent, written)
            transitions.append(info)
            source.transitions.append(info)

    for info in modes.values():
        conditions = ([info.invariant] if info.invariant is not None else []) + [tr.guard for tr in info.transitions]
        info.relations, info.atom_index = _distinct_relations([rel for cond in conditions for rel in relations(cond)], z)
        # Events are never shared with guards: their crossings are recorded, not decided on.
        info.event_relations = list(range(len(info.relations), len(info.relations) + len(info.event_atoms)))
        info.relations += info.event_atoms
        if len(info.relations) > limits.MAX_RELATIONS:
            raise ModelError(f"mode '{info.name}': {len(info.relations)} distinct relations in its guards, invariant "
                             f"and events, more than the {limits.MAX_RELATIONS} a mode may have (hybrid.limits)")

    return Analysis(z, names, len(state_syms), len(discrete_syms), param_slices, modes, transitions,
                    frozenset(grids), input_slots, deadline_slots)


def _family_size(automaton: "Automaton", over: str | int) -> int:
    """The members of a family ranging over the parameter array ``over`` (or 0..over-1)."""
    return len(automaton.params[over]) if isinstance(over, str) else int(over)


def _members(automaton: "Automaton", tr) -> list[int | None]:
    """The family indices of a transition, in order ([None]: not a family)."""
    if tr.foreach is None:
        return [None]
    (_, over), = tr.foreach.items()
    return list(range(_family_size(automaton, over)))


def _output_order(mode, where: str) -> list[str]:
    """The outputs in an order where each comes after those it uses (declaration
    order among independent ones), so that a file's key order does not matter."""
    import ast

    import networkx as nx

    from .grammar import parse_expression

    graph = nx.DiGraph()
    graph.add_nodes_from(mode.outputs)
    for name, value in mode.outputs.items():
        text = value if isinstance(value, str) else value["value"]
        try:
            tree = parse_expression(text.strip(), where)
        except ModelError:
            continue  # reported with its column when the output is parsed
        used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        graph.add_edges_from((other, name) for other in used if other in mode.outputs and other != name)
    try:
        position = {name: k for k, name in enumerate(mode.outputs)}
        return list(nx.lexicographical_topological_sort(graph, key=position.get))
    except nx.NetworkXUnfeasible:
        cycle = " -> ".join(a for a, _ in nx.find_cycle(graph))
        raise ModelError(f"{where}, outputs: they depend on each other in a cycle ({cycle})") from None


def parameter_vector(automaton: "Automaton", overrides: dict[str, Any] | None = None) -> np.ndarray:
    """The parameter part of z, from the automaton's values and optional overrides."""
    values = dict(automaton.params)
    for key, value in (overrides or {}).items():
        if key not in values:
            raise ModelError(f"params: unknown parameter '{key}' (known: {', '.join(values) or 'none'})")
        from .validate import param_value
        new = param_value(key, value)
        if isinstance(new, tuple) != isinstance(values[key], tuple) or (
                isinstance(new, tuple) and len(new) != len(values[key])):
            raise ModelError(f"params: '{key}' must keep its shape (use automaton.with_params to change an array's length)")
        values[key] = new
    out = []
    for key in automaton.params:
        value = values[key]
        out.extend(value if isinstance(value, tuple) else (value,))
    return np.asarray(out, dtype=float)


def relation_key(rel: Relation) -> tuple[str, str]:
    """What makes two relation atoms one: the kind and the exact expression graph.
    ``str(g)`` is no key: CasADi prints constants to about six digits, so
    ``u >= 100.0001`` and ``u >= 100.0004`` would print alike.  CasADi's own
    serialisation keeps every constant to the bit (and the symbols by name, which
    are unique within an automaton)."""
    return rel.kind, rel.g.serialize()


def _distinct_relations(atoms: list[Relation], z: ca.SX) -> tuple[list[Relation], dict[int, int]]:
    """The distinct relations among ``atoms`` (first appearance order) and id(atom) ->
    position.  Two atoms are one when their kind and g are the same expression
    (:func:`relation_key`).  Serialising every g is quadratic in a family's size (each g
    holds the mode's shared outputs: 27 of the 48 s a 100-obstacle navigation model took
    to build), so candidates are found by g's values at two random points, exactly, and
    only atoms whose values agree are compared by their serialisation."""
    objects = list({id(r): r for r in atoms}.values())
    if not objects:
        return [], {}
    values = ca.Function("fingerprint", [z], [ca.vertcat(*[r.g for r in objects])])
    rng = np.random.default_rng(0)
    prints = np.hstack([np.asarray(values(rng.uniform(0.3, 1.7, z.shape[0]))) for _ in range(2)])
    distinct: list[Relation] = []
    index: dict[int, int] = {}
    buckets: dict[tuple, list[int]] = {}
    serialised: dict[int, tuple[str, str]] = {}

    def key_of(position: int) -> tuple[str, str]:
        if position not in serialised:
            serialised[position] = relation_key(distinct[position])
        return serialised[position]

    for rel, row in zip(objects, prints):
        # a g not finite at the random points (a log, a sqrt) is bucketed by its serialisation
        bucket = (rel.kind, tuple(row)) if np.all(np.isfinite(row)) else relation_key(rel)
        same = None
        for position in buckets.get(bucket, ()):
            other = distinct[position]
            # One text parsed twice in one scope (a family's shared atom) gives graphs equal down
            # to the shared nodes it names, which a comparison to a small depth sees.
            if ca.is_equal(other.g, rel.g, 0) or (other.text == rel.text and ca.is_equal(other.g, rel.g, 32)) \
                    or key_of(position) == relation_key(rel):
                same = position
                break
        if same is None:
            same = len(distinct)
            distinct.append(rel)
            buckets.setdefault(bucket, []).append(same)
        index[id(rel)] = same
    return distinct, index
