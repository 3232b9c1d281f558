"""Branch and bound over a box: certify ``margin < 0`` (or ``<= 0``) on every point of a
region that satisfies a domain condition and lies outside an excluded ball.

Each box is, in this order, (1) *excluded* when it lies inside the ball, (2) *outside*
when the domain condition is false on all of it, (3) *bounded* when the enclosure of the
margin is below 0 — the smaller of the natural interval enclosure, the mean-value form
``m(c) + grad m(B) . (B - c)`` (only where the margin is continuous on the box), and the
same bound on a face of the box where the gradient's sign shows the maximum lies; or
else (4) checked at its centre in plain floating point (a violation there is a
counterexample) and halved across its widest side.  A box is named by its *path*: the
sequence of halvings (``"0L2R"``: lower half in dimension 0, then upper half in
dimension 2), so the leaves of the search tile the region exactly and a checker can
rebuild them.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from .intervals import _mul, _sub, evaluate, poly_enclosure
from .points import point_value
from .tape import Tape

_STEP = re.compile(r"(\d+)([LR])")


@dataclass
class Problem:
    """One condition to certify.  ``margin`` has one output; ``gradient`` one output per
    box dimension; ``domain`` the values g of the domain's relations (``tree`` combines
    their truth: ("rel", k, kind), ("and", [...]), ("or", [...]), ("not", x), ("const",
    b), ("if", c, a, b)); ``ball`` is (centre, radius) or None.  ``float_check(point)``
    evaluates (margin, domain holds) in plain floating point."""

    names: list[str]
    lower: list[float]
    upper: list[float]
    margin: Tape
    gradient: Tape
    strict: bool
    hessian: Tape | None = None  # row-major, n*n outputs: tightens the gradient by its own mean-value form
    poly: list | None = None  # the margin as an exact polynomial (intervals.polynomial_terms), where it is one
    poly_gradient: list | None = None
    domain: Tape | None = None
    tree: tuple | None = None
    ball: tuple[list[float], float] | None = None
    float_check: Callable | None = field(default=None, repr=False)
    #: g of the domain's equality relations at a point (plain floats), to look for points on h = 0.
    surface: Callable | None = field(default=None, repr=False)


@dataclass
class SearchResult:
    outcome: str  # proved, falsified, undecided
    leaves: list[list] = field(default_factory=list)  # [path, rule, upper bound, faces]
    undecided: list[tuple[str, list[float], list[float]]] = field(default_factory=list)
    counterexample: list[float] | None = None
    counter_margin: float | None = None
    boxes: int = 0
    seconds: float = 0.0
    worst_upper: float = -math.inf


def box_of(path: str, lower: Sequence[float], upper: Sequence[float]) -> tuple[list[float], list[float]]:
    """The box a path names, halving the region as the search does."""
    lo, hi = list(lower), list(upper)
    for dim, side in _STEP.findall(path):
        d = int(dim)
        mid = midpoint(lo[d], hi[d])
        if side == "L":
            hi[d] = mid
        else:
            lo[d] = mid
    return lo, hi


def midpoint(lo: float, hi: float) -> float:
    return lo + (hi - lo) / 2.0 if math.isfinite(hi - lo) else lo / 2.0 + hi / 2.0


def three_valued(tree, lo: list[float], hi: list[float]):
    """Truth of a domain tree on a box: True, False or None (undecided)."""
    kind = tree[0]
    if kind == "rel":
        _, k, rel = tree
        gl, gh = lo[k], hi[k]
        if gl != gl:
            return None
        if rel == "le":
            return True if gh <= 0.0 else False if gl > 0.0 else None
        if rel == "lt":
            return True if gh < 0.0 else False if gl >= 0.0 else None
        eq = True if gl == 0.0 == gh else False if (gl > 0.0 or gh < 0.0) else None
        return eq if rel == "eq" else (None if eq is None else not eq)
    if kind == "const":
        return tree[1]
    if kind == "not":
        v = three_valued(tree[1], lo, hi)
        return None if v is None else not v
    if kind == "if":
        c = three_valued(tree[1], lo, hi)
        a, b = three_valued(tree[2], lo, hi), three_valued(tree[3], lo, hi)
        if c is None:
            return a if a == b else None
        return a if c else b
    values = [three_valued(item, lo, hi) for item in tree[1]]
    if kind == "and":
        return False if False in values else True if all(v is True for v in values) else None
    return True if True in values else False if all(v is False for v in values) else None


def certified(value: float, strict: bool) -> bool:
    return value < 0.0 if strict else value <= 0.0


def upper_bound(problem: Problem, lo: list[float], hi: list[float], depth: int = 0) -> tuple[float, list]:
    """An upper bound of the margin on the box and the faces it was found on (a list of
    levels, each a list of [dimension, "L"|"R"] fixed at the lower/upper end)."""
    _, ohi, jumpy = evaluate(problem.margin, lo, hi)
    if ohi[0] != ohi[0]:
        return math.inf, []  # undefined somewhere on the box: nothing can be certified there
    bound = ohi[0]
    if problem.poly is not None and not certified(bound, problem.strict):
        high = poly_enclosure(problem.poly, lo, hi)[1]
        bound = min(bound, high) if high == high else bound
    if certified(bound, problem.strict) or jumpy:
        return bound, []
    glo, ghi, gradient_jumps = evaluate(problem.gradient, lo, hi)
    if problem.poly_gradient is not None:
        for d, terms in enumerate(problem.poly_gradient):
            a, b = poly_enclosure(terms, lo, hi)
            if a == a:
                glo[d], ghi[d] = (a, b) if glo[d] != glo[d] else (max(glo[d], a), min(ghi[d], b))
    centre = [midpoint(a, b) for a, b in zip(lo, hi)]
    # The gradient's own mean-value form needs a continuous gradient (abs, max: sign jumps).
    if problem.hessian is not None and not gradient_jumps and any(not (a >= 0.0 or b <= 0.0)
                                                                  for a, b in zip(glo, ghi)):
        glo, ghi = refine_gradient(problem, lo, hi, centre, glo, ghi)
    fc = point_value(problem.margin, centre)[0]
    if fc.is_finite():
        mvf = float(fc.upper())
        mvf = math.nextafter(mvf, math.inf)
        for d in range(len(lo)):
            if lo[d] == hi[d]:
                continue
            if glo[d] != glo[d]:
                mvf = math.inf
                break
            offset = _sub(lo[d], hi[d], centre[d], centre[d])
            term = _mul(glo[d], ghi[d], *offset)[1]
            mvf = math.nextafter(mvf + term, math.inf)
        bound = min(bound, mvf)
    if certified(bound, problem.strict) or depth > len(lo):
        return bound, []
    fixes = []
    face_lo, face_hi = list(lo), list(hi)
    for d in range(len(lo)):
        if lo[d] == hi[d] or glo[d] != glo[d]:
            continue
        if glo[d] > 0.0:
            fixes.append([d, "R"])
            face_lo[d] = hi[d]
        elif ghi[d] < 0.0:
            fixes.append([d, "L"])
            face_hi[d] = lo[d]
    if fixes:
        face_bound, deeper = upper_bound(problem, face_lo, face_hi, depth + 1)
        if face_bound < bound:
            return face_bound, [fixes] + deeper
    return bound, []


def refine_gradient(problem: Problem, lo, hi, centre, glo, ghi):
    """The gradient's enclosure intersected with its mean-value form
    grad m(c) + H(B) (B - c): where the margin is quadratic near a tight point (V
    constant along the boundary of a guard, say), this decides the gradient's sign."""
    n = len(lo)
    hlo, hhi, jumpy = evaluate(problem.hessian, lo, hi)
    if jumpy:
        return glo, ghi
    at_centre = point_value(problem.gradient, centre)
    offsets = [_sub(lo[d], hi[d], centre[d], centre[d]) for d in range(n)]
    new_lo, new_hi = list(glo), list(ghi)
    for i in range(n):
        g = at_centre[i]
        if not g.is_finite():
            continue
        a, b = math.nextafter(float(g.lower()), -math.inf), math.nextafter(float(g.upper()), math.inf)
        for j in range(n):
            if lo[j] == hi[j]:
                continue
            hl, hh = hlo[i * n + j], hhi[i * n + j]
            if hl != hl:
                a, b = -math.inf, math.inf
                break
            tl, th = _mul(hl, hh, *offsets[j])
            if tl != tl:
                a, b = -math.inf, math.inf
                break
            a, b = math.nextafter(a + tl, -math.inf), math.nextafter(b + th, math.inf)
        if glo[i] != glo[i]:
            new_lo[i], new_hi[i] = a, b
        else:
            new_lo[i], new_hi[i] = max(glo[i], a), min(ghi[i], b)
    return new_lo, new_hi


