"""Scalar evaluation of a scipy step's dense output, without its per-call overhead.

Root finding evaluates a step's interpolant at one time, a dozen times per
located event.  scipy's ``DenseOutput.__call__`` serves scalars and arrays
alike (``np.asarray``, shape dispatch, and for the Runge-Kutta and Radau
interpolants ``np.tile`` plus ``np.cumprod`` to build the powers of the
normalised time), which costs several times the polynomial itself.  Here the
same polynomials are evaluated for one scalar with the interpolant's own
coefficients; any other interpolant falls back to calling it.  The formulas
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
            t_old, h, y_old, Q = float(dense.t_old), float(dense.h), dense.y_old, dense.Q
            # Radau's Q already carries the step length (scipy: "we don't multiply by h").
            scale = h if kind is RkDenseOutput else 1.0
            powers = np.arange(1, Q.shape[1] + 1, dtype=float)

            def rk(t: float) -> np.ndarray:
                return scale * (Q @ (((t - t_old) / h) ** powers)) + y_old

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
