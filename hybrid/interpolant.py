"""Scalar evaluation of a scipy step's dense output, without its per-call overhead.

Root finding evaluates a step's interpolant at one time, a dozen times per
located event.  scipy's ``DenseOutput.__call__`` serves scalars and arrays
alike (``np.asarray``, shape dispatch, and for the Runge-Kutta and Radau
interpolants ``np.tile`` plus ``np.cumprod`` to build the powers of the
normalised time), which costs several times the polynomial itself.  Here the
same polynomials are evaluated for one scalar with the interpolant's own
coefficients; any other interpolant falls back to calling it.  The Runge-Kutta and
Radau ones take scipy's own operations (the powers as its cumulative product, its
``np.dot``), so one time or many give scipy's floats bit for bit; :func:`steps_at`, which
evaluates many steps at once (``einsum``), agrees to rounding.  The formulas
are scipy's (``scipy/integrate/_ivp/rk.py`` (RK23, RK45, DOP853), ``radau.py``,
``lsoda.py``; BDF's goes through scipy);
``tests/test_interpolant.py`` checks them against scipy for every method, so
a change of scipy's internals shows up as a failing test, not a wrong root.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate._ivp.lsoda import LsodaDenseOutput
from scipy.integrate._ivp.radau import RadauDenseOutput
from scipy.integrate._ivp.rk import Dop853DenseOutput, RkDenseOutput


def scalar_interpolant(dense) -> Callable[[float], np.ndarray]:
    """``y(t)`` for one float ``t`` from a step's dense output (``solver.dense_output()``).

    >>> import numpy as np
    >>> from scipy.integrate import RK45
    >>> solver = RK45(lambda t, y: -y, 0.0, np.array([1.0]), 1.0)
    >>> _ = solver.step()
    >>> dense = solver.dense_output()
    >>> t = 0.5 * (dense.t_old + dense.t)
    >>> bool(np.allclose(scalar_interpolant(dense)(t), dense(t), rtol=1e-15, atol=0.0))
    True
    """
    kind = type(dense)
    try:
        if kind is RkDenseOutput or kind is RadauDenseOutput:
            t_old, h, y_old, Q, scale = _polynomial(dense)
            order = Q.shape[1] - 1

            def rk(t: float) -> np.ndarray:
                # scipy's powers (np.cumprod: x, x*x, (x*x)*x, ...) and its np.dot, so the same floats
                x = (t - t_old) / h
                powers = [x]
                for _ in range(order):
                    powers.append(powers[-1] * x)
                return scale * np.dot(Q, powers) + y_old

            return rk
        if kind is Dop853DenseOutput:
            t_old, h, y_old = float(dense.t_old), float(dense.h), dense.y_old
            F_reversed = np.asarray(dense.F)[::-1]
            count = len(F_reversed)

            def dop853(t: float) -> np.ndarray:
                # scipy's nested form ((F[-1] x + F[-2])(1 - x) + ...) written as weights on the F rows.
                x = (t - t_old) / h
                weights = np.empty(count)
                product = 1.0
                for i in range(count - 1, -1, -1):
                    product *= x if i % 2 == 0 else 1.0 - x
                    weights[i] = product
                return weights @ F_reversed + y_old

            return dop853
        if kind is LsodaDenseOutput:
            t_new, h, yh, powers = float(dense.t), float(dense.h), dense.yh, dense.p.astype(float)

            def nordsieck(t: float) -> np.ndarray:
                return yh @ (((t - t_new) / h) ** powers)

            return nordsieck
    except AttributeError:  # another scipy layout: fall back to the public call
        pass
    return lambda t: np.asarray(dense(t)).reshape(-1)


def _polynomial(dense) -> tuple[float, float, np.ndarray, np.ndarray, float]:
    """(t_old, h, y_old, Q, scale) of a Runge-Kutta or Radau step: ``y = scale Q x^k + y_old``
    with ``x = (t - t_old) / h``; Radau's Q already carries the step length (scipy: "we
    don't multiply by h")."""
    h = float(dense.h)
    return float(dense.t_old), h, dense.y_old, dense.Q, (h if type(dense) is RkDenseOutput else 1.0)


