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
        flow = "\\n".join(f"{s}' = {e}" for s, e in mode.flow.items())
        inv = f"\\ninv: {mode.invariant}" if mode.invariant else ""
        label = f"{mode.name}\\n{flow}{inv}".replace('"', '\\"')
        shape = ", peripheries=2" if mode.terminal else ""
        lines.append(f'  {_quote(mode.name)} [label="{label}"{shape}];')
    lines.append(f"  __start -> {_quote(automaton.initial['mode'])};")
    for tr in automaton.transitions:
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
        lines.append(f"  {_quote(tr.source)} -> {_quote(tr.target)} [label={_quote(chr(10).join(parts))}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def draw(automaton: "Automaton", path: str, guards: bool | None = None) -> None:
    """Draw the mode graph to an image with matplotlib (no Graphviz needed).

    Parallel transitions share one arrow whose label lists them; a transition is
    shown by its label, or by its guard when it has none (``guards=True`` shows
    guards always; the default does so for small graphs only)."""
    import math

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    graph = mode_graph(automaton)
    n = len(graph)
    if guards is None:
        guards = graph.number_of_edges() <= 4
    size = 4.5 + 2.0 * math.sqrt(n)
    fig, ax = plt.subplots(figsize=(size + 2, size))
    if n > 2:
        pos = nx.circular_layout(graph, scale=1.0)
    else:
        pos = {node: (float(k), 0.0) for k, node in enumerate(graph)}
    centre = (sum(p[0] for p in pos.values()) / n, sum(p[1] for p in pos.values()) / n)
    colors = ["#cde" if not graph.nodes[v]["terminal"] else "#dec" for v in graph]
    nx.draw_networkx_nodes(graph, pos, ax=ax, node_color=colors, node_size=2600, edgecolors="k")
    nx.draw_networkx_labels(graph, pos, ax=ax, font_size=9)
    texts: dict[tuple[str, str], list[str]] = {}
    for u, v, data in graph.edges(data=True):
        name = data["label"] or ""
        if guards or not name:
            name = (name + "\n" if name else "") + f"[{data['guard']}]"
        if data["foreach"]:
            (index, over), = data["foreach"].items()
            name += f" (for each {index} in {over})"
        texts.setdefault((u, v), []).append(name)
    for (u, v), names in texts.items():
        (x0, y0), (x1, y1) = pos[u], pos[v]
        text = "\n".join(names)
        if u == v:
            # Self-loops point away from the layout's centre; networkx sizes them in screen
            # units, which overflow small figures, so they are drawn here.
            dx, dy = x0 - centre[0], y0 - centre[1]
            norm = math.hypot(dx, dy) or 1.0
            ux, uy = (dx / norm, dy / norm) if n > 1 else (0.0, 1.0)
            px, py = -uy, ux
            a = (x0 + 0.16 * ux + 0.1 * px, y0 + 0.16 * uy + 0.1 * py)
            b = (x0 + 0.16 * ux - 0.1 * px, y0 + 0.16 * uy - 0.1 * py)
            ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=14,
                                         connectionstyle="arc3,rad=-1.9", color="k"))
            lx, ly = x0 + 0.5 * ux, y0 + 0.5 * uy
        else:
            rad = 0.2
            nx.draw_networkx_edges(graph, pos, edgelist=[(u, v)], ax=ax, arrows=True, arrowsize=18,
                                   connectionstyle=f"arc3,rad={rad}", node_size=2600)
            # Midpoint of matplotlib's arc3 Bezier curve: chord middle + rad/2 * (dy, -dx).
            lx = (x0 + x1) / 2 + 0.5 * rad * (y1 - y0)
            ly = (y0 + y1) / 2 - 0.5 * rad * (x1 - x0)
        ax.text(lx, ly, text, ha="center", va="center", fontsize=7,
                bbox={"fc": "white", "ec": "0.8", "alpha": 0.9})
    ax.set_title(automaton.name)
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 0.9, max(xs) + 0.9)
    ax.set_ylim(min(ys) - 0.8, max(ys) + 0.8)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
