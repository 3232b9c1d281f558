"""Structural checks of the mode graph (networkx) and of guards and resets (sampling).

>>> from models import thermostat
>>> print(check_structure(thermostat.build(), samples=200).ok)
True
"""

from __future__ import annotations


import casadi as ca
import hybrid
import networkx as nx
import numpy as np

from hybrid.conditions import RelationKinds, condition_holds, relations

from .lyapunov import TOL
from .report import Finding, Report


def _default_region(automaton: hybrid.Automaton) -> dict[str, tuple[float, float]]:
    region = {}
    for name, value in automaton.initial["state"].items():
        span = 10.0 * max(1.0, abs(value))
        region[name] = (value - span, value + span) if name not in automaton.discrete else (value - 3, value + 3)
    return region


class _Sampler:
    """Evaluates guards and resets of an automaton on many random states at once."""

    def __init__(self, automaton, region, samples, seed):
        self.view = hybrid.symbolic(automaton)
        self.names = self.view.continuous + self.view.discrete
        rng = np.random.default_rng(seed)
        cols = []
        # the inputs are sampled over their ranges, after the states
        ranges = {**automaton.initial["state"], **{u: r for u, r in automaton.inputs.items()}}
        for n in self.names + list(self.view.inputs):
            lo, hi = region.get(n, ranges[n] if n in automaton.inputs else (ranges[n],) * 2)
            cols.append(rng.integers(int(lo), int(hi) + 1, samples).astype(float) if n in automaton.discrete
                        else rng.uniform(lo, hi, samples))
        self.X = np.column_stack(cols) if cols else np.zeros((samples, 0))
        self.syms = ca.vertcat(*[self.view.symbols[n] for n in self.names + list(self.view.inputs)])

    def function(self, exprs):
        e = self.view.numeric(ca.vertcat(*exprs))
        e = ca.substitute(e, self.view.t, ca.DM(0.0))
        return ca.Function("f", [self.syms], [e])

    def guard(self, tr, X):
        rels = relations(tr.guard)
        if not rels:
            return np.full(len(X), condition_holds(tr.guard, []))
        g = np.asarray(self.function([r.g for r in rels]).map(len(X))(X.T)).T.reshape(len(X), len(rels))
        truth = RelationKinds([r.kind for r in rels], TOL).truth(g)
        return np.array([condition_holds(tr.guard, row) for row in truth])

    def reset(self, tr, X):
        f = self.function([tr.reset[n] for n in self.names])
        # the inputs keep their sampled values across the jump (an instant)
        return np.hstack([np.asarray(f.map(len(X))(X.T)).T.reshape(len(X), -1), X[:, len(self.names):]])

    def point(self, row):
        return {n: float(v) for n, v in zip(self.names + list(self.view.inputs), row)}