def _inside_ball(problem: Problem, lo, hi) -> bool:
    if problem.ball is None:
        return False
    centre, radius = problem.ball
    total = 0.0
    for a, b, c in zip(lo, hi, centre):
        far = max(abs(a - c), abs(b - c))
        far = math.nextafter(far, math.inf)
        total = math.nextafter(total + math.nextafter(far * far, math.inf), math.inf)
    return total < math.nextafter(radius * radius, -math.inf)


def _in_ball_point(problem: Problem, point) -> bool:
    if problem.ball is None:
        return False
    centre, radius = problem.ball
    return sum((p - c) ** 2 for p, c in zip(point, centre)) < radius ** 2


def _violating_corner(problem: Problem, lo, hi):
    if problem.float_check is None:
        return None
    n = len(lo)
    moving = [d for d in range(n) if lo[d] < hi[d]][:10]
    for mask in range(2 ** len(moving)):
        point = list(lo)
        for bit, d in enumerate(moving):
            if mask >> bit & 1:
                point[d] = hi[d]
        if _in_ball_point(problem, point):
            continue
        value, holds = problem.float_check(point)
        if holds and value == value and not certified(value, problem.strict):
            return point, value
    if problem.surface is None:
        return None
    centre = [midpoint(a, b) for a, b in zip(lo, hi)]
    for d in moving:
        for k in range(len(problem.surface(centre))):
            point = _on_surface(problem, centre, d, lo[d], hi[d], k)
            if point is None:
                continue
            value, holds = problem.float_check(point)
            if holds and value == value and not certified(value, problem.strict):
                return point, value
    return None


