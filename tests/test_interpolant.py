"""hybrid.interpolant evaluates scipy's dense outputs exactly as scipy does (bit for bit, but for
DOP853's scalar form)."""

import numpy as np
import pytest
from scipy import integrate

from hybrid.interpolant import points_interpolant, scalar_interpolant, steps_at

METHODS = ["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]


def oscillator(t, y):
    return np.array([y[1], -4.0 * y[0] + 0.3 * np.sin(t), 0.5 * y[0] * y[1]])


@pytest.mark.parametrize("start", [[1.0, 0.0, 0.2], [1e-3, 1e-6, 1e-4]], ids=["unit", "near zero"])
@pytest.mark.parametrize("method", METHODS)
def test_matches_scipy_on_every_step(method, start):
    """On states of two scales.  (The exact comparison catches powers taken as ``x ** k`` instead
    of scipy's cumulative product on RK45; on RK23 and Radau no step tried shows the difference.)"""
    solver = getattr(integrate, method)(oscillator, 0.0, np.array(start), 6.0, rtol=1e-8, atol=1e-10)
    checked, steps = 0, []
    while solver.status == "running":
        solver.step()
        dense = solver.dense_output()
        steps.append(dense)
        fast = scalar_interpolant(dense)
        ts = dense.t_old + np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, *np.linspace(0.01, 0.99, 12)]) * (dense.t - dense.t_old)
        many, expected_many = points_interpolant(dense)(ts), dense(ts)
        assert many.shape == expected_many.shape
        # scipy's own operations, so its floats bit for bit
        np.testing.assert_array_equal(many, expected_many)
        for s in (0.0, 0.137, 0.5, 0.91, 1.0, *np.linspace(0.01, 0.99, 12)):
            t = dense.t_old + s * (dense.t - dense.t_old)
            expected = dense(t)
            assert fast(t).shape == expected.shape
            if method == "DOP853":  # its nested form written as weights: equal to rounding
                np.testing.assert_allclose(fast(t), expected, rtol=1e-13, atol=1e-15 * np.abs(expected).max())
            else:
                np.testing.assert_array_equal(fast(t), expected)
            checked += 1
    assert checked > 25  # enough steps, of every order the method reaches
    # all steps at once (the RK45 and RK23 ones through one vectorised polynomial)
    which = np.repeat(np.arange(len(steps)), 3)
    ts = np.array([d.t_old + s * (d.t - d.t_old) for d in steps for s in (0.0, 0.37, 1.0)])
    expected = np.array([steps[k](t) for k, t in zip(which, ts)])
    np.testing.assert_allclose(steps_at(steps, which, ts), expected, rtol=1e-13, atol=1e-15 * np.abs(expected).max())


def test_unknown_interpolant_falls_back_to_calling_it():
    class Linear:
        def __call__(self, t):
            return np.array([2.0 * t, -t])

    assert scalar_interpolant(Linear())(3.0).tolist() == [6.0, -3.0]
    assert points_interpolant(Linear())(np.array([1.0, 2.0])).tolist() == [[2.0, 4.0], [-1.0, -2.0]]
