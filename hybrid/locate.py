"""Inside a solver step: the scan for crossings, its refinement, and locating
(docs/semantics.md, "Finding crossings inside a solver step" and "Located
crossings").

A step that ``step_check`` flags is scanned at ``event_samples`` interior
points of its dense output (one compiled call, hybrid.crossing).  Then, in
time order, each sub-interval is

* refined (scanned again at as many points inside it) while some relation is
  *uncertified* on it, or on the interval it was cut from, and it is longer
  than the resolution limit (:func:`resolution`), within a budget of
  ``REFINEMENTS`` scans per step: a crossing is trusted to a
  cubic only when two nested levels agree that the cubic is the relation's
  (one level can be fooled by aliasing: a relation oscillating a whole number
  of times between two points can match their values and derivatives), so
  that the scan never relies on the step being short;
* located when some relation changes truth on it or has a hidden pair of
  crossings: the crossings are found with ``brentq`` on the dense output and
  the state is taken on their far side (:func:`far_side`);
* otherwise passed, releasing the held-back transition when its guard is
  seen false.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import optimize

from .interpolant import points_interpolant, scalar_interpolant
from .runtime import EPS, ModeRuntime, any_true, finite

TINY = 5e-324
# Refinement scans per solver step at most: near the rounding level of a relation the
# tests can stay uncertain at every level, and the scan would branch to its limit.
REFINEMENTS = 64


def resolution(t_a: float, t_b: float, step: float) -> float:
    """The shortest sub-interval worth refining: a millionth of the solver step, and
    never below 64 ulps of t (where the dense output itself is rounding)."""
    return max(1e-6 * step, 64.0 * EPS * max(abs(t_a), abs(t_b)))


def sign(value: float) -> float:
    """``np.sign`` of a float, without numpy's scalar overhead (a zero or NaN is returned as it is:
    -0.0 where np.sign gives 0.0, equal under ``==``, which is all the sign is used with)."""
    return 1.0 if value > 0.0 else -1.0 if value < 0.0 else value


def beyond(value: float, side: float) -> bool:
    """``value`` has the sign ``side`` (1 or -1) or is zero: ``value == 0 or np.sign(value) ==
    side`` without numpy's scalar overhead (NaN is on neither side)."""
    return value == 0.0 or (value > 0.0 if side > 0.0 else value < 0.0 if side < 0.0 else False)


def far_side(f: Callable[[float], float], root: float, t_end: float, side: float) -> float:
    """The first time from ``root`` towards ``t_end`` at which ``f`` has the sign ``side``
    of the bracket's far end (or is zero), in steps of a few ulps doubling: brentq
    returns a point within its tolerance of the crossing, on either side; the guard
    and the reset must see the state after it (also past a jump of f, such as an argmin)."""
    if beyond(f(root), side):
        return root
    step = max(math.ulp(abs(root)), TINY)
    while (root < t_end) if t_end > root else False:
        candidate = min(root + step, t_end)
        if beyond(f(candidate), side):
            return candidate
        step *= 2.0
    return t_end


def first_far(f: Callable[[float], float], far: float, near: float, side: float) -> float:
    """``far`` (where ``f`` has the sign ``side``, or is zero) moved back to the first such
    float after ``near``: brentq stops within ``xtol + 4 eps |t|`` of the root, up to ten ulps
    of it where the bracket's ends are larger than the root (small times).  One evaluation
    when ``far`` is already there."""
    probe = math.nextafter(far, near)
    if probe <= near or not beyond(f(probe), side) or beyond(f(near), side):
        return far
    hi = probe
    while True:
        middle = 0.5 * (near + hi)
        if middle <= near or middle >= hi:
            return hi
        if beyond(f(middle), side):
            hi = middle
        else:
            near = middle


class _Lazy:
    """``scalar_interpolant(dense_of())``, made at its first call: a step located in C never calls it."""

    __slots__ = ("dense_of", "interpolant")

    def __init__(self, dense_of) -> None:
        self.dense_of, self.interpolant = dense_of, None

    def __call__(self, t: float) -> np.ndarray:
        if self.interpolant is None:
            self.interpolant = scalar_interpolant(self.dense_of())
        return self.interpolant(t)