def _on_surface(problem: Problem, centre, d, a, b, k):
    """A float point with the k-th equality relation exactly 0, by bisection along dimension d."""
    def g(v):
        point = list(centre)
        point[d] = v
        return problem.surface(point)[k]
    ga, gb = g(a), g(b)
    if ga == 0.0:
        b = a
    elif gb == 0.0:
        a = b
    elif not (ga < 0.0) != (gb < 0.0):
        return None
    while a != b:
        mid = midpoint(a, b)
        if mid in (a, b):
            break
        gm = g(mid)
        if gm == 0.0:
            a = b = mid
        elif (gm < 0.0) == (ga < 0.0):
            a, ga = mid, gm
        else:
            b = mid
    for v in (a, b):
        if g(v) == 0.0:
            point = list(centre)
            point[d] = v
            return point
    return None


def search(problem: Problem, *, prefix: str = "", max_boxes: int = 100_000, deadline: float | None = None,
           counter=None, tick: Callable[[int], None] | None = None) -> SearchResult:
    """Certify the problem on the box named ``prefix`` (the whole region by default)."""
    start = time.monotonic()
    result = SearchResult("proved")
    widths = [b - a for a, b in zip(problem.lower, problem.upper)]
    lo0, hi0 = box_of(prefix, problem.lower, problem.upper)
    queue = deque([(prefix, lo0, hi0)])
    pending = 0
    while queue:
        over = result.boxes >= max_boxes or (deadline is not None and time.time() > deadline)
        if counter is not None and not over:
            over = counter.value >= max_boxes
        if over:
            result.undecided.extend(queue)
            break
        path, lo, hi = queue.popleft()
        result.boxes += 1
        pending += 1
        if pending == 200:
            if counter is not None:
                with counter.get_lock():
                    counter.value += pending
            if tick is not None:
                tick(pending)
            pending = 0
        if _inside_ball(problem, lo, hi):
            result.leaves.append([path, "excluded", None, []])
            continue
        if problem.tree is not None:
            dlo, dhi, _ = evaluate(problem.domain, lo, hi)
            if three_valued(problem.tree, dlo, dhi) is False:
                result.leaves.append([path, "outside", None, []])
                continue
        bound, faces = upper_bound(problem, lo, hi)
        if certified(bound, problem.strict):
            result.leaves.append([path, "bound", bound, faces])
            result.worst_upper = max(result.worst_upper, bound)
            continue
        # The centre and the two extreme corners in plain floats: the corners reach guards
        # that hold only on the region's boundary (x <= 0 on x in [0, 10]).
        found = None
        for point in ([midpoint(a, b) for a, b in zip(lo, hi)], lo, hi):
            if problem.float_check is None or _in_ball_point(problem, point):
                continue
            value, holds = problem.float_check(point)
            if holds and value == value and not certified(value, problem.strict):
                found = (list(point), value)
                break
        if found is not None:
            result.outcome = "falsified"
            result.counterexample, result.counter_margin = found
            break
        dim = max(range(len(lo)), key=lambda d: (hi[d] - lo[d]) / widths[d] if widths[d] > 0 else -1.0)
        mid = midpoint(lo[dim], hi[dim])
        if not lo[dim] < mid < hi[dim] or (hi[dim] - lo[dim]) <= 1e-12 * widths[dim]:
            # Too small to halve: a violation here may sit on a measure-zero domain (h = 0
            # exactly), which only the box's corners can hit.
            corner = _violating_corner(problem, lo, hi)
            if corner is not None:
                result.outcome = "falsified"
                result.counterexample, result.counter_margin = corner
                break
            result.undecided.append((path, lo, hi))
            continue
        left_hi, right_lo = list(hi), list(lo)
        left_hi[dim], right_lo[dim] = mid, mid
        queue.append((f"{path}{dim}L", lo, left_hi))
        queue.append((f"{path}{dim}R", right_lo, hi))
    if tick is not None and pending:
        tick(pending)
    if counter is not None and pending:
        with counter.get_lock():
            counter.value += pending
    if result.outcome != "falsified" and result.undecided:
        result.outcome = "undecided"
    result.seconds = time.monotonic() - start
    return result


