"""The mode graph (networkx) and its Graphviz DOT text."""

from __future__ import annotations

from typing import TYPE_CHECKING

import networkx as nx

if TYPE_CHECKING:
    from .model import Automaton


def mode_graph(automaton: "Automaton") -> nx.MultiDiGraph:
    """Modes as nodes (with flow, invariant, terminal, initial), transitions as
    edges keyed by their position, with guard, reset, priority, label and
    foreach (a family stays one edge, so the graph stays readable).

    >>> from models import thermostat
    >>> g = thermostat.build().graph()
    >>> sorted(g.nodes), g.number_of_edges()
    (['heating', 'idle'], 2)
    """
    graph = nx.MultiDiGraph(name=automaton.name)
    for mode in automaton.modes:
        graph.add_node(mode.name, flow=dict(mode.flow), invariant=mode.invariant, terminal=mode.terminal,
                       outputs=dict(mode.outputs), initial=mode.name == automaton.initial["mode"])
    for k, tr in enumerate(automaton.transitions):
        graph.add_edge(tr.source, tr.target, key=k, guard=tr.guard, reset=dict(tr.reset), priority=tr.priority,
                       label=tr.label, foreach=dict(tr.foreach) if tr.foreach else None)
    return graph


def _quote(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def mode_text(mode) -> str:
    """A mode's box: its name, flow and invariant, one per line (the DOT node's label)."""
    lines = [mode.name] + [f"{s}' = {e}" for s, e in mode.flow.items()]
    if mode.invariant:
        lines.append(f"inv: {mode.invariant}")
    return "\n".join(lines)


def transition_text(tr) -> str:
    """A transition's label: its name, for-each, [guard], resets and priority, one per line."""
    parts = []
    if tr.label:
        parts.append(tr.label)
    if tr.foreach:
        (index, over), = tr.foreach.items()
        parts.append(f"for {index} in {over}")
    parts.append(f"[{tr.guard}]")
    if tr.reset:
        parts.append(", ".join(f"{s} := {e}" for s, e in tr.reset.items()))
    if tr.priority:
        parts.append(f"priority {tr.priority}")
    return "\n".join(parts)


def to_dot(automaton: "Automaton") -> str:
    """Graphviz DOT text of the mode graph (written here rather than through
    pydot/pygraphviz, which would add a dependency for a few lines of text).

    >>> from models import thermostat
    >>> print(to_dot(thermostat.build()).splitlines()[0])
    digraph "thermostat" {
    """
    lines = [f"digraph {_quote(automaton.name)} {{", "  rankdir=LR;", "  node [shape=box, style=rounded];"]
    lines.append('  __start [shape=point, label=""];')
    for mode in automaton.modes:
        shape = ", peripheries=2" if mode.terminal else ""
        lines.append(f"  {_quote(mode.name)} [label={_quote(mode_text(mode))}{shape}];")
    lines.append(f"  __start -> {_quote(automaton.initial['mode'])};")
    for tr in automaton.transitions:
        lines.append(f"  {_quote(tr.source)} -> {_quote(tr.target)} [label={_quote(transition_text(tr))}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def draw(automaton: "Automaton", path: str, *, engine: str = "auto") -> str:
    """Draw the mode graph to an image (.png, .svg or .pdf) carrying what the DOT carries:
    each mode's flow and invariant, each transition's label, guard, resets and priority,
    the initial-mode arrow, terminal modes doubled.  ``engine="graphviz"`` lays it out
    with Graphviz's ``dot`` program, ``"networkx"`` with matplotlib and networkx;
    ``"auto"`` (default) uses Graphviz when ``dot`` is installed.  Returns the engine used."""
    import shutil
    import subprocess

    if engine not in ("auto", "graphviz", "networkx"):
        raise ValueError(f"draw: engine must be 'auto', 'graphviz' or 'networkx', not {engine!r}")
    dot = shutil.which("dot")
    if engine == "graphviz" and dot is None:
        raise FileNotFoundError("draw: Graphviz's 'dot' program is not installed (engine='networkx' needs none)")
    if dot is not None and engine != "networkx":
        kind = str(path).rsplit(".", 1)[-1].lower()
        subprocess.run([dot, f"-T{kind}", "-o", str(path)], input=to_dot(automaton).encode(), check=True,
                       capture_output=True)
        return "graphviz"
    # A bare Figure (no pyplot): writing a file must not switch a notebook's backend.
    fig = draw_figure(automaton, pyplot=False)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return "networkx"


def draw_figure(automaton: "Automaton", *, pyplot: bool = True):
    """The mode graph as a matplotlib figure (networkx layout, modes as rounded boxes
    sized to their text, arrows clipped at the boxes, labels on white); ``pyplot=False``
    makes a bare ``Figure`` that no pyplot backend manages."""
    import math

    from matplotlib.figure import Figure

    graph = mode_graph(automaton)
    modes = {m.name: m for m in automaton.modes}
    n = len(graph)
    spread = 3.4 * max(1.0, math.sqrt(n) / 1.4)
    if n <= 2:
        pos = {node: (spread * k, 0.0) for k, node in enumerate(graph)}
    else:
        pos = {k: (spread * x, spread * y) for k, (x, y) in nx.circular_layout(graph).items()}
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    x_lim = (min(xs) - 2.4, max(xs) + 2.0)
    y_lim = (min(ys) - 1.8, max(ys) + 2.2)
    size = (min(1.25 * (x_lim[1] - x_lim[0]), 22), min(1.25 * (y_lim[1] - y_lim[0]), 22))
    if pyplot:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=size, layout="constrained")
    else:
        fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlim(*x_lim)
    ax.set_ylim(*y_lim)
    ax.axis("off")
    ax.set_title(automaton.name)
    boxes = {}
    for name, (x, y) in pos.items():
        mode = modes[name]
        boxes[name] = ax.text(x, y, mode_text(mode), ha="center", va="center", fontsize=8, zorder=3, gid="mode",
                              bbox={"boxstyle": "round,pad=0.5", "fc": "#dde9f5" if not mode.terminal else "#e3f0d8",
                                    "ec": "k", "lw": 2.2 if mode.terminal else 1.0})
    fig.draw_without_rendering()  # the boxes' sizes, for the loops and the initial arrow
    to_data = ax.transData.inverted()
    extent = {}
    for name, text in boxes.items():
        (a, b), (c, d) = to_data.transform(text.get_bbox_patch().get_window_extent())
        extent[name] = (min(a, c), min(b, d), max(a, c), max(b, d))
    centre = (sum(xs) / n, sum(ys) / n)
    labels: dict[tuple[str, str], list[str]] = {}
    for tr in automaton.transitions:
        labels.setdefault((tr.source, tr.target), []).append(transition_text(tr))
    arrow = {"arrowstyle": "-|>", "mutation_scale": 14, "color": "k", "lw": 1.0}
    for (u, v), texts in labels.items():
        text = "\n\n".join(texts)
        (x0, y0), (x1, y1) = pos[u], pos[v]
        if u == v:
            # A loop on the side of the box away from the layout's centre (the top for one mode).
            left, bottom, right, top = extent[u]
            up = y0 >= centre[1] or n == 1
            edge = top if up else bottom
            half = (right - left) / 4
            chord = 2 * half
            height = 0.8
            rad = (-2 if up else 2) * height / chord
            ax.annotate("", xy=(x0 + half, edge), xytext=(x0 - half, edge), zorder=2,
                        arrowprops=dict(arrow, connectionstyle=f"arc3,rad={rad}", shrinkA=0, shrinkB=0))
            lx, ly = x0, edge + (height + 0.1 if up else -height - 0.1)
            va = "bottom" if up else "top"
        else:
            rad = 0.25 if (v, u) in labels else 0.0
            ax.annotate("", xy=(x1, y1), xytext=(x0, y0), zorder=2,
                        arrowprops=dict(arrow, connectionstyle=f"arc3,rad={rad}", shrinkA=2, shrinkB=2,
                                        patchA=boxes[u].get_bbox_patch(), patchB=boxes[v].get_bbox_patch()))
            lx = (x0 + x1) / 2 + 0.5 * rad * (y1 - y0)
            ly = (y0 + y1) / 2 - 0.5 * rad * (x1 - x0)
            va = "center"
        ax.text(lx, ly, text, ha="center", va=va, fontsize=7, zorder=4, gid="transition",
                bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "0.75"})
    start = automaton.initial["mode"]
    left, bottom, right, top = extent[start]
    sy = (bottom + top) / 2
    ax.plot([left - 0.9], [sy], "ko", ms=5, zorder=3)
    ax.annotate("", xy=(left, sy), xytext=(left - 0.9, sy), gid="initial",
                arrowprops=dict(arrow, shrinkA=0, shrinkB=1))
    return fig
