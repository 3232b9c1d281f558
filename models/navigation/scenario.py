"""Scenarios: the robot's start, the target, the obstacles and the controller parameters.

>>> s = random_scenario(10, seed=3)
>>> len(s.obstacles), s.start, s.target
(10, (1.0, 1.0, 0.0), (19.0, 19.0))
>>> random_scenario(10, seed=3) == s
True
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Obstacle:
    """An elliptic obstacle: centre (h, k), semi-axes A >= B > 0, angle omega
    (counter-clockwise from world x to the major axis), and a constant centre
    velocity (vx, vy), zero for a static obstacle."""

    h: float
    k: float
    A: float
    B: float
    omega: float = 0.0
    vx: float = 0.0
    vy: float = 0.0

    def __post_init__(self) -> None:
        values = (self.h, self.k, self.A, self.B, self.omega, self.vx, self.vy)
        if not all(math.isfinite(float(v)) for v in values):
            raise ValueError(f"obstacle {self}: every value must be finite")
        if not self.A >= self.B > 0:
            raise ValueError(f"obstacle {self}: need A >= B > 0 (semi-axes)")

    def centre(self, t: float = 0.0) -> tuple[float, float]:
        return self.h + self.vx * t, self.k + self.vy * t

    def mirrored(self, point: tuple[float, float], direction: tuple[float, float]) -> "Obstacle":
        """The obstacle reflected in the line through ``point`` along ``direction``."""
        (h, k), (vx, vy) = _reflect((self.h, self.k), point, direction), _reflect_vector((self.vx, self.vy), direction)
        phi = math.atan2(direction[1], direction[0])
        return replace(self, h=h, k=k, omega=(2 * phi - self.omega) % math.pi, vx=vx, vy=vy)


@dataclass(frozen=True)
class Params:
    """Controller and robot parameters; defaults from docs/navigation.md (the spec's §8)."""

    v_max: float = 0.5        # m/s
    K_v: float = 0.1          # m
    K_p: float = 2.0          # 1/s
    R_R: float = 0.3          # robot radius, m
    margin: float = 0.4       # m
    R_T: float = 0.2          # target radius, m
    T_max: float = 3.0        # s
    eps: float = 1e-3
    p: float = 0.5
    xi: float = 0.1           # attractive orbit = influence ellipse shrunk by xi, m
    rho_g: float = 0.3        # orbit growth rate in the repulsive phase, m/s
    sensor: float = math.inf  # sensor range (inf: every obstacle is perceived)
    hysteresis: float = 0.01  # constrained at seg <= 1 - hysteresis, released at seg > 1 (our choice)
    switch_distance: float = 0.05  # another obstacle must be closer by this to take over, m (our choice)
    waypoint_radius: float = 0.5  # planned mode: the next waypoint is taken within this distance, m
    field: str = "scaled"     # limit-cycle field: "scaled" (default) or "printed" (eq. 7-8 as printed)
    # Which constrained obstacle to avoid: the closest "centre" (the spec's rule, §4) or the
    # closest influence "ellipse" (distance to its boundary along the ray from the centre).
    choice: str = "centre"
    # A watchdog (0: none): after this many switches while the robot stays within
    # stall_progress metres of where it was at the last mark, the run ends in the terminal mode
    # "stuck" (a robot that chatters between two obstacles reports it instead of switching
    # until the jump budget runs out).
    stall_switches: int = 0
    stall_progress: float = 0.5  # m

    def __post_init__(self) -> None:
        if self.field not in ("scaled", "printed"):
            raise ValueError("Params.field must be 'scaled' or 'printed'")
        if self.choice not in ("centre", "ellipse"):
            raise ValueError("Params.choice must be 'centre' or 'ellipse'")
        if not (isinstance(self.stall_switches, int) and self.stall_switches >= 0 and self.stall_progress > 0):
            raise ValueError("Params.stall_switches must be an integer >= 0 and stall_progress > 0")
        if not self.xi < self.p * self.margin:
            raise ValueError("Params: xi must stay below p * margin, so that the orbit lies where T(d) > 0")


#: Rule sets of the architecture: ``paper`` is the spec's (the reproduction), ``safe`` avoids
#: the obstacle whose influence ellipse is nearest instead of the one whose centre is
#: (docs/navigation.md, "The safe rules"): zero collisions in the 1000-environment study.
RULES: dict[str, dict[str, Any]] = {"paper": {"choice": "centre"},
                                    "safe": {"choice": "ellipse", "stall_switches": 200}}
DEFAULT_RULES = "safe"


def rules_params(rules: str, params: "Params | None" = None) -> "Params":
    """The parameters of a rule set (on top of ``params``, default the spec's)."""
    if rules not in RULES:
        raise ValueError(f"rules are one of {', '.join(RULES)}, not {rules!r}")
    return replace(params or Params(), **RULES[rules])


@dataclass(frozen=True)
class Scenario:
    start: tuple[float, float, float] = (1.0, 1.0, 0.0)   # x, y, heading
    target: tuple[float, float] = (19.0, 19.0)
    obstacles: tuple[Obstacle, ...] = ()
    params: Params = field(default_factory=Params)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "start", tuple(float(v) for v in self.start))
        object.__setattr__(self, "target", tuple(float(v) for v in self.target))

    def with_params(self, **changes: Any) -> "Scenario":
        return replace(self, params=replace(self.params, **changes))

    def mirrored(self) -> "Scenario":
        """The scene reflected in the line from the start to the target."""
        (x0, y0, heading), (xT, yT) = self.start, self.target
        direction = (xT - x0, yT - y0)
        phi = math.atan2(direction[1], direction[0])
        return replace(self, start=(x0, y0, 2 * phi - heading),
                       obstacles=tuple(o.mirrored((x0, y0), direction) for o in self.obstacles))

    def to_dict(self) -> dict[str, Any]:
        return {"start": list(self.start), "target": list(self.target),
                "obstacles": [asdict(o) for o in self.obstacles], "params": asdict(self.params)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Scenario":
        return cls(start=tuple(data["start"]), target=tuple(data["target"]),
                   obstacles=tuple(Obstacle(**o) for o in data["obstacles"]), params=Params(**data.get("params", {})))


def _reflect(q, point, direction):
    dx, dy = direction
    n = math.hypot(dx, dy)
    ux, uy = dx / n, dy / n
    px, py = q[0] - point[0], q[1] - point[1]
    along = px * ux + py * uy
    return point[0] + 2 * along * ux - px, point[1] + 2 * along * uy - py


def _reflect_vector(v, direction):
    return _reflect(v, (0.0, 0.0), direction)


def influence_contains(o: Obstacle, params: Params, x: float, y: float) -> bool:
    """Is (x, y) inside the obstacle's ellipse of influence?"""
    c, s = math.cos(o.omega), math.sin(o.omega)
    dx, dy = x - o.h, y - o.k
    xe, ye = c * dx + s * dy, -s * dx + c * dy
    a, b = o.A + params.R_R + params.margin, o.B + params.R_R + params.margin
    return (xe / a) ** 2 + (ye / b) ** 2 <= 1.0


def bodies_overlap(o1: Obstacle, o2: Obstacle, samples: int = 72) -> bool:
    """Do two obstacle ellipses overlap?  Boundary points of each are tested
    inside the other (exact for containment and for the overlaps of the sizes
    drawn here; 72 points per ellipse)."""
    def inside(o: Obstacle, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        c, s = math.cos(o.omega), math.sin(o.omega)
        dx, dy = px - o.h, py - o.k
        return ((c * dx + s * dy) / o.A) ** 2 + ((-s * dx + c * dy) / o.B) ** 2 <= 1.0

    def boundary(o: Obstacle) -> tuple[np.ndarray, np.ndarray]:
        u = np.linspace(0, 2 * math.pi, samples, endpoint=False)
        c, s = math.cos(o.omega), math.sin(o.omega)
        ex, ey = o.A * np.cos(u), o.B * np.sin(u)
        return o.h + c * ex - s * ey, o.k + s * ex + c * ey

    return bool(inside(o2, *boundary(o1)).any() or inside(o1, *boundary(o2)).any()
                or inside(o2, np.array([o1.h]), np.array([o1.k])).any())


def random_scenario(n_obstacles: int, seed: int, params: Params | None = None,
                    start: tuple[float, float, float] = (1.0, 1.0, 0.0),
                    target: tuple[float, float] = (19.0, 19.0), box: tuple[float, float] = (3.0, 17.0),
                    max_tries: int = 100_000, moving: float = 0.0,
                    speed: tuple[float, float] = (0.05, 0.2)) -> Scenario:
    """A random environment (docs/navigation.md): centres uniform in box², A ~ U[0.4, 1.2],
    B ~ U[0.2, A], omega ~ U[0, pi); an obstacle whose influence ellipse contains the
    start or the target, or whose body overlaps another's, is drawn again.  With
    ``moving`` > 0 each obstacle moves, with that probability, at a constant velocity of
    uniform direction and a speed in ``speed`` (m/s); the motion is drawn from a separate
    random stream, so the static layout of a seed is the same with or without motion."""
    params = params or Params()
    rng = np.random.default_rng(seed)
    obstacles: list[Obstacle] = []
    tries = 0
    while len(obstacles) < n_obstacles:
        tries += 1
        if tries > max_tries:
            raise ValueError(f"could not place {n_obstacles} obstacles in {max_tries} draws")
        h, k = rng.uniform(box[0], box[1], 2)
        A = rng.uniform(0.4, 1.2)
        B = rng.uniform(0.2, A)
        omega = rng.uniform(0.0, math.pi)
        o = Obstacle(float(h), float(k), float(A), float(B), float(omega))
        if influence_contains(o, params, start[0], start[1]) or influence_contains(o, params, *target):
            continue
        if any(bodies_overlap(o, other) for other in obstacles):
            continue
        obstacles.append(o)
    if moving > 0:
        motion = np.random.default_rng([seed, 1])
        moved = []
        for o in obstacles:
            moves, heading, v = motion.uniform() < moving, motion.uniform(0, 2 * math.pi), motion.uniform(*speed)
            moved.append(replace(o, vx=float(v * math.cos(heading)), vy=float(v * math.sin(heading))) if moves else o)
        obstacles = moved
    return Scenario(start=start, target=target, obstacles=tuple(obstacles), params=params)