# ------------------------------------------------------------------ on several cores

_SHARED: dict = {}


def _worker(prefix: str) -> SearchResult:
    problem, max_boxes, deadline, counter = _SHARED["job"]
    return search(problem, prefix=prefix, max_boxes=max_boxes, deadline=deadline, counter=counter)


def search_parallel(problem: Problem, *, workers: int = 1, max_boxes: int = 100_000, time_limit: float = 60.0,
                    progress: Callable[[int], None] | None = None) -> SearchResult:
    """:func:`search` on ``workers`` processes: the region is first halved into a few
    boxes per worker, which the workers take in turn; they share the box budget and the
    deadline.  The leaves are merged into one tiling."""
    deadline = time.time() + time_limit
    if workers <= 1 or os.name != "posix":
        return search(problem, max_boxes=max_boxes, deadline=deadline, tick=progress)
    start = time.monotonic()
    seed = search(problem, max_boxes=8 * workers - 1, deadline=deadline, tick=progress)
    if seed.outcome == "falsified" or not seed.undecided:
        return seed
    # The seed stopped on its small budget: its open boxes (not its minimal-width ones) go out.
    prefixes = [path for path, _, _ in seed.undecided]
    context = multiprocessing.get_context("fork")
    counter = context.Value("q", seed.boxes)
    _SHARED["job"] = (problem, max_boxes, deadline, counter)
    merged = SearchResult("proved", leaves=list(seed.leaves), boxes=seed.boxes, worst_upper=seed.worst_upper)
    try:
        with context.Pool(workers) as pool:
            for part in pool.imap_unordered(_worker, prefixes):
                merged.boxes += part.boxes
                merged.leaves.extend(part.leaves)
                merged.undecided.extend(part.undecided)
                merged.worst_upper = max(merged.worst_upper, part.worst_upper)
                if progress is not None:
                    progress(part.boxes)
                if part.outcome == "falsified" and merged.counterexample is None:
                    merged.outcome = "falsified"
                    merged.counterexample, merged.counter_margin = part.counterexample, part.counter_margin
                    pool.terminate()
                    break
    finally:
        _SHARED.pop("job", None)
    if merged.outcome != "falsified" and merged.undecided:
        merged.outcome = "undecided"
    merged.seconds = time.monotonic() - start
    return merged
