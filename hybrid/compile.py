"""From an automaton's text to CasADi: parsing (validation) and compiled functions.

Every function of a mode takes the same input vector
``z = [t, continuous states, discrete states, parameters (arrays flattened), inputs,
deadlines]`` so that one numpy buffer feeds them all through CasADi's ``Function.buffer()``
interface (about a microsecond a call, against ~50 us for a plain call with
numpy arguments, which would dominate the simulation).  An input ``u`` takes three
entries, ``(value, slope, start)`` of its signal's current piece, and reads
``value + slope * (t - start)`` (hybrid.signals); a non-urgent transition takes one, the
earliest time its policy lets it fire, and its guard reads ``guard and t >= deadline``.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from . import crossing
from . import limits
from .errors import ModelError
from .expr import And, BoolExpr, IfElse, Not, Or, Relation, Scope, parse_condition, parse_number, relations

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
    # id(relation atom of the invariant or a guard) -> its position in ``relations``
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

    @property
    def parameters_end(self) -> int:
        """Where the parameters end in z (inputs and deadlines follow)."""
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


def parameter_vector(automaton: "Automaton", analysis: Analysis, overrides: dict[str, Any] | None = None) -> np.ndarray:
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


#: Points of the in-step scan at simulate's default event_samples (4 interior points and the ends).
DEFAULT_SCAN_POINTS = 6


class Compiled:
    """CasADi Functions of an automaton, built once and cached on it."""

    def __init__(self, analysis: Analysis) -> None:
        self.analysis = analysis
        z = analysis.z
        self.flow: dict[str, ca.Function] = {}
        # (z, [event_tol, rtol, atol]) -> [g; dg/dt; d2g/dt2; d3g/dt3; scale; noise; truth] of the mode's relations (hybrid.crossing)
        self.relation_state: dict[str, ca.Function] = {}
        self.relation_values: dict[str, ca.Function] = {}
        self.condition_sets: dict[str, crossing.Conditions] = {}
        self.step_state: dict[str, ca.Function] = {}
        self.step_check: dict[str, ca.Function] = {}
        # truth of the relations (0/1) -> [every outgoing guard..., invariant]
        self.conditions: dict[str, ca.Function] = {}
        # Relation k -> a relation whose g is -g_k (e.g. invariant x <= c and guard x >= c),
        # whose crossings are therefore the same and are located once.
        self.negated: dict[str, dict[int, int]] = {}
        self._scans: dict[tuple[str, int], ca.Function] = {}
        self._flagged: dict[str, ca.Function] = {}
        self._jacobians: dict[str, ca.Function] = {}
        self.outputs: dict[str, ca.Function] = {}
        n_c = analysis.n_continuous
        # (z[1:1] of a 1 x 1 z is not empty in CasADi: a model without continuous states has time alone)
        moving = ca.vertcat(z[0], z[1:1 + n_c]) if n_c else z[0]
        tols = ca.SX.sym("tols", 3)  # event_tol, rtol, atol
        for name, info in analysis.modes.items():
            self.flow[name] = ca.Function(f"flow_{info.number}", [z], [ca.cse(info.flow)])
            # Per relation: value, first and second time derivatives along the flow (Jacobian-
            # vector products), and scale; the tests of hybrid.crossing need all four.
            if info.relations:
                along = ca.vertcat(ca.SX(1.0), info.flow)
                rel = ca.vertcat(*[r.g for r in info.relations])
                rate = ca.jtimes(rel, moving, along)
                curvature = ca.jtimes(rate, moving, along)
                scale = ca.vertcat(*[r.scale if r.scale is not None else ca.fabs(r.g) for r in info.relations])
                kinds = crossing._Kinds([r.kind for r in info.relations])
                # How well the solver knows g: rtol of its scale, atol through its state gradient.
                gradient = ca.sum2(ca.fabs(ca.jacobian(rel, z[1:1 + n_c]))) if n_c else ca.SX.zeros(rel.shape)
                noise = tols[1] * scale + tols[2] * gradient
                truth = kinds.truth(rel, crossing.tolerance(z[0], rate, scale, tols[0]))
                m = len(info.relations)
                if m <= crossing.FULL_CSE_RELATIONS:
                    # One common-subexpression pass over the whole state; the per-step check's
                    # reduced state is cut from its result and so shares its nodes.
                    jerk = ca.jtimes(curvature, moving, along)
                    state = ca.cse(ca.vertcat(rel, rate, curvature, jerk, scale, noise, truth))
                    rows = [state[k * m:(k + 1) * m] for k in range(7)]
                    reduced = ca.vertcat(rows[0], rows[1], rows[2], rows[4], rows[6])
                else:
                    # A large mode: the pass over what the per-step check needs (the hot path) only,
                    # the scan's third derivative built on its result.  The pass over the whole state
                    # cost twice as much (2 of a 100-obstacle navigation model's 3.6 s of compiling)
                    # for 30 % fewer instructions in the scans (about 8 % of a run).
                    reduced = ca.cse(ca.vertcat(rel, rate, curvature, scale, truth))
                    rows = [reduced[k * m:(k + 1) * m] for k in range(5)]
                    jerk = ca.jtimes(rows[2], moving, along)
                    state = ca.vertcat(rows[0], rows[1], rows[2], jerk, rows[3], noise, rows[4])
            else:
                state = reduced = ca.SX(0, 1)
            self.relation_state[name] = ca.Function(f"relation_state_{info.number}", [z, tols], [state])
            # The values alone, for the root finder's iterations (hybrid.locate).
            values = ca.vertcat(*[r.g for r in info.relations]) if info.relations else ca.SX(0, 1)
            self.relation_values[name] = ca.Function(f"relation_values_{info.number}", [z], [ca.cse(values)])
            # What the per-step check needs (no third derivative, no noise: half the work).
            self.step_state[name] = ca.Function(f"step_state_{info.number}", [z, tols], [reduced])
            self.condition_sets[name] = crossing.Conditions(info.relations, relation_index(info),
                                                            [tr.guard for tr in info.transitions], info.invariant,
                                                            info.event_relations)
            self.step_check[name] = crossing.step_check(self.step_state[name], self.condition_sets[name],
                                                        z.shape[0], n_c)
            self.negated[name] = _negated_pairs(info.relations, z)
            self.conditions[name] = _conditions(info)
            out = ca.vertcat(*info.outputs.values()) if info.outputs else ca.SX(0, 1)
            self.outputs[name] = ca.Function(f"outputs_{info.number}", [z], [ca.cse(out)])
        self._resets: dict[int, ca.Function] = {}
        self._native: NativeView | None = None

    def native(self) -> "NativeView":
        """This automaton's per-step functions as machine code (hybrid.native; built once,
        cached on disk); raises hybrid.native.NativeUnavailable where no compiler works."""
        if self._native is None:
            from .native import native

            kinds = ("flow", "step_check", "relation_state", "step_state", "relation_values", "conditions")
            functions = {f"{kind}:{mode}": densified(getattr(self, kind)[mode]) for kind in kinds for mode in self.flow}
            # (The scan of a mode of few relations stays on the virtual machine: compiled, one flat
            # function over all its points, it tripled the compile time of the ball (to 2 s) for 3 %
            # of its run; a 10-obstacle navigation model's took 2 minutes.)
            points = DEFAULT_SCAN_POINTS
            # A mode of many relations: its scan maps the relation state (compiled above) over the
            # points and one interval's tests over the intervals; the tests are compiled alone.
            functions.update({f"scan_interval:{mode}": crossing.scan_interval(self.relation_state[mode],
                                                                             self.condition_sets[mode])
                              for mode in self.flow if crossing.split(len(self.analysis.modes[mode].relations))})
            built, library, symbols = native(functions)
            self._native = NativeView(self, {kind: {mode: built[f"{kind}:{mode}"] for mode in self.flow}
                                             for kind in kinds}, library, symbols)
            self._native.scans = {(mode, points): built[f"step_scan:{mode}"] for mode in self.flow
                                  if f"step_scan:{mode}" in built}
            self._native.intervals = {mode: built[f"scan_interval:{mode}"] for mode in self.flow
                                      if f"scan_interval:{mode}" in built}
        return self._native

    def reset(self, number: int) -> ca.Function:
        """The reset of transition ``number`` (built on its first jump: a family of 10,000
        transitions spent 6 of its 20 s of building on resets a run never takes)."""
        if number not in self._resets:
            tr = self.analysis.transitions[number]
            self._resets[number] = ca.Function(f"reset_{tr.number}", [self.analysis.z], [ca.cse(tr.reset)])
        return self._resets[number]


    def flow_jacobian(self, mode: str) -> ca.Function:
        """d(flow)/d(continuous states) of a mode, for implicit solvers (built on first use:
        explicit methods never need it)."""
        if mode not in self._jacobians:
            info, n_c, z = self.analysis.modes[mode], self.analysis.n_continuous, self.analysis.z
            jacobian = ca.jacobian(info.flow, z[1:1 + n_c]) if n_c else ca.SX(0, 0)
            self._jacobians[mode] = ca.Function(f"flow_jacobian_{info.number}", [z], [ca.cse(ca.densify(jacobian))])
        return self._jacobians[mode]

    def step_flagged(self, mode: str) -> ca.Function:
        """The tests of a flagged step (hybrid.crossing.step_flagged; built on first use)."""
        if mode not in self._flagged:
            self._flagged[mode] = crossing.step_flagged(self.condition_sets[mode], self.analysis.z.shape[0])
        return self._flagged[mode]

    def step_scan(self, mode: str, points: int) -> ca.Function:
        """The in-step scan of a mode's relations on ``points`` points (built on first use)."""
        key = (mode, points)
        if key not in self._scans:
            self._scans[key] = crossing.step_scan(self.relation_state[mode], self.condition_sets[mode],
                                                  self.analysis.z.shape[0], points)
        return self._scans[key]


