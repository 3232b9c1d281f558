"""The model: modes, transitions and the automaton, as immutable values.

>>> import hybrid
>>> ball = hybrid.Automaton(
...     name="ball", states=["x", "v"], params={"g": 9.81, "e": 0.8},
...     modes=[hybrid.Mode("fly", flow={"x": "v", "v": "-g"}, invariant="x >= 0")],
...     transitions=[hybrid.Transition("fly", "fly", guard="x <= 0 and v < 0",
...                                    reset={"v": "-e*v"}, label="bounce")],
...     initial={"mode": "fly", "state": {"x": 1.0, "v": 0.0}})
>>> ball.with_params(e=0.5).params["e"]
0.5
>>> sorted(ball.graph().nodes)
['fly']
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np

from . import limits
from .errors import ModelError
from .events import Event, _events  # noqa: F401  (Event is part of the model)
from .expr import RESERVED, to_text
from .validate import MAX_PRIORITY, check_count, identifier, label_text, name_list, param_value



class FrozenMap(Mapping):
    """A read-only, hashable mapping that keeps insertion order."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping | Sequence[tuple[str, Any]] | None = None) -> None:
        object.__setattr__(self, "_data", dict(data or {}))

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        return hash(frozenset(self._data.items()))

    def __eq__(self, other: object) -> bool:
        # Like dicts, order-insensitive: a TOML writer may reorder keys (tables after values).
        if type(other) is FrozenMap:
            # (no copies: the compiled-function cache compares whole structures on every lookup)
            return self is other or self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        return repr(self._data)

    def __reduce__(self):  # picklable for process pools (never used for model files)
        return (FrozenMap, (self._data,))


def _output(value: Any, where: str) -> Any:
    """An output is an expression, or a family {"foreach": {"k": array or count}, "value": expr}."""
    if isinstance(value, Mapping):
        if set(value) != {"foreach", "value"}:
            raise ModelError(f"{where}: an output family is {{'foreach': {{index: array}}, 'value': expression}}")
        return FrozenMap({"foreach": _foreach(value["foreach"], where), "value": to_text(value["value"], where)})
    return to_text(value, where)


def _foreach(foreach: Any, where: str) -> FrozenMap:
    """A family's ``{index: array parameter name or count}``, of one usable index name."""
    if not isinstance(foreach, Mapping) or len(foreach) != 1:
        raise ModelError(f"{where}: foreach must map one index name to an array parameter or a count, e.g. {{'j': 'h'}}")
    (index, over), = foreach.items()
    if not isinstance(index, str) or not index.isascii() or not index.isidentifier() or index in RESERVED:
        raise ModelError(f"{where}: foreach index {limits.shown(repr(index))} is not a usable name")
    if isinstance(over, bool) or not isinstance(over, (str, int)) or (isinstance(over, int) and over < 0):
        raise ModelError(f"{where}: foreach '{index}' must range over an array parameter name or a count, "
                         f"got {limits.shown(repr(over))}")
    return FrozenMap({index: over})


def _plain(value: Any) -> Any:
    if isinstance(value, FrozenMap):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _expressions(mapping: Mapping | None, where: str) -> FrozenMap:
    if mapping is None:
        return FrozenMap()
    if not isinstance(mapping, Mapping):
        raise ModelError(f"{where}: expected a mapping of name -> expression, got {type(mapping).__name__}")
    out = {}
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise ModelError(f"{where}: keys must be names, got {key!r}")
        out[key] = to_text(value, f"{where} '{key}'")
    return FrozenMap(out)


