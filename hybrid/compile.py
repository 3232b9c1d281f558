"""An automaton's CasADi functions, built once per structure on its analysis (hybrid.analysis).

Every function of a mode takes the same input vector ``z`` (hybrid.analysis) so that one numpy
buffer feeds them all through CasADi's ``Function.buffer()`` interface (:class:`Evaluator`:
about a microsecond a call, against ~50 us for a plain call with numpy arguments, which would
dominate the simulation).  ``Compiled.native()`` is the same functions as machine code
(hybrid.native).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from . import crossing
from .analysis import Analysis, ModeInfo, analyse
from .conditions import And, BoolExpr, IfElse, Not, Or, Relation

if TYPE_CHECKING:
    from .model import Automaton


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
            affine = []
            if info.relations:
                along = ca.vertcat(ca.SX(1.0), info.flow)
                rel = ca.vertcat(*[r.g for r in info.relations])
                affine = crossing.affine(rel, z, moving)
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
            self.condition_sets[name] = crossing.Conditions(info.relations, info.atom_index,
                                                            [tr.guard for tr in info.transitions], info.invariant,
                                                            info.event_relations, affine)
            self.step_check[name] = crossing.step_check(self.step_state[name], self.condition_sets[name],
                                                        z.shape[0], n_c)
            self.negated[name] = _negated_pairs(info.relations, z)
            self.conditions[name] = _conditions(info)
            out = ca.vertcat(*info.outputs.values()) if info.outputs else ca.SX(0, 1)
            self.outputs[name] = ca.Function(f"outputs_{info.number}", [z], [ca.cse(out)])
        self._resets: dict[int, ca.Function] = {}
        self._output: dict[tuple[str, str], ca.Function] = {}
        self._native = None  # hybrid.native.NativeView, made by native()

    def native(self):
        """This automaton's per-step functions as machine code (hybrid.native; built once,
        cached on disk); raises hybrid.native.NativeUnavailable where no compiler works."""
        if self._native is None:
            from .native import native_view

            self._native = native_view(self)
        return self._native

    def output(self, mode: str, name: str) -> ca.Function:
        """One output of a mode alone (``traj.output`` evaluates it at every sample; the mode's
        outputs together cost the work of all of them at each; built on first use)."""
        key = (mode, name)
        if key not in self._output:
            info = self.analysis.modes[mode]
            self._output[key] = ca.Function(f"output_{info.number}_{list(info.outputs).index(name)}",
                                            [self.analysis.z], [ca.cse(info.outputs[name])])
        return self._output[key]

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


def _conditions(info: ModeInfo) -> ca.Function:
    """The mode's guards and invariant as one compiled function of the
    relations' truth values, so that evaluating all of them is one call
    however many transitions a family expands to."""
    truth = ca.SX.sym("truth", len(info.relations))
    index = info.atom_index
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
    """The cache entry for the automaton's structure (least recently used dropped first), found
    once per automaton: its structure key is hashed and compared with the stored ones once, not
    again when the automaton is compiled after being validated."""
    entry = automaton._cache.get("shared")
    if entry is None:
        key = automaton.structure_key()
        entry = _SHARED.get(key)
        if entry is None:
            entry = _SHARED[key] = {}
            while len(_SHARED) > _SHARED_SIZE:
                _SHARED.popitem(last=False)
        else:
            _SHARED.move_to_end(key)
        automaton._cache["shared"] = entry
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
    wrong places (found writing the compiled path's tests: a step read as "direct").  Remembered
    on the function: every run makes its evaluators again, and hybrid.native compiles them."""
    dense = getattr(function, "_hybrid_densified", None)
    if dense is None:
        if all(function.sparsity_out(k).is_dense() for k in range(function.n_out())):
            dense = False  # (False, not the function itself: no reference cycle)
        else:
            inputs = function.mx_in()
            dense = ca.Function(function.name(), inputs, [ca.densify(out) for out in function.call(inputs)])
        function._hybrid_densified = dense
    return function if dense is False else dense