class Scanner:
    """Scans a flagged step for the run ``run`` (which supplies the state buffer,
    relation evaluation, failures and event recording)."""

    def __init__(self, run) -> None:
        self.run = run
        self.points_of = None  # (dense output, its interpolant at many points): refinements reuse it

    def step(self, rt: ModeRuntime, dense, t_a: float, y_a: np.ndarray, t_b: float, y_b: np.ndarray, discrete: np.ndarray, disarmed: int | None, resolved: bool = True):
        """Returns (t, y, disarmed, stop, enabled) of what fires first in the step, or
        (None, None, disarmed, None, None) when nothing does; ``resolved``: no relation
        is uncertified over the whole step."""
        limit = resolution(t_a, t_b, t_b - t_a)
        self.budget = REFINEMENTS
        found, disarmed = self.interval(rt, dense, None, t_a, y_a, t_b, y_b, discrete, disarmed, limit, resolved)
        if found is not None:
            return found
        return None, None, disarmed, None, None

    def direct(self, rt: ModeRuntime, dense_of, t_a: float, y_a: np.ndarray, t_b: float, y_b: np.ndarray,
               R_a: np.ndarray, R_b: np.ndarray, discrete: np.ndarray, disarmed: int | None):
        """A step whose every moving relation crosses exactly once (``step_check``'s
        ``direct``): its flips are located on the whole step, with the ends' (reduced)
        relation states, as a scan would locate them on the one sub-interval holding them.
        ``dense_of()`` gives the step's dense output (called only if a crossing is located in
        Python)."""
        truth_b = rt.truth(t_b, R_b)
        flips = rt.changes(R_a, R_b, rt.truth(t_a, R_a), truth_b)
        # (R_a and R_b are the per-step check's buffers, which nothing writes while the step is located)
        found, disarmed = self.bracket(rt, _Lazy(dense_of), t_a, t_b, y_a, y_b, R_a, R_b, flips, discrete, disarmed,
                                       truth_b)
        if found is not None:
            return found
        disarmed = rt.still_held(disarmed, truth_b)
        if rt.events:
            self.run.track_events(rt, R_b)
        return None, None, disarmed, None, None

    def interval(self, rt, dense, y_of, t_a, y_a, t_b, y_b, discrete, disarmed, limit, resolved):
        run, nc = self.run, self.run.nc
        Z = rt.Z
        # the discrete, parameter and input columns of z, which stay put during a flow (its time
        # and continuous columns are the scan's own, below)
        Z[:] = run.z
        ts = t_a + (t_b - t_a) * rt.fractions
        ts[-1] = t_b
        Z[:, 0] = ts
        Z[0, 1:1 + nc] = y_a
        Z[-1, 1:1 + nc] = y_b
        if rt.samples:
            if self.points_of is None or self.points_of[0] is not dense:
                self.points_of = (dense, points_interpolant(dense))
            Z[1:-1, 1:1 + nc] = self.points_of[1](ts[1:-1]).reshape(-1, rt.samples)[:nc].T
        rt.scan()
        run.counts["scans"] += 1
        R, changed, hidden, uncertified, status = rt.scan_views
        Y = Z[:, 1:1 + nc]
        if not finite(R):
            k = int(np.nonzero(~np.isfinite(R).all(axis=1))[0][0])
            run.not_finite_relations(rt, ts[k], Y[k].copy(), R[k], discrete)
        flagged = status[:, 0].tolist()
        if not any(flagged) and disarmed is None and not rt.events:
            return None, disarmed
        copied = False
        for k in range(len(ts) - 1):
            if flagged[k]:
                if y_of is None:
                    y_of = scalar_interpolant(dense)
                left_t, right_t = ts[k], ts[k + 1]
                alone = not any_true(uncertified[k])
                if not (alone and resolved) and right_t - left_t > limit and self.budget > 0:
                    if not copied:
                        # The refinement scans into the same buffers (nothing else writes them).
                        R, changed, hidden, uncertified, Y = (a.copy() for a in (R, changed, hidden, uncertified, Y))
                        copied = True
                    self.budget -= 1
                    found, disarmed = self.interval(rt, dense, y_of, left_t, Y[k], right_t, Y[k + 1], discrete,
                                                    disarmed, limit, alone)
                    if found is not None:
                        return found, disarmed
                    continue
                found, disarmed = self.examine(rt, y_of, left_t, right_t, Y[k], Y[k + 1], R[k], R[k + 1],
                                               changed[k] != 0, hidden[k], discrete, disarmed)
                if found is not None:
                    return found, disarmed
            if disarmed is not None:
                disarmed = rt.still_held(disarmed, rt.truth(ts[k + 1], R[k + 1]))
            if rt.events:
                run.track_events(rt, R[k + 1])
        return None, disarmed

    def examine(self, rt, y_of, left_t, right_t, y_left, y_right, R_left, R_right, flips, hidden, discrete,
                disarmed):
        """A sub-interval with a truth change or a hidden crossing: probe, then locate.
        Returns (what fires, the held-back transition after the sub-interval)."""
        if any_true(flips):
            return self.bracket(rt, y_of, left_t, right_t, y_left, y_right, R_left, R_right, flips, discrete,
                                disarmed)
        s_star = hidden.min()
        if s_star >= 1.0:
            return None, disarmed
        # A hidden pair: probe at the fit's extremum; if the truth differs there, the pair is
        # two brackets, [left, probe] and [probe, right], taken in time order.
        t_star = left_t + s_star * (right_t - left_t)
        y_star = y_of(t_star)[:self.run.nc]
        R_star = self.run.state_at(rt, t_star, y_star)
        truth_star = rt.truth(t_star, R_star)
        flips = rt.changes(R_left, R_star, rt.truth(left_t, R_left), truth_star) & (hidden < 1.0)
        if not any_true(flips):
            return None, disarmed
        found, disarmed = self.bracket(rt, y_of, left_t, t_star, y_left, y_star, R_left, R_star, flips, discrete,
                                       disarmed)
        if found is not None:
            return found, disarmed
        if disarmed is not None:
            disarmed = rt.still_held(disarmed, truth_star)
        if rt.events:
            self.run.track_events(rt, R_star)
        back = rt.changes(R_star, R_right, truth_star, rt.truth(right_t, R_right))
        if not any_true(back):
            return None, disarmed
        return self.bracket(rt, y_of, t_star, right_t, y_star, y_right, R_star, R_right, back, discrete, disarmed)

    def bracket(self, rt, y_of, left_t, right_t, y_left, y_right, R_left, R_right, flips, discrete, disarmed,
                truth_right=None):
        """``truth_right``: the truth at the right end, where the caller has it."""
        if truth_right is None:
            truth_right = rt.truth(right_t, R_right)
        flipped = flips.nonzero()[0]
        if (flipped.size == 1 and rt.ordered[flipped[0]] and not rt.is_event[flipped[0]]
                and rt.quiet(truth_right, disarmed)):
            # One inequality flipped and nothing holds after it: nothing could fire in
            # between, so there is no need to locate the flip.
            return None, disarmed
        found = self.locate(rt, y_of, left_t, right_t, y_left, y_right, R_left, R_right, flips, discrete, disarmed,
                            truth_right)
        return found, disarmed

    def locate(self, rt: ModeRuntime, y_of, t_a: float, t_b: float, y_a: np.ndarray, y_b: np.ndarray,
               R_a: np.ndarray, R_b: np.ndarray, changed: np.ndarray, discrete: np.ndarray, disarmed: int | None,
               truth_b: np.ndarray):
        """Find, in time order, the crossings of the changed relations in [t_a, t_b];
        record the events among them, and return the first at which a guard is
        enabled, the invariant is left, or a terminal event stops the run (None if
        nothing does); ``truth_b`` is the truth at t_b (from R_b)."""
        run, nc, m = self.run, self.run.nc, rt.m
        # Every point evaluated, by time: brentq's root is one of its own evaluations and is
        # then needed again (state and relations at the crossing), and the bracket's ends are
        # known already, so that brentq sees exactly the end values the bracket was chosen on.
        # brentq's iterations need the relations' values only (a fraction of the cost of the
        # full state, derivatives and all); the far-side decisions and the crossing's own point
        # use the full state, the one its truth is read from.
        points: dict[float, tuple[np.ndarray, np.ndarray]] = {t_a: (y_a, R_a), t_b: (y_b, R_b)}
        ys: dict[float, np.ndarray] = {t_a: y_a, t_b: y_b}
        values: dict[float, np.ndarray] = {t_a: R_a[:m], t_b: R_b[:m]}

        def at(time: float) -> np.ndarray:
            y = ys.get(time)
            if y is None:
                y = ys[time] = y_of(time)[:nc]
            return y

        def point(time: float) -> tuple[np.ndarray, np.ndarray]:
            hit = points.get(time)
            if hit is None:
                y = at(time)
                hit = points[time] = (y, run.state_at(rt, time, y))
            return hit

        def value(time: float) -> np.ndarray:
            hit = values.get(time)
            if hit is None:
                hit = values[time] = run.values_at(rt, time, at(time))
            return hit

        crossings: list[tuple[float, int, float]] = []
        found: dict[int, float] = {}
        g_a, g_b = R_a[:m].tolist(), R_b[:m].tolist()
        is_event, ordered = rt.event_flags, rt.ordered_flags
        signs = run.event_signs(rt)
        # On the compiled path the crossing is found in C on the step's dense output, the same three
        # stages (hybrid.stepper.ModeStepper.crossing).
        xtol = max(2.0 * EPS * max(abs(t_a), abs(t_b)), TINY)
        stepper = rt.stepper if run.backend == "compiled" else None
        if stepper is not None and not stepper.bracket(t_a, t_b, xtol, 4 * EPS):
            stepper = None
        for k in changed.nonzero()[0].tolist():
            side_b = sign(g_b[k])
            if is_event[k]:
                before = signs[k] if signs is not None else 0.0
                # An event is a change of the last non-zero sign (0: not known yet, at the
                # start of the run or after a jump, when any sign counts).
                if side_b == 0.0 or side_b == before:
                    continue
            partner = rt.negated.get(k)
            if partner in found and ordered[k]:
                crossings.append((found[partner], k, side_b))
                continue
            if sign(g_a[k]) == side_b:
                # The truth flipped inside the tolerance band without g changing sign: the
                # bracket's end is the first point known to have the new truth, on the
                # boundary to rounding.
                crossings.append((t_b, k, side_b))
                continue
            if g_a[k] == 0.0:
                crossings.append((t_a, k, side_b))
                continue
            if side_b == 0.0:
                crossings.append((t_b, k, side_b))
                continue
            if stepper is not None:
                # Found in C, and decided there on the C interpolation's state: the decisions at
                # the crossing read that state (the bracket's ends keep their own).
                root, y_root, R_root = stepper.crossing(k, g_a[k], g_b[k], side_b)
                if root not in points:
                    ys[root] = y_root
                    points[root] = (y_root, R_root)
            else:
                def f(time: float, k=k) -> float:
                    return point(time)[1][k]

                def f_value(time: float, k=k) -> float:
                    return value(time)[k]

                root = optimize.brentq(f_value, t_a, t_b, xtol=xtol, rtol=4 * EPS)
                root = far_side(f, root, t_b, side_b)
                root = first_far(f, root, max(t_a, root - xtol - 8.0 * EPS * abs(root)), side_b)
            crossings.append((root, k, side_b))
            found[k] = root
        crossings.sort()
        handled, count = 0, len(crossings)
        while handled < count:
            # Crossings a few rounding errors apart are one event (e.g. a distance crossing a
            # threshold and the argmin that depends on it): decide at the latest of them, on the
            # far side of all, so that the reset and the next mode see the state after the event.
            first = crossings[handled][0]
            window = 64 * EPS * max(abs(first), TINY)
            end = handled + 1
            while end < count and crossings[end][0] - first <= window:  # (sorted: the members are a run)
                end += 1
            members = crossings[handled:end]
            t_c = members[-1][0]
            handled = end
            y_c, R_c = point(t_c)
            if not finite(R_c):
                run.not_finite_relations(rt, t_c, y_c, R_c, discrete)
            stop = False
            for _, k, side in members:
                if is_event[k]:
                    stop |= run.record_event(rt, k, t_c, y_c, side)
            truth = rt.truth(t_c, R_c)
            # Just after the crossing: a crossing inequality has the truth of the bracket's end.
            after = truth.copy() if disarmed is not None else truth
            for _, k, _ in members:
                if ordered[k]:
                    after[k] = truth_b[k]
            values = rt.evaluate(after)
            if disarmed is not None and not (values[rt.position[disarmed]] and rt.guard_holds(disarmed, truth)):
                disarmed = None
            enabled = rt.enabled(values, disarmed)
            if enabled:
                return t_c, y_c, disarmed, "jump", enabled
            if not values[-1]:
                # Flow cannot go on: the transition just taken is no longer kept back.
                enabled = [rt.transitions[rt.position[disarmed]]] if (
                    disarmed is not None and values[rt.position[disarmed]]) else []
                return t_c, y_c, None, ("jump" if enabled else "blocked"), enabled or None
            if stop:
                return t_c, y_c, disarmed, "event", None
        return None
