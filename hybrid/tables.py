"""Lookup tables in expressions: ``interp(grid, values, x)`` (linear, 1-D) and
``interp2(grid_x, grid_y, values, x, y)`` (bilinear, values with x varying fastest), through
CasADi's parametric interpolant.  Grids and values are parameter arrays (``with_params``
changes a table without touching the model's text); derivatives are exact (piecewise
constant); outside its grid a table extrapolates linearly (docs/dsl.md, "Lookup tables").

>>> import casadi as ca
>>> grid, values = [ca.SX(v) for v in (0.0, 1.0, 2.0)], [ca.SX(v) for v in (0.0, 1.0, 0.0)]
>>> float(ca.evalf(lookup([grid], values, [ca.SX(0.5)])))
0.5
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache

import casadi as ca

from . import limits
from .errors import ModelError

#: table function -> how many of its leading arguments are arrays (grids, then values)
TABLE_ARRAYS = {"interp": 2, "interp2": 3}
ARITY = {"interp": 3, "interp2": 5}
USAGE = {"interp": "interp(grid, values, x)", "interp2": "interp2(grid_x, grid_y, values, x, y)"}


@lru_cache(maxsize=None)
def _interpolant(shape: tuple[int, ...]) -> ca.Function:
    """A linear interpolant on a grid of this shape, its grid and values as inputs."""
    return ca.interpolant(f"table_{'x'.join(map(str, shape))}", "linear", list(shape), 1)


def shape_problem(fname: str, grids: Sequence[Sequence], values: Sequence) -> str | None:
    """Why these arrays do not make a table (None: they do)."""
    if any(len(g) < 2 for g in grids):
        return f"a grid of '{fname}' needs two or more points"
    cells = math.prod(len(g) for g in grids)
    if len(values) != cells:
        shape = " x ".join(str(len(g)) for g in grids)
        return (f"'{fname}' needs {cells} values for its {shape} grid, got {len(values)}"
                + (" (x varies fastest)" if len(grids) == 2 else ""))
    return None


def lookup(grids: Sequence[Sequence[ca.SX]], values: Sequence[ca.SX], at: Sequence[ca.SX]) -> ca.SX:
    """The table's value at the point ``at`` (one coordinate per grid)."""
    function = _interpolant(tuple(len(g) for g in grids))
    return function(ca.vertcat(*at), ca.vertcat(*[v for g in grids for v in g]), ca.vertcat(*values))


def check_grids(params: Mapping, grids) -> None:
    """The named parameter arrays, used as grids, increase strictly (CasADi's interpolant
    answers silently wrong values otherwise)."""
    for name in sorted(grids):
        values = params.get(name)
        if isinstance(values, tuple) and any(b <= a for a, b in zip(values, values[1:])):
            raise ModelError(f"parameter '{name}': the grid of a lookup table must increase strictly, "
                             f"got {limits.shown(repr(list(values)))}")
