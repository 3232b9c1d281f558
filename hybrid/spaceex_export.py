"""Writing SpaceEx model files: an automaton as one base component in a network, a
composition as a network of its parts, with the ``.cfg`` (:mod:`hybrid.spaceex` reads them
back; the marks it needs are comments SpaceEx ignores).  What SpaceEx cannot express is a
``ModelError`` naming the construct: priorities, outputs, families, terminal modes,
``if``-``else``, ``min``, ``max``, ``abs`` and the other functions outside its grammar, the time
``t``, names that are not identifiers."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import quote

from . import limits
from .compose import SEPARATOR, compose
from .errors import ModelError
from .model import Automaton

#: The comment hybrid writes into a transition that is urgent (SpaceEx's are all "may").
URGENT_MARK = "hybrid: urgent"
#: The comment hybrid writes into every base component: its inputs are all declared by comments.
WRITTEN_MARK = "hybrid: written by hybrid"
#: A name SpaceEx reads as one identifier (components, locations, labels).
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")

_NOT_IN_SPACEEX = ("if", "else", "min", "max", "abs", "sign", "floor", "ceil", "atan2", "hypot", "interp", "interp2",
                   "sum", "argmin", "argmax", "not", "!=")


def _to_spaceex(text: str, where: str) -> str:
    for word in _NOT_IN_SPACEEX:
        pattern = r"!=" if word == "!=" else rf"\b{word}\b"
        if re.search(pattern, text):
            raise ModelError(f"{where}: '{word}' has no SpaceEx equivalent (in '{limits.shown(text)}')")
    if re.search(r"\bor\b", text):
        raise ModelError(f"{where}: a disjunction ('or') is not a SpaceEx guard or invariant; split the transition")
    if re.search(r"\[", text):
        raise ModelError(f"{where}: parameter arrays have no SpaceEx equivalent (in '{limits.shown(text)}')")
    if re.search(r"(?<![A-Za-z_0-9.])t(?![A-Za-z_0-9.])", text):
        raise ModelError(f"{where}: it uses the time t, which SpaceEx has no name for (add a clock state, c' == 1) "
                         f"(in '{limits.shown(text)}')")
    return re.sub(r"\s+", " ", re.sub(r"\band\b", " & ", text.replace("**", "^"))).strip()


def write(automaton: Automaton, path: str | Path) -> None:
    """Write ``automaton`` as one SpaceEx base component plus a network ``system`` binding its
    parameter values, and the ``.cfg`` (system, initially) next to it."""
    if any(SEPARATOR in m.name for m in automaton.modes):
        raise ModelError(f"SpaceEx export of '{automaton.name}': mode '{next(m.name for m in automaton.modes if SEPARATOR in m.name)}' "
                         "is a product mode; write a composition as its components, a SpaceEx network: "
                         "hybrid.dump_composition(parts, 'model.xml')")
    write_network([automaton], path)


def write_network(parts, path: str | Path, name: str | None = None) -> None:
    """Write a composition as SpaceEx: one base component per automaton of ``parts`` and a
    network ``system`` binding them all (shared variables and labels by name, parameters to
    their values), and the ``.cfg``.  A state a part declares but only another part flows
    (a read) is written ``controlled="false"`` with no flow; the reader composes the binds
    back (:func:`hybrid.compose`)."""
    path = Path(path)
    parts = list(parts)
    compose(*parts, name=name)  # the same checks as composing
    flowed = {s for a in parts for m in a.modes for s in m.flow}
    ns = "http://www-verimag.imag.fr/xml-namespaces/sspaceex"
    root = ET.Element("sspaceex", {"xmlns": ns, "version": "0.2", "math": "SpaceEx"})
    if len({a.name for a in parts}) != len(parts):
        raise ModelError("SpaceEx export: the components need distinct names (they are the binds' instances)")
    labels_of = {}
    for a in parts:
        own = {s for m in a.modes for s in m.flow} | {s for tr in a.transitions for s in tr.reset}
        read = {s for s in a.states if s not in own and s in flowed} if len(parts) > 1 else set()
        others = {s for b in parts if b is not a for s in list(b.states) + list(b.discrete)}
        read |= {u for u in a.inputs if u in others}
        labels_of[a.name] = _base_element(root, a, f"SpaceEx export of '{a.name}'", read)
    network = ET.SubElement(root, "component", {"id": "system"})
    if len(parts) > 1:
        # the composed automaton's name, which a network id (an identifier) cannot carry
        # percent-encoded: a comment may not hold "--"
        network.append(ET.Comment("hybrid: name " + quote(name or SEPARATOR.join(a.name for a in parts), safe='|').replace('-', '%2D')))
    states = list(dict.fromkeys(s for a in parts for s in list(a.states) + list(a.discrete)))
    inputs = [u for u in dict.fromkeys(u for a in parts for u in a.inputs) if u not in states]
    labels = list(dict.fromkeys(label for a in parts for label in labels_of[a.name]))
    for s in states:
        ET.SubElement(network, "param", {"name": s, "type": "real", "local": "false", "d1": "1", "d2": "1",
                                         "dynamics": "any", "controlled": "true"})
    for u in inputs:
        ET.SubElement(network, "param", {"name": u, "type": "real", "local": "false", "d1": "1", "d2": "1",
                                         "dynamics": "any", "controlled": "false"})
    for label in labels:
        ET.SubElement(network, "param", {"name": label, "type": "label", "local": "false"})
    for a in parts:
        bind = ET.SubElement(network, "bind", {"component": a.name, "as": a.name})
        for v in list(a.states) + list(a.discrete) + list(a.inputs) + labels_of[a.name]:
            ET.SubElement(bind, "map", {"key": v}).text = v
        for p, v in a.params.items():
            ET.SubElement(bind, "map", {"key": p}).text = repr(float(v))
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode", xml_declaration=False)
    from .campaign import atomic_write

    atomic_write(path, '<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n")
    atoms, seen = [], set()
    for a in parts:
        boxes = a.initial_set
        for s in list(a.states) + list(a.discrete):
            if s in seen:
                continue
            seen.add(s)
            low, high = boxes[s]
            atoms += [f"{s} == {low!r}"] if low == high else [f"{s} >= {low!r}", f"{s} <= {high!r}"]
    atoms += [f"loc({a.name}) == {a.initial['mode']}" for a in parts]
    atomic_write(path.with_suffix(".cfg"), f'system = "system"\ninitially = "{" & ".join(atoms)}"\n')


def _base_element(root, a: Automaton, where: str, read: set) -> list[str]:
    """The base component of ``a`` (its labels returned); the states in ``read`` are another
    component's, read here: ``controlled="false"``, no flow."""
    for m in a.modes:
        if m.outputs:
            raise ModelError(f"{where}: mode '{m.name}' has outputs, which SpaceEx cannot express (inline them)")
        if m.terminal:
            raise ModelError(f"{where}: mode '{m.name}' is terminal, which SpaceEx cannot express")
        if m.events:
            raise ModelError(f"{where}: mode '{m.name}' records events, which SpaceEx cannot express")
    for tr in a.transitions:
        if tr.priority:
            raise ModelError(f"{where}: transition '{tr.name}' has priority {tr.priority}; SpaceEx has no priorities")
        if tr.foreach:
            raise ModelError(f"{where}: transition '{tr.name}' is a family (foreach); write its members out")
    if any(isinstance(v, tuple) for v in a.params.values()):
        raise ModelError(f"{where}: parameter arrays have no SpaceEx equivalent")
    if not _IDENTIFIER.fullmatch(a.name):
        raise ModelError(f"{where}: the name '{a.name}' is not a SpaceEx component id (letters, digits and _)")
    base = ET.SubElement(root, "component", {"id": a.name})
    base.append(ET.Comment(WRITTEN_MARK))
    if a.discrete:
        # SpaceEx has reals only: the integer-valued states are named for the way back
        base.append(ET.Comment(f"hybrid: discrete {' '.join(a.discrete)}"))
    if a.description:
        ET.SubElement(base, "note").text = a.description
    states = list(a.states) + list(a.discrete)
    for s in states:
        attributes = {"name": s, "type": "real", "local": "false", "d1": "1", "d2": "1", "dynamics": "any"}
        if s in read:
            attributes["controlled"] = "false"
        ET.SubElement(base, "param", attributes)
    for u in a.inputs:
        ET.SubElement(base, "param", {"name": u, "type": "real", "local": "false", "d1": "1", "d2": "1",
                                      "dynamics": "any", "controlled": "false"})
    # an input another component drives (one of its states) is a read there: no bounds (SpaceEx
    # would stop the flow at the range's end, hybrid's composition drops the range)
    free = {u: r for u, r in a.inputs.items() if u not in read}
    bounds = [f"{u} >= {low!r} & {u} <= {high!r}" for u, (low, high) in free.items()]
    for u, (low, high) in free.items():
        # the range itself, which the invariants' bounds cannot tell from the model's own
        base.append(ET.Comment(f"hybrid: input {u} [{low!r}, {high!r}]"))
    for p in a.params:
        ET.SubElement(base, "param", {"name": p, "type": "real", "local": "false", "d1": "1", "d2": "1",
                                      "dynamics": "const"})
    labels = list(dict.fromkeys(tr.label for tr in a.transitions if tr.label))
    for label in labels:
        if not _IDENTIFIER.fullmatch(label):
            raise ModelError(f"{where}: label '{label}' is not a SpaceEx name (letters, digits and _)")
    for m in a.modes:
        if not _IDENTIFIER.fullmatch(m.name):
            raise ModelError(f"{where}: mode '{m.name}' is not a SpaceEx location name (letters, digits and _)")
    for label in labels:
        ET.SubElement(base, "param", {"name": label, "type": "label", "local": "false"})
    ids = {m.name: str(k + 1) for k, m in enumerate(a.modes)}
    for m in a.modes:
        loc = ET.SubElement(base, "location", {"id": ids[m.name], "name": m.name})
        # an input is a variable no flow constrains, bounded in every invariant
        invariant = ([_to_spaceex(m.invariant, f"{where}, mode '{m.name}', invariant")] if m.invariant else []) + bounds
        if invariant:
            ET.SubElement(loc, "invariant").text = " & ".join(invariant)
        flows = [f"{s}' == {_to_spaceex(m.flow.get(s, '0'), f'{where}, mode {m.name!r}, flow')}" for s in states
                 if s not in read]
        ET.SubElement(loc, "flow").text = " & ".join(flows)
    for tr in a.transitions:
        element = ET.SubElement(base, "transition", {"source": ids[tr.source], "target": ids[tr.target]})
        if tr.urgent:
            # SpaceEx's transitions may fire whenever their guard holds; the comment (which SpaceEx
            # ignores) keeps hybrid's urgency for the way back
            element.append(ET.Comment(URGENT_MARK))
        if tr.label:
            ET.SubElement(element, "label").text = tr.label
        if tr.guard.strip() == "False":
            raise ModelError(f"{where}: transition '{tr.name}' has the guard False (it never fires); leave it out")
        if tr.guard.strip() != "True":  # SpaceEx: no guard is always true
            ET.SubElement(element, "guard").text = _to_spaceex(tr.guard, f"{where}, transition '{tr.name}', guard")
        if tr.reset:
            ET.SubElement(element, "assignment").text = " & ".join(
                f"{s}' := {_to_spaceex(e, f'{where}, transition {tr.name!r}, reset')}" for s, e in tr.reset.items())
    return labels
