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


def draw(automaton: "Automaton", path: str) -> None:
    """Draw the mode graph to an image with matplotlib (no Graphviz needed)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    graph = mode_graph(automaton)
    fig, ax = plt.subplots(figsize=(max(4.5, 2.5 * len(graph)), 4))
    pos = nx.circular_layout(graph) if len(graph) > 2 else {n: (k, 0) for k, n in enumerate(graph)}
    colors = ["#cde" if not graph.nodes[n]["terminal"] else "#dec" for n in graph]
    nx.draw_networkx_nodes(graph, pos, ax=ax, node_color=colors, node_size=2600, edgecolors="k")
    nx.draw_networkx_labels(graph, pos, ax=ax, font_size=9)
    seen: dict[tuple[str, str], int] = {}
    for u, v, data in graph.edges(data=True):
        n = seen.get((u, v), 0)
        seen[(u, v)] = n + 1
        (x0, y0), (x1, y1) = pos[u], pos[v]
        text = (data["label"] + "\n" if data["label"] else "") + f"[{data['guard']}]"
        if u == v:
            # networkx sizes self-loops in screen units, which overflow small figures.
            from matplotlib.patches import FancyArrowPatch

            grow = 0.08 * n
            ax.add_patch(FancyArrowPatch((x0 - 0.1, y0 + 0.15), (x0 + 0.1, y0 + 0.15), arrowstyle="-|>",
                                         mutation_scale=14, connectionstyle=f"arc3,rad={-1.9 - grow}", color="k"))
            lx, ly = x0, y0 + 0.42 + grow
        else:
            rad = 0.2 + 0.12 * n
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
    ax.set_xlim(min(xs) - 0.6, max(xs) + 0.6)
    ax.set_ylim(min(ys) - 0.6, max(ys) + 0.7)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
