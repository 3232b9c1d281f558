"""A public symbolic view of an automaton: its CasADi symbols, flows, outputs,
guards and resets, for analyses that need the expressions themselves (Lie
derivatives, optimisation).

>>> import casadi as ca
>>> import hybrid
>>> from models import bouncing_ball
>>> view = hybrid.symbolic(bouncing_ball.build())
>>> print(", ".join(str(e) for e in ca.vertsplit(view.flow("flight"))))
v, (-g)
>>> str(view.expression("flight", "v**2/2 + g*x"))
'((sq(v)/2)+(g*x))'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from .analysis import Analysis, parameter_vector
from .compile import analysis_of
from .errors import ModelError
from .conditions import BoolExpr
from .expr import Scope, parse_condition, parse_number, to_text
from .model import Automaton


@dataclass(frozen=True)
class SymbolicTransition:
    """A concrete transition (family members expanded): its guard as a condition tree
    of relations, and its reset as the new value of every state.  ``urgent`` is False
    for a may transition (hybrid.policy), which the flow may pass with its guard true."""

    name: str
    source: str
    target: str
    priority: int
    guard: BoolExpr
    reset: dict[str, ca.SX]
    urgent: bool = True


class SymbolicView:
    def __init__(self, automaton: Automaton) -> None:
        self.automaton = automaton
        self._analysis: Analysis = analysis_of(automaton)
        names = self._analysis.names
        z = self._analysis.z
        self.symbols: dict[str, ca.SX] = {n: z[k] for k, n in enumerate(names)}
        self.t: ca.SX = self.symbols["t"]
        self.continuous: list[str] = list(automaton.states)
        self.discrete: list[str] = list(automaton.discrete)
        self.x: ca.SX = ca.vertcat(*[self.symbols[s] for s in self.continuous]) if self.continuous else ca.SX(0, 1)
        self.parameters: ca.SX = z[1 + len(self.continuous) + len(self.discrete):self._analysis.parameters_end]
        #: input name -> its symbol (the value of the input at the instant; an expression reads
        #: ``u + slope (t - start)`` of the current piece, and :meth:`numeric` sets slope and start
        #: to 0, so that analyses see the input as a variable of its range)
        self.inputs: dict[str, ca.SX] = {u: z[k] for u, k in self._analysis.input_slots.items()}
        self._piece = ca.vertcat(*[z[k + j] for k in self._analysis.input_slots.values() for j in (1, 2)]) \
            if self.inputs else ca.SX(0, 1)
        self.parameter_values = parameter_vector(automaton)

    def _mode(self, mode: str):
        info = self._analysis.modes.get(mode)
        if info is None:
            raise ModelError(f"no mode '{mode}' in automaton '{self.automaton.name}'")
        return info

    def modes(self) -> list[str]:
        return list(self._analysis.modes)

    def is_terminal(self, mode: str) -> bool:
        return self._mode(mode).terminal

    def flow(self, mode: str) -> ca.SX:
        """The derivatives of the continuous states (in declaration order)."""
        return self._mode(mode).flow

    def outputs(self, mode: str) -> dict[str, ca.SX]:
        return dict(self._mode(mode).outputs)

    def invariant(self, mode: str) -> BoolExpr | None:
        return self._mode(mode).invariant

    def _scope(self, mode: str) -> Scope:
        info = self._mode(mode)
        scope = info.scope
        return Scope(names=dict(scope.names), arrays=dict(scope.arrays))

    def expression(self, mode: str, expr: Any) -> ca.SX:
        """An expression (text or SX built from hybrid.symbols) in the mode's scope:
        states, parameters, t and the mode's outputs."""
        return parse_number(to_text(expr, f"mode '{mode}'"), self._scope(mode), f"mode '{mode}', expression")

    def condition(self, mode: str, expr: Any) -> BoolExpr:
        return parse_condition(to_text(expr, f"mode '{mode}'"), self._scope(mode), f"mode '{mode}', condition")

    def transitions(self, mode: str | None = None) -> list[SymbolicTransition]:
        states = self.continuous + self.discrete
        out = []
        for tr in self._analysis.transitions:
            if mode is not None and tr.source != mode:
                continue
            reset = {s: tr.reset[k] for k, s in enumerate(states)}
            out.append(SymbolicTransition(tr.name, tr.source, tr.target, tr.priority, tr.written, reset, tr.urgent))
        return out

    def numeric(self, expr: ca.SX) -> ca.SX:
        """The expression with the parameters replaced by their values (and the inputs'
        piece slopes and starts by 0: an input is then the variable ``inputs[u]``)."""
        if self.parameters.numel():
            expr = ca.substitute(expr, self.parameters, ca.DM(self.parameter_values))
        return self.instant(expr)

    def instant(self, expr: ca.SX) -> ca.SX:
        """The expression with every input read as its value at the instant (its signal's
        piece slope and start set to 0)."""
        if self._piece.numel():
            expr = ca.substitute(expr, self._piece, ca.DM.zeros(self._piece.numel()))
        return expr


def symbolic(automaton: Automaton) -> SymbolicView:
    """The symbolic view of an automaton (shared with the simulator's parse)."""
    if not isinstance(automaton, Automaton):
        raise ModelError(f"symbolic: expected a hybrid.Automaton, got {type(automaton).__name__}")
    return SymbolicView(automaton)
