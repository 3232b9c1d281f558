"""Figures of navigation runs (matplotlib)."""

from __future__ import annotations

import numpy as np

from .geometry import limit_cycle_track
from .model import APPROACH, DEPART
from .run import NavigationResult
from .scenario import Scenario

MODE_COLORS = {"attraction": "C0", APPROACH: "C1", DEPART: "C2", "target_reached": "C3"}


def ellipse_xy(h, k, a, b, omega, n=200):
    u = np.linspace(0, 2 * np.pi, n)
    c, s = np.cos(omega), np.sin(omega)
    return h + c * a * np.cos(u) - s * b * np.sin(u), k + s * a * np.cos(u) + c * b * np.sin(u)


def draw_scene(ax, scenario: Scenario, t: float = 0.0, labels: bool = True) -> None:
    """Bodies (filled), influence ellipses (dotted), start and target, each once in the legend;
    axes in metres."""
    p = scenario.params
    for n, o in enumerate(scenario.obstacles):
        h, k = o.centre(t)
        ax.fill(*ellipse_xy(h, k, o.A, o.B, o.omega), color="0.55", zorder=2, label="obstacle body" if n == 0 else None)
        ax.plot(*ellipse_xy(h, k, o.A + p.R_R + p.margin, o.B + p.R_R + p.margin, o.omega), color="0.7", lw=0.7,
                ls=":", zorder=1, label="influence ellipse" if n == 0 else None)
        if labels:
            ax.text(h, k, str(n), ha="center", va="center", fontsize=7, color="w", zorder=3)
    ax.plot(*ellipse_xy(*scenario.target, p.R_T, p.R_T, 0.0), color="C3", zorder=3, label="target")
    ax.plot(*scenario.start[:2], "ko", ms=4, zorder=3, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


def draw_run(ax, scenario: Scenario, result: NavigationResult, planned: bool = True, legend: bool = True,
             title: str | None = None) -> None:
    """The robot's path coloured by mode, with the limit-cycle track planned when each
    obstacle is first avoided (dashed), as in the paper's Fig. 4; the deepest point of a
    collision is marked.  ``title`` replaces the default one (outcome, switches, clearance)."""
    traj = result.trajectory
    draw_scene(ax, scenario)
    seen = set()
    for seg in traj._segments:
        if seg.t_end <= seg.t_start or not seg.interpolants:
            continue
        ts = np.linspace(seg.t_start, seg.t_end, max(2, int((seg.t_end - seg.t_start) / 0.05)))
        xy = np.array([traj.at(t, seg.j) for t in ts])
        pts = np.array([[s["x"], s["y"]] for s in xy])
        label = seg.mode if seg.mode not in seen else None
        seen.add(seg.mode)
        ax.plot(pts[:, 0], pts[:, 1], color=MODE_COLORS.get(seg.mode, "k"), lw=1.6, label=label, zorder=4)
    if planned:
        p = scenario.params
        first = {}
        for jp in traj.jumps:
            if jp.target == APPROACH and jp.label not in ("adapt v", "adapt w"):
                first.setdefault(int(jp.post["i"]), jp)
        for i, jp in first.items():
            o = scenario.obstacles[i]
            a, b = o.A + p.R_R + p.margin - p.xi, o.B + p.R_R + p.margin - p.xi
            track = limit_cycle_track(o, a, b, jp.post["dir"] > 0, (jp.pre["x"], jp.pre["y"]), p.field, duration=12.0)
            ax.plot(track[:, 0], track[:, 1], "k--", lw=0.7, zorder=3,
                    label="planned limit-cycle track" if i == next(iter(first)) else None)
    if result.collided:
        from .run import clearance

        t, clear = clearance(scenario, traj)
        k = int(np.argmin(clear))
        where = traj.at(t[k])
        ax.plot(where["x"], where["y"], "rx", ms=9, mew=2, zorder=6,
                label=f"collision ({clear[k]:.2f} m)")
    if legend:
        # Outside the drawing, so that no entry covers the path.
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
    ax.set_title(title or f"{len(scenario.obstacles)} obstacles: {result.outcome}, {result.switches} switches, "
                          f"min clearance {result.min_clearance:.3f} m", fontsize=9)