class NativeView:
    """A :class:`Compiled` whose per-step functions are machine code; everything else (the
    scans, resets and Jacobians built on first use) is the Compiled's own."""

    def __init__(self, comp: Compiled, functions: dict[str, dict[str, ca.Function]], library, symbols) -> None:
        self._comp = comp
        # the library file and each function's symbol in it ("kind:mode"), for hybrid.stepper
        self.library, self.symbols = library, symbols
        self.scans: dict = {}
        self.intervals: dict = {}
        self._mapped: dict = {}
        for kind, by_mode in functions.items():
            setattr(self, kind, by_mode)

    def __getattr__(self, name: str):
        return getattr(self._comp, name)

    def step_scan(self, mode: str, points: int) -> ca.Function:
        """The compiled scan on the default number of points; in a mode of many relations the
        scan of compiled relation states and tests; else the Compiled's own."""
        if (mode, points) in self.scans:
            return self.scans[mode, points]
        if mode in self.intervals:
            key = (mode, points)
            if key not in self._mapped:
                self._mapped[key] = crossing.step_scan(self.relation_state[mode], self.condition_sets[mode],
                                                       self.analysis.z.shape[0], points, self.intervals[mode])
            return self._mapped[key]
        return self._comp.step_scan(mode, points)


def relation_index(info: ModeInfo) -> dict[int, int]:
    """id(relation atom) -> its position among the mode's relations.  Atoms
    of different guards with the same kind and g share one position."""
    return info.atom_index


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


