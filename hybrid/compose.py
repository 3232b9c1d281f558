"""Parallel composition of hybrid automata.

``compose(a, b, ...)`` is an ordinary :class:`~hybrid.model.Automaton` whose modes are
tuples of the components' modes, named ``"ma|mb|..."``:

* a transition whose label appears in several components (their shared *alphabet*)
  fires in all of them at once: one product transition per choice of such a transition
  in each of them, its guard the conjunction, its resets applied together, its priority
  the largest of theirs; a component with no transition of that label out of its current
  mode blocks it;
* every other transition (no label, or a label only its own component uses) interleaves:
  it moves its component alone, with its own guard, reset, priority and family;
* a continuous state is owned by the one component whose modes flow it; the others may
  read it (declaring it among their states) but neither flow nor reset it, a clash being
  a ``ModelError`` naming both; a discrete state is reset by one component at most;
* a product mode flows what its components' modes flow, its invariant is the conjunction,
  its outputs and record-only events are the union, and it is terminal when any of its
  components' modes is;
* parameters and initial values shared by several components must agree.

Only product modes *reachable* from the initial one through the transitions' graph are
built (a breadth-first search that never looks at guards): components moving in lockstep
give a small product however many they are.  A product reaching more than
``hybrid.limits.MAX_MODES`` modes is refused when the search passes that count, without
enumerating the rest.

>>> import hybrid
>>> plant = hybrid.Automaton("plant", ["x"], {"a": 1.0}, [hybrid.Mode("run", {"x": "-a*x + u"})], [],
...                          {"mode": "run", "state": {"x": 1.0, "u": 0}}, discrete=["u"])
>>> clock = hybrid.Automaton("clock", ["c", "x"], {}, [hybrid.Mode("wait", {"c": "1"})],
...     [hybrid.Transition("wait", "wait", "c >= 1", reset={"c": "0", "u": "1 - u"}, label="tick")],
...     {"mode": "wait", "state": {"c": 0.0, "x": 1.0, "u": 0}}, discrete=["u"])
>>> both = compose(plant, clock)
>>> [m.name for m in both.modes], both.states, both.discrete
(['run|wait'], ('x', 'c'), ('u',))
>>> traj = hybrid.simulate(both, 2.5)
>>> [(round(jp.t, 9), jp.label, jp.post["u"]) for jp in traj.jumps]
[(1.0, 'tick', 1.0), (2.0, 'tick', 0.0)]
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

from . import limits
from .errors import ModelError
from .model import Automaton, Mode, Transition, from_dict

SEPARATOR = "|"


def _conjunction(parts: Sequence[str | None]) -> str | None:
    parts = [p for p in parts if p is not None]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else " and ".join(f"({p})" for p in parts)


def _union(kind: str, pieces: Sequence[tuple[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """Merge mappings of several components, refusing a key two of them define."""
    out: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for component, mapping in pieces:
        for key, value in mapping.items():
            if key in out and out[key] != value:
                raise ModelError(f"compose: {kind} '{key}' is given by both '{owner[key]}' and '{component}'")
            out.setdefault(key, value)
            owner.setdefault(key, component)
    return out


def _ownership(automata: Sequence[Automaton]) -> None:
    flowed: dict[str, str] = {}
    for a in automata:
        for mode in a.modes:
            for state in mode.flow:
                if flowed.setdefault(state, a.name) != a.name:
                    raise ModelError(f"compose: state '{state}' is flowed by both '{flowed[state]}' and '{a.name}' "
                                     "(a continuous state is owned by one component; the others may only read it)")
    reset_by: dict[str, str] = {}
    for a in automata:
        for tr in a.transitions:
            for state in tr.reset:
                owner = flowed.get(state)
                if owner is not None and owner != a.name:
                    raise ModelError(f"compose: state '{state}' is flowed by '{owner}' but reset by '{a.name}' "
                                     f"(transition '{tr.name}'); only its owner may reset it")
                if reset_by.setdefault(state, a.name) != a.name:
                    raise ModelError(f"compose: state '{state}' is reset by both '{reset_by[state]}' and '{a.name}'")
    continuous = {s for a in automata for s in a.states}
    discrete = {s for a in automata for s in a.discrete}
    both = sorted(continuous & discrete)
    if both:
        raise ModelError(f"compose: '{both[0]}' is a continuous state in one component and a discrete one in another")


def _product_mode(parts: Sequence[tuple[Automaton, Mode]]) -> Mode:
    name = SEPARATOR.join(m.name for _, m in parts)
    flow: dict[str, Any] = {}
    for _, m in parts:
        flow.update(m.flow)
    outputs = _union("output", [(f"{a.name}.{m.name}", m.outputs) for a, m in parts])
    return Mode(name, flow, invariant=_conjunction([m.invariant for _, m in parts]), outputs=outputs,
                terminal=any(m.terminal for _, m in parts), events=tuple(ev for _, m in parts for ev in m.events))


def compose(*automata: Automaton, name: str | None = None) -> Automaton:
    """The parallel composition of ``automata`` (see the module docstring)."""
    if not automata:
        raise ModelError("compose: give at least one automaton")
    for a in automata:
        if not isinstance(a, Automaton):
            raise ModelError(f"compose: expected hybrid.Automaton values, got {type(a).__name__}")
    names = [a.name for a in automata]
    if len(set(names)) != len(names):
        raise ModelError(f"compose: component names must differ (got {', '.join(names)})")
    _ownership(automata)
    params = _union("parameter", [(a.name, a.params) for a in automata])
    # as written in files: a state's initial range ([low, high]) stays a range in the product
    initial_state = _union("initial value of", [(a.name, a.to_dict()["initial"]["state"]) for a in automata])
    states = list(dict.fromkeys(s for a in automata for s in a.states))
    discrete = list(dict.fromkeys(s for a in automata for s in a.discrete))

    alphabets = [{tr.label for tr in a.transitions if tr.label} for a in automata]
    shared = {label for label in set().union(*alphabets) if sum(label in alpha for alpha in alphabets) > 1}
    modes_of = [{m.name: m for m in a.modes} for a in automata]
    outgoing = [{m.name: [tr for tr in a.transitions if tr.source == m.name] for m in a.modes} for a in automata]

    start = tuple(a.initial["mode"] for a in automata)
    seen = {start: 0}
    order = [start]
    queue = deque([start])
    transitions: list[Transition] = []
    key = SEPARATOR.join
    while queue:
        current = queue.popleft()
        moves: list[tuple[tuple[str, ...], Transition]] = []
        for i, a in enumerate(automata):
            for tr in outgoing[i][current[i]]:
                if tr.label in shared:
                    continue
                target = current[:i] + (tr.target,) + current[i + 1:]
                moves.append((target, Transition(key(current), key(target), tr.guard, dict(tr.reset), tr.priority,
                                                 tr.label, dict(tr.foreach) if tr.foreach else None)))
        for label in sorted(shared):
            members = [i for i, alpha in enumerate(alphabets) if label in alpha]
            choices = [[tr for tr in outgoing[i][current[i]] if tr.label == label] for i in members]
            for combination in itertools.product(*choices):
                moves.append(_synchronised(automata, members, combination, current, label))
        for target, tr in moves:
            if target not in seen:
                if len(seen) >= limits.MAX_MODES:
                    raise ModelError(f"compose: the product of {', '.join(names)} reaches more than "
                                     f"{limits.MAX_MODES} modes (the limit of hybrid.limits.MAX_MODES); "
                                     "synchronise the components or compose fewer of them")
                seen[target] = len(order)
                order.append(target)
                queue.append(target)
            transitions.append(tr)
    modes = [_product_mode([(a, modes_of[i][combo[i]]) for i, a in enumerate(automata)]) for combo in order]
    events = tuple(ev for a in automata for ev in a.events)
    try:
        return Automaton(name or SEPARATOR.join(names), states, params, modes, transitions,
                         {"mode": key(start), "state": initial_state}, discrete=discrete,
                         description=f"parallel composition of {', '.join(names)}", events=events)
    except ModelError as exc:
        raise ModelError(f"compose ({', '.join(names)}): {exc}") from None


def _synchronised(automata, members, combination, current, label) -> tuple[tuple[str, ...], Transition]:
    target = list(current)
    for i, tr in zip(members, combination):
        target[i] = tr.target
    families = [tr for tr in combination if tr.foreach]
    if len(families) > 1:
        raise ModelError(f"compose: label '{label}' synchronises families in "
                         f"{', '.join(automata[i].name for i, tr in zip(members, combination) if tr.foreach)}; "
                         "at most one of the synchronised transitions may be a family")
    reset = _union(f"reset of label '{label}', state", [(automata[i].name, tr.reset)
                                                           for i, tr in zip(members, combination)])
    target = tuple(target)
    guard = _conjunction([tr.guard for tr in combination])
    return target, Transition(SEPARATOR.join(current), SEPARATOR.join(target), guard, reset,
                              max(tr.priority for tr in combination), label,
                              dict(families[0].foreach) if families else None)


def composition_from_dict(data: Mapping[str, Any], where: str = "model") -> Automaton:
    """A model file's ``{"name": ..., "components": [automaton, ...]}`` composed."""
    components = data.get("components")
    if not isinstance(components, Sequence) or isinstance(components, (str, bytes)) or not components:
        raise ModelError(f"{where}: components must be a non-empty list of automata")
    extra = set(data) - {"name", "components", "description"}
    if extra:
        raise ModelError(f"{where}: a composition holds name, description and components, not {sorted(extra)}")
    parts = [from_dict(c, where=f"{where}, components[{k}]") for k, c in enumerate(components)]
    return compose(*parts, name=data.get("name"))


def composition_to_dict(*automata: Automaton, name: str | None = None) -> dict[str, Any]:
    """The model-file data of a composition (what :func:`composition_from_dict` reads)."""
    compose(*automata, name=name)  # the same checks as composing
    out: dict[str, Any] = {"name": name or SEPARATOR.join(a.name for a in automata)}
    out["components"] = [a.to_dict() for a in automata]
    return out
