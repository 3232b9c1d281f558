"""hybrid.interpolant evaluates scipy's dense outputs exactly as scipy does."""

import numpy as np
import pytest
from scipy import integrate

from hybrid.interpolant import scalar_interpolant

METHODS = ["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]


def oscillator(t, y):
    return np.array([y[1], -4.0 * y[0] + 0.3 * np.sin(t), 0.5 * y[0] * y[1]])


@pytest.mark.parametrize("method", METHODS)
def test_matches_scipy_on_every_step(method):
    solver = getattr(integrate, method)(oscillator, 0.0, np.array([1.0, 0.0, 0.2]), 6.0, rtol=1e-8, atol=1e-10)
    checked = 0
    while solver.status == "running":
        solver.step()
        dense = solver.dense_output()
        fast = scalar_interpolant(dense)
        for s in (0.0, 0.137, 0.5, 0.91, 1.0):
            t = dense.t_old + s * (dense.t - dense.t_old)
            expected = dense(t)
            assert fast(t).shape == expected.shape
            np.testing.assert_allclose(fast(t), expected, rtol=1e-13, atol=1e-15 * np.abs(expected).max())
            checked += 1
    assert checked > 25  # enough steps, of every order the method reaches


def test_unknown_interpolant_falls_back_to_calling_it():
    class Linear:
        def __call__(self, t):
            return np.array([2.0 * t, -t])

    assert scalar_interpolant(Linear())(3.0).tolist() == [6.0, -3.0]