def points_interpolant(dense) -> Callable[[np.ndarray], np.ndarray]:
    """``y(ts)`` (states by rows, times by columns, as ``dense(ts)``) for an array of times: the
    in-step scan's points.  The Runge-Kutta and Radau interpolants build the powers of the
    normalised times row by row, the products scipy's ``np.cumprod`` makes, without its
    ``np.tile`` (the same floats; tests/test_interpolant.py); the others are called.

    >>> import numpy as np
    >>> from scipy.integrate import RK45
    >>> solver = RK45(lambda t, y: -y, 0.0, np.array([1.0, 2.0]), 1.0)
    >>> _ = solver.step()
    >>> dense = solver.dense_output()
    >>> ts = np.linspace(dense.t_old, dense.t, 5)
    >>> bool(np.allclose(points_interpolant(dense)(ts), dense(ts), rtol=1e-15, atol=0.0))
    True
    """
    kind = type(dense)
    if kind is RkDenseOutput or kind is RadauDenseOutput:
        try:
            t_old, h, y_old, Q, scale = _polynomial(dense)
        except AttributeError:  # another scipy layout
            return lambda ts: np.asarray(dense(ts))
        order = Q.shape[1] - 1

        def many(ts: np.ndarray) -> np.ndarray:
            x = (ts - t_old) / h
            powers = np.empty((order + 1, len(x)))
            powers[0] = x
            for k in range(order):  # scipy's cumulative product, row by row
                np.multiply(powers[k], x, out=powers[k + 1])
            return scale * np.dot(Q, powers) + y_old[:, None]

        return many
    return lambda ts: np.asarray(dense(ts))


def steps_at(interpolants: list, which: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """The states at times ``ts`` (one row each), ``ts[i]`` in the step of ``interpolants[which[i]]``:
    a flow interval's dense outputs evaluated at once.  Runge-Kutta interpolants of one order
    (all of a run's RK45 steps) go through one vectorised polynomial; any other mix step by step.

    >>> import numpy as np
    >>> from scipy.integrate import RK45
    >>> solver, dense = RK45(lambda t, y: -y, 0.0, np.array([1.0]), 2.0), []
    >>> while solver.status == "running":
    ...     _ = solver.step()
    ...     dense.append(solver.dense_output())
    >>> ts = np.array([0.1, 0.7, 1.9])
    >>> which = np.array([next(k for k, d in enumerate(dense) if d.t_old <= t <= d.t) for t in ts])
    >>> scipy_values = [dense[k](t)[0] for k, t in zip(which, ts)]
    >>> bool(np.allclose(steps_at(dense, which, ts)[:, 0], scipy_values, rtol=1e-14, atol=0.0))
    True
    """
    used = np.unique(which)
    chosen = [interpolants[k] for k in used]
    if chosen and all(type(d) is RkDenseOutput for d in chosen) and len({d.Q.shape for d in chosen}) == 1:
        position = np.searchsorted(used, which)
        t_old = np.array([float(d.t_old) for d in chosen])[position]
        h = np.array([float(d.h) for d in chosen])[position]
        Q = np.stack([d.Q for d in chosen])[position]              # (points, n, order + 1)
        y_old = np.stack([d.y_old for d in chosen])[position]      # (points, n)
        x = (ts - t_old) / h
        p = np.empty((len(ts), Q.shape[2]))                          # (points, order + 1)
        p[:, 0] = x
        for k in range(Q.shape[2] - 1):  # scipy's cumulative product
            np.multiply(p[:, k], x, out=p[:, k + 1])
        return h[:, None] * np.einsum("pnk,pk->pn", Q, p) + y_old
    rows = None
    for k in used:
        sel = which == k
        values = np.asarray(interpolants[k](ts[sel])).reshape(-1, int(sel.sum())).T
        if rows is None:
            rows = np.empty((len(ts), values.shape[1]))
        rows[sel] = values
    return rows if rows is not None else np.empty((0, 0))