def _conditions(info: ModeInfo) -> ca.Function:
    """The mode's guards and invariant as one compiled function of the
    relations' truth values, so that evaluating all of them is one call
    however many transitions a family expands to."""
    truth = ca.SX.sym("truth", len(info.relations))
    index = relation_index(info)
    atoms = {k: truth[k] for k in range(len(info.relations))}

    def build(node: BoolExpr) -> ca.SX:
        if isinstance(node, Relation):
            return atoms[index[id(node)]]
        if isinstance(node, (And, Or)):
            combine = ca.logic_and if isinstance(node, And) else ca.logic_or
            out = build(node.items[0])
            for item in node.items[1:]:
                out = combine(out, build(item))
            return out
        if isinstance(node, Not):
            return ca.logic_not(build(node.item))
        if isinstance(node, IfElse):
            return ca.if_else(build(node.cond), build(node.then), build(node.other))
        return ca.SX(1.0 if node.value else 0.0)

    values = [build(tr.guard) for tr in info.transitions]
    values.append(build(info.invariant) if info.invariant is not None else ca.SX(1.0))
    return ca.Function(f"conditions_{info.number}", [truth], [ca.vertcat(*values)])


def _negated_pairs(relations: list[Relation], z: ca.SX) -> dict[int, int]:
    if len(relations) < 2:
        return {}
    # Candidates by value at two random points, confirmed symbolically.
    g = ca.vertcat(*[r.g for r in relations])
    values = ca.Function("fingerprint", [z], [g])
    rng = np.random.default_rng(0)
    prints = np.hstack([np.asarray(values(rng.uniform(0.3, 1.7, z.shape[0]))) for _ in range(2)])
    by_print: dict[tuple, int] = {}
    for k, row in enumerate(prints):
        if np.all(np.isfinite(row)):
            by_print.setdefault(tuple(np.round(row, 9)), k)
    pairs: dict[int, int] = {}
    for k, row in enumerate(prints):
        other = by_print.get(tuple(np.round(-row, 9)) if np.all(np.isfinite(row)) else None)
        if other is not None and other != k and ca.is_equal(ca.simplify(relations[k].g + relations[other].g), ca.SX(0)):
            pairs[k] = other
            pairs[other] = k
    return pairs


