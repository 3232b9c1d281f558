"""A mode's compiled functions bound to the run's buffers, and the rules that
decide on them: the tolerant truth of relations, urgency and priorities, and
holding back the transition just taken (docs/semantics.md, "Guards,
invariants and urgency", "Relations, zero crossings and the tolerance",
"After a jump")."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .analysis import ModeInfo, TransitionInfo
from .compile import Evaluator
from .crossing import split
from .conditions import RelationKinds, relations
from .trajectory import Segment

EPS = float(np.finfo(float).eps)


#: Up to this many entries, finite() tests them one by one in Python: a numpy reduction costs
#: about a microsecond whatever its size, several times the loop over a small mode's state.
_SMALL = 24


def finite(values: np.ndarray) -> bool:
    if values.size <= _SMALL:
        # A finite sum has finite terms (an infinite term makes it inf or nan); only an
        # overflowing sum of finite terms needs the test of each.
        terms = values.ravel().tolist()
        return math.isfinite(sum(terms)) or all(map(math.isfinite, terms))
    # The sum is finite when every term is (inf - inf is nan): one reduction on the hot
    # path; only an overflowing sum of finite terms needs the elementwise test.
    return math.isfinite(values.sum()) or bool(np.isfinite(values).all())


def any_true(values: np.ndarray) -> bool:
    """``values.any()`` of a 1-D array, several times faster on a small one (``nonzero``
    does not go through numpy's reduction machinery)."""
    return values.nonzero()[0].size > 0


class ModeRuntime:
    """One mode's compiled functions on the shared input buffer ``z``.

    The relation state ``R = [g; dg/dt; d2g/dt2; d3g/dt3; scale; noise; truth]`` (hybrid.crossing) is
    what every decision reads; ``truth(t, R)`` is the tolerant truth of each relation.
    """

    def __init__(self, info: ModeInfo, comp, z: np.ndarray, event_tol: float, samples: int, rtol: float,
                 atol: float) -> None:
        self.info = info
        self.name = info.name
        self.comp = comp
        self.z = z
        self.flow = Evaluator(comp.flow[info.name], z)
        self.tol_in = np.array([event_tol, rtol, atol])
        self.state = Evaluator(comp.relation_state[info.name], z, self.tol_in)
        self.step_state = Evaluator(comp.step_state[info.name], z, self.tol_in)
        self.values = Evaluator(comp.relation_values[info.name], z)
        self.m = m = len(info.relations)
        self.event_tol = event_tol
        self.samples = samples
        self.two_tier = split(m)
        if m:
            # prev = [t_a, event_tol, rtol, atol, R_a]: the step start, kept from the step before.
            self.prev = np.zeros(4 + 5 * m)
            self.prev[1:4] = self.tol_in
            self.check = Evaluator(comp.step_check[info.name], z, self.prev)
            self.points = samples + 2
            self.fractions = np.linspace(0.0, 1.0, self.points)
            self.Z = np.zeros((self.points, len(z)))
            self.scan = Evaluator(comp.step_scan(info.name, self.points), self.Z, self.tol_in)
            rows = (self.points,) + (self.points - 1,) * 4
            self.scan_views = tuple(a.reshape(n, -1) for a, n in zip(self.scan.results, rows))
        self.flagged_check: Evaluator | None = None  # built on the first flagged step
        self.resets = _Resets(comp, z)
        self.jacobian: Evaluator | None = None
        self.driver: tuple | None = None  # (flow, stepper options), built by the run on first use
        self.stepper = None  # the compiled path's C context (hybrid.stepper), built on first use
        self.kinds = RelationKinds([r.kind for r in info.relations], event_tol)
        self.ordered, self.ne, self.has_eq = self.kinds.ordered, self.kinds.ne, self.kinds.has_eq
        self.transitions = info.transitions
        self.position = {tr.number: k for k, tr in enumerate(info.transitions)}
        self.truth_in = np.zeros(m)
        self.conditions = Evaluator(comp.conditions[info.name], self.truth_in)
        self.negated = comp.negated[info.name]
        self.events = list(info.event_relations)
        self.is_event = np.zeros(m, dtype=bool)
        self.is_event[self.events] = True
        # the same as lists, for the loops over single relations (a numpy element costs more)
        self.event_flags, self.ordered_flags = self.is_event.tolist(), self.ordered.tolist()
        # the invariant's closed relations (positions), for leaving_now
        index = info.atom_index
        self.invariant_le = sorted({index[id(r)] for r in relations(info.invariant) if r.kind == "le"}) \
            if info.invariant is not None else []

    def flagged(self) -> tuple[bool, bool, bool]:
        """(status, direct, uncertain) of the step the per-step check just flagged, from
        ``prev`` to the check's own result and ``z`` (hybrid.crossing.step_flagged)."""
        if self.flagged_check is None:
            self.flagged_check = Evaluator(self.comp.step_flagged(self.name), self.prev, self.check.out, self.z)
        status, direct, uncertain = self.flagged_check()
        return status != 0.0, direct != 0.0, uncertain != 0.0

    # ------------------------------------------------------------ truth
    def truth(self, t: float, R: np.ndarray) -> np.ndarray:
        """The tolerant truth of each relation, computed with R by the compiled function."""
        # (astype(bool) is ``!= 0``, NaN included, at half a numpy comparison's cost)
        return R[len(R) - self.m:].astype(bool)

    def changes(self, R_a: np.ndarray, R_b: np.ndarray, truth_a: np.ndarray, truth_b: np.ndarray) -> np.ndarray:
        """Relations whose truth flips between two points (or, for eq/ne, whose sign does)."""
        changed = truth_a != truth_b
        if self.has_eq:
            m = self.m
            changed |= (np.sign(R_a[:m]) != np.sign(R_b[:m])) & ~self.ordered
        return changed

    def leaving_now(self, R: np.ndarray) -> bool:
        """Whether the flow would leave the invariant at once from the state of R: a closed
        relation of the invariant past its boundary (inside its tolerance, so it holds) and
        moving further out.  Found by a reviewer: from there the first solver step went
        outside by a whole step before the run stopped."""
        if not self.invariant_le:
            return False
        m = self.m
        values = R[:2 * m].tolist()  # g, then its rate
        past = [k for k in self.invariant_le if values[k] > 0.0 and values[m + k] > 0.0]
        if not past:
            return False
        truth = self.truth(0.0, R).copy()
        truth[past] = False
        return not self.evaluate(truth)[-1]

    # ------------------------------------------------------------ rules
    def evaluate(self, truth: np.ndarray) -> np.ndarray:
        """[guard of each outgoing transition..., invariant] as booleans (a new array)."""
        self.truth_in[:] = truth
        return self.conditions().astype(bool)

    def enabled(self, values: np.ndarray, disarmed: int | None) -> list[TransitionInfo]:
        """The transitions whose guards hold in ``values`` (from evaluate), the held-back one excepted."""
        holding = values[:-1].nonzero()[0].tolist()
        if not holding:
            return []
        transitions = self.transitions
        return [transitions[k] for k in holding if transitions[k].number != disarmed]

    def guard_holds(self, number: int, truth: np.ndarray) -> bool:
        return bool(self.evaluate(truth)[self.position[number]])

    def still_held(self, disarmed: int | None, truth: np.ndarray) -> int | None:
        """The held-back transition, released (None) once its guard is seen false."""
        return disarmed if disarmed is not None and self.guard_holds(disarmed, truth) else None

    def quiet(self, truth: np.ndarray, disarmed: int | None) -> bool:
        """The invariant holds and no armed guard does."""
        values = self.evaluate(truth)
        return bool(values[-1]) and not self.enabled(values, disarmed)


class _Resets(dict):
    """Transition number -> its reset's evaluator, built on first use."""

    def __init__(self, comp, z: np.ndarray) -> None:
        super().__init__()
        self.comp, self.z = comp, z

    def __missing__(self, number: int) -> Evaluator:
        evaluator = self[number] = Evaluator(self.comp.reset(number), self.z)
        return evaluator


def choose(enabled: list[TransitionInfo], ties: str) -> tuple[TransitionInfo, list[TransitionInfo]]:
    """Urgency and priorities: the enabled transition of largest priority, and all
    that share it (more than one is a tie, an error unless ``ties="declaration"``,
    which takes the first declared)."""
    if len(enabled) == 1:
        return enabled[0], enabled
    top = max(tr.priority for tr in enabled)
    best = [tr for tr in enabled if tr.priority == top]
    return best[0], best


class Recorder:
    """The samples, jumps, flow segments and event crossings of a run, as they happen."""

    def __init__(self, names: Sequence[str]) -> None:
        self.t: list[float] = []
        self.j: list[int] = []
        self.mode: list[str] = []
        self.x: list[np.ndarray] = []
        self.jumps: list[tuple] = []  # (t, j, source, target, label, pre, post): Jumps made by the trajectory
        self.segments: list[Segment] = []
        self.events: list = []
        self.names = tuple(names)

    def add(self, t: float, j: int, mode: str, x: np.ndarray, fresh: bool = False) -> None:
        """One sample; ``fresh``: x is a float array nothing else holds or writes (kept, not copied)."""
        self.t.append(float(t))
        self.j.append(j)
        self.mode.append(mode)
        self.x.append(x if fresh else np.array(x, dtype=float))

    def named(self, x: np.ndarray) -> dict[str, float]:
        return dict(zip(self.names, x.tolist() if isinstance(x, np.ndarray) else map(float, x)))