def check_structure(automaton: hybrid.Automaton, region: dict | None = None, samples: int = 2000,
                    seed: int = 0) -> Report:
    """Unreachable modes, dead ends, modes with no way to a terminal mode (graph facts:
    "proved"), overlapping guards of equal priority and Zeno candidates (a reset landing back
    in the guard just taken, on self-loops and two-transition cycles), searched by sampling
    ``samples`` states of ``region`` (default: each state's initial value +- 10 max(1, |value|))."""
    graph = automaton.graph()
    report = Report(f"Structure of '{automaton.name}'")
    initial = automaton.initial["mode"]
    reachable = nx.descendants(graph, initial) | {initial}
    unreachable = [m for m in graph if m not in reachable]
    report.findings.append(Finding("reachability", "modes reachable from the initial mode",
                                   "falsified" if unreachable else "proved",
                                   f"unreachable: {', '.join(unreachable)}" if unreachable else
                                   "every mode is reachable in the mode graph (guards not considered)",
                                   method="graph"))
    # A mode without transitions is a dead end only if its invariant can stop the flow; one
    # without an invariant flows forever (a pure ODE), which is a run, not a dead end.
    invariants = {m.name: m.invariant for m in automaton.modes}
    exits = [m for m in graph if not graph.nodes[m]["terminal"] and graph.out_degree(m) == 0]
    dead = [m for m in exits if invariants.get(m) is not None]
    forever = [m for m in exits if invariants.get(m) is None]
    report.findings.append(Finding("dead ends", "non-terminal modes whose invariant can end the flow with no transition out",
                                   "falsified" if dead else "proved",
                                   (f"dead ends: {', '.join(dead)}" if dead else "none")
                                   + (f"; flow forever (no invariant, no transition): {', '.join(forever)}" if forever else ""),
                                   method="graph"))
    terminals = [m for m in graph if graph.nodes[m]["terminal"]]
    if terminals:
        stuck = [m for m in graph if not graph.nodes[m]["terminal"]
                 and not any(t in nx.descendants(graph, m) for t in terminals)]
        report.findings.append(Finding("termination", "a terminal mode is reachable from every mode",
                                       "falsified" if stuck else "proved",
                                       f"no terminal mode reachable from: {', '.join(stuck)}" if stuck else "yes",
                                       method="graph"))
    else:
        report.findings.append(Finding("termination", "a terminal mode is reachable from every mode", "skipped",
                                       "the automaton has no terminal mode", method="graph"))

    sampler = _Sampler(automaton, region or _default_region(automaton), samples, seed)
    X = sampler.X
    for mode in sampler.view.modes():
        trs = sampler.view.transitions(mode)
        # by position: two unlabelled loops of one mode share the name 'm -> m' (a new user's
        # model was reported overlapping on a point where one guard is false)
        holds = [sampler.guard(tr, X) for tr in trs]
        for a in range(len(trs)):
            for b in range(a + 1, len(trs)):
                ta, tb = trs[a], trs[b]
                if ta.priority != tb.priority:
                    continue
                both = np.flatnonzero(holds[a] & holds[b])
                subject = f"'{ta.name}' and '{tb.name}' out of '{mode}' (priority {ta.priority})"
                if both.size:
                    report.findings.append(Finding("overlap", subject, "falsified", "both guards hold at once",
                                                   counterexample=sampler.point(X[both[0]]), method="sampling",
                                                   effort={"samples": len(X)}))
        for tr, held in zip(trs, holds):
            report.findings.append(_zeno(sampler, tr, held, X))
    overlaps = [f for f in report.findings if f.check == "overlap"]
    if not overlaps:
        report.findings.append(Finding("overlap", "equal-priority guards out of one mode holding together",
                                       "not falsified", "no sampled state enables two of them", method="sampling",
                                       effort={"samples": len(X)}))
    return report


def _zeno(sampler, tr, holds, X) -> Finding:
    """A reset that lands back inside the guard just taken (self-loop), or in a guard back
    to the source after one more jump: a candidate for Zeno behaviour at one instant."""
    subject = f"transition '{tr.name}' ({tr.source} -> {tr.target})"
    inside = np.flatnonzero(holds)
    if not inside.size:
        return Finding("zeno", subject, "not falsified", "no sampled state satisfies its guard",
                       method="sampling", effort={"samples": len(X)})
    after = sampler.reset(tr, X[inside])
    if tr.target == tr.source:
        again = np.flatnonzero(sampler.guard(tr, after))
        if again.size:
            return Finding("zeno", subject, "falsified", "its reset lands back inside its own guard",
                           counterexample=sampler.point(X[inside[again[0]]]), method="sampling",
                           effort={"samples": len(X)})
    else:
        for back in sampler.view.transitions(tr.target):
            if back.target != tr.source:
                continue
            ok = np.flatnonzero(sampler.guard(back, after))
            if ok.size:
                returned = sampler.reset(back, after[ok])
                loop = np.flatnonzero(sampler.guard(tr, returned))
                if loop.size:
                    return Finding("zeno", subject, "falsified",
                                   f"with '{back.name}' it forms a cycle of jumps at one instant",
                                   counterexample=sampler.point(X[inside[ok[loop[0]]]]), method="sampling",
                                   effort={"samples": len(X)})
    return Finding("zeno", subject, "not falsified", f"{inside.size} sampled states in its guard; none "
                   "returns into it", method="sampling", effort={"samples": len(X)})