@dataclass(frozen=True)
class Mode:
    """A discrete location: its flow, invariant and named outputs.

    ``flow`` maps a continuous state to the text (or SX) of its derivative;
    states not named have zero flow.  ``outputs`` are named expressions, in
    order (each may use the earlier ones), usable in this mode's flow,
    invariant and outgoing guards and resets, and recorded on trajectories.
    An output may be a family, ``{"foreach": {"k": "h"}, "value": "..."}``:
    one value per index of the array ``h``, used as ``name[i]`` or reduced
    with ``min(name)``, ``max``, ``sum``, ``argmin``, ``argmax``.
    Entering a ``terminal`` mode ends a simulation.
    """

    name: str
    flow: Mapping[str, Any]
    invariant: Any = None
    outputs: Mapping[str, Any] | None = None
    terminal: bool = False
    events: Sequence[Event] = ()

    def __post_init__(self) -> None:
        label_text(self.name, "mode name")
        where = f"mode '{self.name}'"
        object.__setattr__(self, "events", _events(self.events, where))
        object.__setattr__(self, "flow", _expressions(self.flow, f"{where}, flow"))
        if self.invariant is not None:
            object.__setattr__(self, "invariant", to_text(self.invariant, f"{where}, invariant"))
        outputs = self.outputs or {}
        if not isinstance(outputs, Mapping):
            raise ModelError(f"{where}, outputs: expected a mapping of name -> expression")
        object.__setattr__(self, "outputs", FrozenMap({str(k): _output(v, f"{where}, output '{k}'")
                                                     for k, v in outputs.items()}))
        if not isinstance(self.terminal, (bool, np.bool_)):
            # strictly: "no" or 0 in a model file must not make a mode terminal by truthiness
            raise ModelError(f"{where}: terminal must be true or false, got {limits.shown(repr(self.terminal))}")
        object.__setattr__(self, "terminal", bool(self.terminal))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "flow": dict(self.flow)}
        if self.invariant is not None:
            out["invariant"] = self.invariant
        if self.outputs:
            out["outputs"] = {k: _plain(v) for k, v in self.outputs.items()}
        if self.terminal:
            out["terminal"] = True
        if self.events:
            out["events"] = [ev.to_dict() for ev in self.events]
        return out


@dataclass(frozen=True)
class Transition:
    """A discrete jump from ``source`` to ``target``.

    It fires at the first instant its ``guard`` holds (transitions are urgent)
    and applies ``reset`` (state -> expression of the pre-jump values, all
    assignments simultaneous; states not named keep their value).  Among
    enabled transitions the largest ``priority`` wins.

    ``foreach={"j": "h"}`` declares a family: one transition for each index
    ``j`` of the parameter array ``h`` (or ``{"j": 5}`` for 0..4), so that
    "switch to obstacle j" is written once.  Inside the family ``j`` is an
    integer constant, usable as an index (``h[j]``) or a value (reset ``i = j``).

    ``urgent=False`` makes it a *may* transition (SpaceEx's, UPPAAL's): enabled while its
    guard holds, taken when the simulation's ``policy`` says so (``hybrid.simulate``,
    docs/semantics.md "Non-urgent transitions"), and always before the flow would leave
    the invariant.
    """

    source: str
    target: str
    guard: Any
    reset: Mapping[str, Any] | None = None
    priority: int = 0
    label: str | None = None
    foreach: Mapping[str, str | int] | None = None
    urgent: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.source, str) or not isinstance(self.target, str):
            raise ModelError(f"transition: source and target must be mode names, got {limits.shown(repr(self.source))} "
                             f"and {limits.shown(repr(self.target))}")
        label_text(self.source, "transition: source mode")
        label_text(self.target, f"transition from '{self.source}': target mode")
        if self.label is not None:
            label_text(self.label, f"transition '{self.source} -> {self.target}': label")
        name = self.label or f"{self.source} -> {self.target}"
        where = f"transition '{limits.shown(name)}'"
        if self.guard is None:
            raise ModelError(f"{where}: a guard is required (use 'True' for always)")
        object.__setattr__(self, "guard", to_text(self.guard, f"{where}, guard"))
        object.__setattr__(self, "reset", _expressions(self.reset, f"{where}, reset"))
        if isinstance(self.priority, bool) or not isinstance(self.priority, (int, np.integer)) \
                or abs(self.priority) > MAX_PRIORITY:
            raise ModelError(f"{where}: priority must be an integer of magnitude at most {MAX_PRIORITY}, got "
                             f"{limits.shown(repr(self.priority))}")
        object.__setattr__(self, "priority", int(self.priority))
        if self.foreach is not None:
            object.__setattr__(self, "foreach", _foreach(self.foreach, where))
        if not isinstance(self.urgent, (bool, np.bool_)):
            raise ModelError(f"{where}: urgent must be true or false, got {limits.shown(repr(self.urgent))}")
        object.__setattr__(self, "urgent", bool(self.urgent))

    @property
    def name(self) -> str:
        return self.label or f"{self.source} -> {self.target}"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"source": self.source, "target": self.target, "guard": self.guard}
        if self.reset:
            out["reset"] = dict(self.reset)
        if self.priority:
            out["priority"] = self.priority
        if self.label is not None:
            out["label"] = self.label
        if self.foreach is not None:
            out["foreach"] = dict(self.foreach)
        if not self.urgent:
            out["urgent"] = False
        return out


