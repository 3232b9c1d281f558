"""Hypothesis strategies for navigation scenes (composable values, as Hypothesis's own).

>>> from hypothesis import find
>>> s = find(scenes_near_the_line(), lambda s: len(s.obstacles) >= 2)
>>> len(s.obstacles)
2
"""

from __future__ import annotations

import math

from hypothesis import assume
from hypothesis import strategies as st

from .scenario import Obstacle, Scenario, bodies_overlap


@st.composite
def scenes_near_the_line(draw, max_obstacles: int = 4) -> Scenario:
    """1..max_obstacles ellipses (the spec's size ranges) whose centres lie within 2.5 m of the
    line from the start (1, 1) to the target (19, 19), bodies not overlapping (as the spec's
    generator requires); Hypothesis shrinks towards fewer, rounder, more central obstacles."""
    n = draw(st.integers(1, max_obstacles))
    obstacles = []
    for _ in range(n):
        along = draw(st.floats(0.2, 0.8))
        across = draw(st.floats(-2.5, 2.5))
        a = draw(st.floats(0.4, 1.2))
        b = max(0.2, draw(st.floats(0.2, 1.0)) * a)
        obstacles.append(Obstacle(round(1 + 18 * along + across / math.sqrt(2), 3),
                                  round(1 + 18 * along - across / math.sqrt(2), 3),
                                  round(a, 3), round(min(a, b), 3), round(draw(st.floats(0, math.pi)), 3)))
    assume(not any(bodies_overlap(p, q) for k, p in enumerate(obstacles) for q in obstacles[k + 1:]))
    return Scenario(obstacles=tuple(obstacles))


@st.composite
def scenarios(draw, n_obstacles: int | tuple[int, int] = (1, 10), box: tuple[float, float] = (3.0, 17.0)) -> Scenario:
    """Random environments of the spec's distribution (docs/navigation.md): centres in box²,
    A in [0.4, 1.2], B in [0.2, A], any angle; no influence ellipse contains the start or
    the target and no two bodies overlap.  Shrinks towards fewer, smaller, rounder obstacles.
    (It lives here, not in verification.strategies, because verification imports no model.)"""
    from .scenario import influence_contains

    low, high = (n_obstacles, n_obstacles) if isinstance(n_obstacles, int) else n_obstacles
    n = draw(st.integers(low, high))
    base = Scenario()
    obstacles = []
    for _ in range(n):
        a = draw(st.floats(0.4, 1.2))
        o = Obstacle(round(draw(st.floats(*box)), 3), round(draw(st.floats(*box)), 3), round(a, 3),
                     round(max(0.2, min(a, draw(st.floats(0.2, 1.2)))), 3), round(draw(st.floats(0, math.pi)), 3))
        assume(not influence_contains(o, base.params, *base.start[:2]))
        assume(not influence_contains(o, base.params, *base.target))
        obstacles.append(o)
    assume(not any(bodies_overlap(p, q) for k, p in enumerate(obstacles) for q in obstacles[k + 1:]))
    return Scenario(obstacles=tuple(obstacles))


@st.composite
def narrow_gaps(draw, max_pairs: int = 2) -> Scenario:
    """1..max_pairs pairs of round obstacles near the start-target line whose bodies are
    closer to each other than the robot's diameter (a gap of 0.02 to 0.6 m, 2 R_R = 0.6):
    the robot cannot pass between them, which is where the paper's rules collide.  The
    pairs do not overlap each other, and no influence ellipse holds the start or target."""
    from .scenario import influence_contains

    base = Scenario()
    obstacles: list[Obstacle] = []
    for _ in range(draw(st.integers(1, max_pairs))):
        along = draw(st.floats(0.25, 0.75))
        across = draw(st.floats(-1.5, 1.5))
        r1, r2 = draw(st.floats(0.4, 1.2)), draw(st.floats(0.4, 1.2))
        gap = draw(st.floats(0.02, 0.6))
        angle = draw(st.floats(0, 2 * math.pi))
        h1, k1 = 1 + 18 * along + across / math.sqrt(2), 1 + 18 * along - across / math.sqrt(2)
        far = r1 + r2 + gap
        pair = [Obstacle(round(h1, 3), round(k1, 3), round(r1, 3), round(r1, 3)),
                Obstacle(round(h1 + far * math.cos(angle), 3), round(k1 + far * math.sin(angle), 3),
                         round(r2, 3), round(r2, 3))]
        obstacles.extend(pair)
    for o in obstacles:
        assume(not influence_contains(o, base.params, *base.start[:2]))
        assume(not influence_contains(o, base.params, *base.target))
    assume(not any(bodies_overlap(p, q) for k, p in enumerate(obstacles) for q in obstacles[k + 1:]))
    return Scenario(obstacles=tuple(obstacles))


def scenes_to_falsify() -> st.SearchStrategy:
    """What the safety property is searched over (issue 12): scenes near the line, narrow
    gaps, and the spec's random environments (1-10 obstacles)."""
    return st.one_of(scenes_near_the_line(), narrow_gaps(), scenarios())
