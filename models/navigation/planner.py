"""The "path planning for known environment" block of the paper's Fig. 1: a visibility
graph over the influence ellipses (networkx), shortest path by A*.

Nodes are the start, the target and ``per_obstacle`` points on each influence ellipse
inflated by ``inflate`` (so that they lie just outside it); an edge joins two nodes whose
segment meets no influence ellipse; its weight is its length.  The path's waypoints become
the attraction set-points of the navigation automaton (``build(..., waypoints=...)``).

>>> from models.navigation import Scenario, Obstacle
>>> scene = Scenario(obstacles=(Obstacle(10.0, 10.0, 1.0, 1.0),))
>>> path = plan(scene)
>>> path[-1], len(path) > 1
((19.0, 19.0), True)
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

from .scenario import Scenario


def _influence(scenario: Scenario, clearance: float | None = None):
    p = scenario.params
    grow = p.R_R + p.margin if clearance is None else clearance
    return [(o.h, o.k, o.A + grow, o.B + grow, o.omega) for o in scenario.obstacles]


def segments_clear(scenario: Scenario, a: np.ndarray, b: np.ndarray, clearance: float | None = None) -> np.ndarray:
    """For segments a[k] -> b[k] (arrays (n, 2)): True where no influence ellipse is met
    (the distance from each ellipse's centre to the segment, in its scaled frame, exceeds 1).
    ``clearance``: grow the bodies by this instead of R_R + margin."""
    clear = np.ones(len(a), dtype=bool)
    for h, k, ai, bi, om in _influence(scenario, clearance):
        c, s = math.cos(om), math.sin(om)
        pa = np.column_stack([(c * (a[:, 0] - h) + s * (a[:, 1] - k)) / ai, (-s * (a[:, 0] - h) + c * (a[:, 1] - k)) / bi])
        pb = np.column_stack([(c * (b[:, 0] - h) + s * (b[:, 1] - k)) / ai, (-s * (b[:, 0] - h) + c * (b[:, 1] - k)) / bi])
        d = pb - pa
        length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
        foot = np.clip(-np.sum(pa * d, axis=1) / length2, 0.0, 1.0)
        closest = pa + foot[:, None] * d
        clear &= np.sum(closest * closest, axis=1) > 1.0
    return clear


def visibility_graph(scenario: Scenario, per_obstacle: int = 16, inflate: float = 0.05,
                     clearance: float | None = None) -> nx.Graph:
    """The graph: nodes are (x, y) tuples; node attribute ``kind`` is start, target or corner.
    ``clearance``: the ellipses are the bodies grown by this (default R_R + margin: the
    influence ellipses)."""
    start, target = tuple(scenario.start[:2]), tuple(scenario.target)
    points = [start, target]
    u = np.linspace(0, 2 * math.pi, per_obstacle, endpoint=False)
    for h, k, ai, bi, om in _influence(scenario, clearance):
        c, s = math.cos(om), math.sin(om)
        ex, ey = (1 + inflate) * ai * np.cos(u), (1 + inflate) * bi * np.sin(u)
        points.extend(zip(h + c * ex - s * ey, k + s * ex + c * ey))
    pts = np.array(points)
    # Corners inside another influence ellipse are unusable.
    inside = np.zeros(len(pts), dtype=bool)
    for h, k, ai, bi, om in _influence(scenario, clearance):
        c, s = math.cos(om), math.sin(om)
        dx, dy = pts[:, 0] - h, pts[:, 1] - k
        inside |= ((c * dx + s * dy) / ai) ** 2 + ((-s * dx + c * dy) / bi) ** 2 <= 1.0
    inside[:2] = False
    keep = np.flatnonzero(~inside)
    graph = nx.Graph()
    for idx in keep:
        graph.add_node(tuple(map(float, pts[idx])), kind="start" if idx == 0 else "target" if idx == 1 else "corner")
    i, j = np.triu_indices(len(keep), k=1)
    a, b = pts[keep[i]], pts[keep[j]]
    ok = segments_clear(scenario, a, b, clearance)
    for p, q in zip(a[ok], b[ok]):
        graph.add_edge(tuple(map(float, p)), tuple(map(float, q)), weight=float(math.dist(p, q)))
    return graph


def plan(scenario: Scenario, per_obstacle: int = 16, inflate: float = 0.05) -> list[tuple[float, float]]:
    """Waypoints from the start to the target (the target last; the start excluded), by A*
    with the Euclidean heuristic; just the target when no path exists or none is needed."""
    graph = visibility_graph(scenario, per_obstacle, inflate)
    start, target = tuple(map(float, scenario.start[:2])), tuple(map(float, scenario.target))
    try:
        path = nx.astar_path(graph, start, target, heuristic=lambda p, q: math.dist(p, q), weight="weight")
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return [target]
    return [tuple(p) for p in path[1:]]


def collision_free_path_exists(scenario: Scenario, per_obstacle: int = 32) -> bool:
    """Is there a path from the start to the target on which the robot's body (radius R_R)
    touches no obstacle body?  Decided on the visibility graph of the bodies grown by R_R
    (the robot's configuration space), with corners 2 % outside each grown ellipse: a path
    found is a real one; a gap narrower than that is counted as closed."""
    graph = visibility_graph(scenario, per_obstacle, inflate=0.02, clearance=scenario.params.R_R)
    start, target = tuple(map(float, scenario.start[:2])), tuple(map(float, scenario.target))
    return start in graph and target in graph and nx.has_path(graph, start, target)


def path_length(scenario: Scenario, waypoints: list[tuple[float, float]]) -> float:
    pts = [tuple(scenario.start[:2])] + list(waypoints)
    return float(sum(math.dist(p, q) for p, q in zip(pts, pts[1:])))