@dataclass(frozen=True)
class Automaton:
    """A hybrid automaton: a value, simulated and analysed by other functions.

    ``states`` are the continuous states; ``discrete`` the integer-valued ones
    (zero flow, changed only by resets), which may index parameter arrays.
    ``params`` maps a name to a number or to a list of numbers (an array).
    ``initial`` is ``{"mode": name, "state": {state: value, ...}}``.
    ``inputs`` maps a name to its range ``(low, high)``: a bounded input, usable in
    flows, invariants, guards, resets and outputs like a state, whose value over time a
    simulation is given (``simulate(..., inputs={"u": signal})``, hybrid.signals).
    """

    name: str
    states: Sequence[str]
    params: Mapping[str, Any]
    modes: Sequence[Mode]
    transitions: Sequence[Transition]
    initial: Mapping[str, Any]
    discrete: Sequence[str] = ()
    description: str = ""
    events: Sequence[Event] = ()
    inputs: Mapping[str, Any] = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, compare=False, repr=False, hash=False)

    def __post_init__(self) -> None:
        label_text(self.name, "automaton name")
        check_count(self.modes, "modes", limits.MAX_MODES)
        check_count(self.transitions, "transitions", limits.MAX_TRANSITIONS)
        if not isinstance(self.description, str):
            raise ModelError(f"description must be text, got {limits.shown(repr(self.description))}")
        states = name_list(self.states, "states")
        discrete = name_list(self.discrete, "discrete")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "discrete", discrete)
        if not isinstance(self.params, Mapping):
            raise ModelError("params: expected a mapping of name -> value")
        object.__setattr__(self, "params", FrozenMap({str(k): param_value(str(k), v) for k, v in self.params.items()}))
        from .signals import check_inputs
        object.__setattr__(self, "inputs", check_inputs(self.inputs))
        modes = tuple(self.modes)
        for m in modes:
            if not isinstance(m, Mode):
                raise ModelError(f"modes: expected hybrid.Mode values, got {type(m).__name__}")
        transitions = tuple(self.transitions)
        for tr in transitions:
            if not isinstance(tr, Transition):
                raise ModelError(f"transitions: expected hybrid.Transition values, got {type(tr).__name__}")
        object.__setattr__(self, "modes", modes)
        object.__setattr__(self, "transitions", transitions)
        object.__setattr__(self, "initial", self._check_initial(self.initial))
        object.__setattr__(self, "description", str(self.description or ""))
        object.__setattr__(self, "events", _events(self.events, "automaton"))
        self._check_names()
        # Parsing every expression is the validation of names, types and indices.  Automata
        # that differ only in parameter values (with_params, a campaign's scenarios) share it.
        from .compile import analysis_of
        self._cache["analysis"] = analysis_of(self)
        from .tables import check_grids
        check_grids(self.params, self._cache["analysis"].table_grids)

    # ----------------------------------------------------------- validation
    def _check_initial(self, initial: Mapping[str, Any]) -> FrozenMap:
        from .initial import check_initial

        return check_initial(self, initial)

    @property
    def initial_set(self) -> dict[str, tuple[float, float]]:
        """The initial set as a box, state -> (low, high): a state given as a range in
        ``initial.state``; every other state is the point (value, value)."""
        boxes = self.initial.get("set") or {}
        return {s: tuple(boxes[s]) if s in boxes else (v, v) for s, v in self.initial["state"].items()}

    def _check_names(self) -> None:
        seen: dict[str, str] = {}
        for kind, names in (("state", self.states), ("discrete state", self.discrete), ("parameter", tuple(self.params)),
                            ("input", tuple(self.inputs))):
            for n in names:
                identifier(n, kind)
                if n in RESERVED:
                    raise ModelError(f"{kind} name '{n}' is not usable (reserved)")
                if n in seen:
                    raise ModelError(f"name '{n}' is declared twice (as {seen[n]} and as {kind})")
                seen[n] = kind
        mode_names: set[str] = set()
        for m in self.modes:
            if m.name in mode_names:
                raise ModelError(f"duplicate mode '{m.name}'")
            mode_names.add(m.name)
            for s in m.flow:
                if s in self.discrete:
                    raise ModelError(f"mode '{m.name}', flow: discrete state '{s}' cannot flow (it changes only by resets)")
                if s not in self.states:
                    raise ModelError(f"mode '{m.name}', flow: '{s}' is not a declared state")
            for o in m.outputs:
                identifier(o, f"mode '{m.name}', output")
                if o in seen or o in RESERVED:
                    raise ModelError(f"mode '{m.name}', outputs: '{o}' clashes with a declared or reserved name")
        if not self.modes:
            raise ModelError("an automaton needs at least one mode")
        if self.initial["mode"] not in mode_names:
            raise ModelError(f"initial: mode '{self.initial['mode']}' does not exist")
        expanded = len(self.transitions)
        for tr in self.transitions:
            for end in ("source", "target"):
                if getattr(tr, end) not in mode_names:
                    raise ModelError(f"transition '{tr.name}': {end} mode '{getattr(tr, end)}' does not exist")
            for s in tr.reset:
                if s not in self.states and s not in self.discrete:
                    raise ModelError(f"transition '{tr.name}', reset: '{s}' is not a declared state")
            if tr.foreach is not None:
                (index, over), = tr.foreach.items()
                if index in seen:
                    raise ModelError(f"transition '{tr.name}': foreach index '{index}' clashes with a {seen[index]}")
                if isinstance(over, str):
                    if over not in self.params or not isinstance(self.params[over], tuple):
                        raise ModelError(f"transition '{tr.name}': foreach '{index}' ranges over "
                                         f"'{over}', which is not a parameter array")
                expanded += self._family_size(over, f"transition '{tr.name}'") - 1
        for m in self.modes:
            for name, value in m.outputs.items():
                if isinstance(value, Mapping):
                    (_, over), = value["foreach"].items()
                    if isinstance(over, str) and isinstance(self.params.get(over), tuple) or not isinstance(over, str):
                        self._family_size(over, f"mode '{m.name}', output '{name}'")
        if expanded > limits.MAX_TRANSITIONS:
            raise ModelError(f"{expanded} transitions once the families are expanded, more than the "
                             f"{limits.MAX_TRANSITIONS} an automaton may have (hybrid.limits)")

    def _family_size(self, over: Any, where: str) -> int:
        size = len(self.params[over]) if isinstance(over, str) else over
        if size > limits.MAX_FAMILY:
            raise ModelError(f"{where}: a family of {size} elements, more than the {limits.MAX_FAMILY} a family "
                             f"may have (hybrid.limits)")
        return size

    def structure_key(self) -> tuple:
        """Everything but the parameter values (their names and shapes stay): two
        automata with the same key compile to the same functions."""
        shapes = tuple((k, len(v) if isinstance(v, tuple) else None) for k, v in self.params.items())
        return (self.states, self.discrete, shapes, self.modes, self.transitions, self.events, tuple(self.inputs))

    # --------------------------------------------------------------- access
    @property
    def all_states(self) -> tuple[str, ...]:
        """Continuous states then discrete states: the columns of a trajectory."""
        return tuple(self.states) + tuple(self.discrete)

    def mode(self, name: str) -> Mode:
        for m in self.modes:
            if m.name == name:
                return m
        raise KeyError(f"no mode '{name}' in automaton '{self.name}'")

    def with_params(self, **values: Any) -> "Automaton":
        """A copy with some parameter values replaced (names must exist)."""
        unknown = [k for k in values if k not in self.params]
        if unknown:
            raise ModelError(f"with_params: unknown parameter(s) {', '.join(unknown)}")
        params = dict(self.params)
        params.update(values)
        return self._replace(params=params)

    def with_initial(self, mode: str | None = None, **state: float) -> "Automaton":
        """A copy with another initial mode and/or initial state values."""
        values = dict(self.initial["state"])
        values.update(state)
        return self._replace(initial={"mode": mode or self.initial["mode"], "state": values})

    def _replace(self, **changes: Any) -> "Automaton":
        fields = {k: getattr(self, k) for k in ("name", "states", "params", "modes", "transitions",
                                                 "initial", "discrete", "description", "events", "inputs")}
        fields.update(changes)
        return Automaton(**fields)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists, dicts, strings, numbers) that ``from_dict`` reads back exactly."""
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        out["states"] = list(self.states)
        if self.discrete:
            out["discrete"] = list(self.discrete)
        out["params"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.params.items()}
        if self.inputs:
            out["inputs"] = {k: list(v) for k, v in self.inputs.items()}
        boxes = self.initial.get("set") or {}
        out["initial"] = {"mode": self.initial["mode"],
                          "state": {s: (list(boxes[s]) if s in boxes else v) for s, v in self.initial["state"].items()}}
        out["modes"] = [m.to_dict() for m in self.modes]
        out["transitions"] = [t.to_dict() for t in self.transitions]
        if self.events:
            out["events"] = [ev.to_dict() for ev in self.events]
        return out

    def graph(self) -> nx.MultiDiGraph:
        """The mode graph: modes as nodes, transitions as edges (families as one edge)."""
        from .graph import mode_graph
        return mode_graph(self)

    def __reduce__(self):
        # Pickled (for process pools) as its plain data; the compiled cache is rebuilt on use.
        return (from_dict, (self.to_dict(),))

    def _repr_png_(self) -> bytes:
        """The mode graph as a picture, for notebooks."""
        import os
        import tempfile

        from .graph import draw

        handle, path = tempfile.mkstemp(suffix=".png")
        os.close(handle)
        try:
            draw(self, path)
            with open(path, "rb") as f:
                return f.read()
        finally:
            os.unlink(path)

    def _repr_markdown_(self) -> str:
        def count(n: int, word: str) -> str:
            return f"{n} {word}" + ("" if n == 1 else "s")

        lines = [f"**Automaton `{self.name}`**: {count(len(self.modes), 'mode')}, "
                 f"{count(len(self.transitions), 'transition')}, "
                 f"states {', '.join(self.states) or '-'}" + (f"; discrete {', '.join(self.discrete)}" if self.discrete else "")]
        for m in self.modes:
            lines.append(f"- `{m.name}`{' (terminal)' if m.terminal else ''}: "
                         + ", ".join(f"{k}' = {v}" for k, v in m.flow.items()))
        return "\n".join(lines)




def from_dict(data: Mapping[str, Any], where: str = "model") -> Automaton:
    """Build an automaton from plain data (the inverse of ``Automaton.to_dict``)."""
    if not isinstance(data, Mapping):
        raise ModelError(f"{where}: expected a table/object at the top level")
    limits.check_data(data, where)
    known = {"name", "description", "states", "discrete", "params", "inputs", "initial", "modes", "transitions",
             "events"}
    unknown = set(data) - known
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    for key in ("name", "states", "initial", "modes"):
        if key not in data:
            raise ModelError(f"{where}: missing key '{key}'")
    for key, limit in (("modes", limits.MAX_MODES), ("transitions", limits.MAX_TRANSITIONS)):
        if not isinstance(data.get(key) or [], (list, tuple)):
            raise ModelError(f"{where}: {key}: expected a list of tables, got {limits.shown(repr(data[key]))}")
        check_count(data.get(key) or [], f"{where}: {key}", limit)
    modes = []
    for k, m in enumerate(data.get("modes") or []):
        if not isinstance(m, Mapping):
            raise ModelError(f"{where}: modes[{k}]: expected a table")
        extra = set(m) - {"name", "flow", "invariant", "outputs", "terminal", "events"}
        if extra or "name" not in m:
            raise ModelError(f"{where}: modes[{k}]: " + (f"unknown key(s) {', '.join(sorted(extra))}" if extra else "missing 'name'"))
        try:
            modes.append(Mode(m["name"], m.get("flow") or {}, m.get("invariant"), m.get("outputs"), m.get("terminal", False),
                              m.get("events") or ()))
        except ModelError as exc:
            raise ModelError(f"{where}: modes[{k}]: {exc}") from None
    transitions = []
    for k, tr in enumerate(data.get("transitions") or []):
        if not isinstance(tr, Mapping):
            raise ModelError(f"{where}: transitions[{k}]: expected a table")
        extra = set(tr) - {"source", "target", "guard", "reset", "priority", "label", "foreach", "urgent"}
        missing = [key for key in ("source", "target", "guard") if key not in tr]
        if extra or missing:
            raise ModelError(f"{where}: transitions[{k}]: " + (f"unknown key(s) {', '.join(sorted(extra))}"
                                                              if extra else f"missing {', '.join(missing)}"))
        try:
            transitions.append(Transition(tr["source"], tr["target"], tr["guard"], tr.get("reset"),
                                          tr.get("priority", 0), tr.get("label"), tr.get("foreach"),
                                          tr.get("urgent", True)))
        except ModelError as exc:
            raise ModelError(f"{where}: transitions[{k}]: {exc}") from None
    try:
        return Automaton(name=data["name"], states=data["states"], params=data.get("params") or {},
                         modes=modes, transitions=transitions, initial=data["initial"],
                         discrete=data.get("discrete") or (), description=data.get("description", ""),
                         events=data.get("events") or (), inputs=data.get("inputs") or {})
    except ModelError as exc:
        raise ModelError(f"{where}: {exc}") from None