_SHARED: "OrderedDict[tuple, dict]" = OrderedDict()
_SHARED_SIZE = 16


def _shared(automaton: "Automaton") -> dict:
    """The cache entry for the automaton's structure (least recently used dropped first)."""
    key = automaton.structure_key()
    entry = _SHARED.get(key)
    if entry is None:
        entry = _SHARED[key] = {}
        while len(_SHARED) > _SHARED_SIZE:
            _SHARED.popitem(last=False)
    else:
        _SHARED.move_to_end(key)
    return entry


def analysis_of(automaton: "Automaton", reverse: bool = False) -> Analysis:
    entry = _shared(automaton)
    key = "analysis_reverse" if reverse else "analysis"
    if key not in entry:
        entry[key] = analyse(automaton, reverse)
    return entry[key]


def compiled(automaton: "Automaton", reverse: bool = False) -> Compiled:
    """The automaton's compiled functions (``reverse``: of its time reversal, for
    backward runs), built once per structure."""
    cache = automaton._cache
    # the tiering of the step check is part of what is built (tests build both)
    key = f"compiled{'_reverse' if reverse else ''}_{crossing.SPLIT_RELATIONS}"
    if key not in cache:
        entry = _shared(automaton)
        if key not in entry:
            entry[key] = Compiled(analysis_of(automaton, reverse) if reverse else cache["analysis"])
        cache[key] = entry[key]
    return cache[key]


class Evaluator:
    """Fast evaluation of a compiled function on fixed numpy buffers.

    ``inputs`` are the arrays the function reads (one per CasADi input, kept
    by reference: fill them, then call).  ``out`` is the first result,
    ``results`` all of them; a matrix result of shape (rows, cols) lands in
    a numpy array of shape (cols, rows), CasADi being column-major.
    """

    def __init__(self, function: ca.Function, *inputs: np.ndarray) -> None:
        function = densified(function)
        self.results = []
        for k in range(function.n_out()):
            rows, cols = function.size_out(k)
            self.results.append(np.zeros((cols, rows)) if cols > 1 else np.zeros(rows))
        self.out = self.results[0]
        self._buffer, self._eval = function.buffer()
        for k, array in enumerate(inputs):
            self._buffer.set_arg(k, memoryview(array))
        for k, array in enumerate(self.results):
            self._buffer.set_res(k, memoryview(array))

    def __call__(self) -> np.ndarray:
        self._eval()
        return self.out


def densified(function: ca.Function) -> ca.Function:
    """The function with every output dense.  A buffer call writes an output's nonzeros one
    after the other, so an output with a structural zero (a model without continuous states
    gave the step check one) would land shifted in its numpy array: its later entries in the
    wrong places (found writing the compiled path's tests: a step read as "direct")."""
    if all(function.sparsity_out(k).is_dense() for k in range(function.n_out())):
        return function
    inputs = function.mx_in()
    return ca.Function(function.name(), inputs, [ca.densify(out) for out in function.call(inputs)])
