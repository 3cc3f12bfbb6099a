"""The finite-difference estimator of tether_env.sensing.difference: least-squares slopes."""

from __future__ import annotations

import math

import numpy as np

from tether_env.params import TetherParams
from tether_env.sensing.difference import DifferenceEstimator
from tether_env.sensing.sensors import SensorParams

PARAMS = TetherParams()
DT = PARAMS.control_interval


def test_difference_estimator_takes_the_least_squares_slope_of_the_window() -> None:
    est = DifferenceEstimator(PARAMS, SensorParams(), 2)  # 60 s: the last 7 readings
    rates = np.array([[2e-4, -1e-4], [0.0, 3e-4]])

    def reading(t: float) -> np.ndarray:
        z = np.tile([0.0, 0.0, 1000.0, 0.1], (2, 1))
        z[:, :2] = 0.01 + rates * t + 1e-5 * (t / DT) ** 2 * (t < 25.0)  # a bend that leaves the window
        return z

    est.reset(reading(0.0))
    for k in range(1, 12):
        state, cov = est.update(reading(k * DT), 0.0, 0.0)
    assert cov is None
    np.testing.assert_allclose(state[:, [1, 3]], rates, rtol=1e-9)
    np.testing.assert_allclose(state[:, [0, 2]], 0.01 + rates * 11 * DT, rtol=1e-12)
    np.testing.assert_array_equal(state[:, 5], 0.1)


def test_difference_rates_have_the_least_squares_noise() -> None:
    """Slope of m = 7 readings dt apart with noise sigma: std sigma / (dt sqrt(sum (k - 3)^2))
    = sigma / (dt sqrt(28))."""
    n, noise = 4000, 1e-3
    est = DifferenceEstimator(PARAMS, SensorParams(angle_noise_std=noise), n)
    rng = np.random.default_rng(2)
    base = np.tile([0.0, 0.0, 1000.0, 0.0], (n, 1))
    est.reset(base + noise * rng.standard_normal((n, 4)) * [1, 1, 0, 0])
    for _ in range(8):
        state, _ = est.update(base + noise * rng.standard_normal((n, 4)) * [1, 1, 0, 0], 0.0, 0.0)
    expected = noise / (DT * math.sqrt(28.0))
    np.testing.assert_allclose(state[:, [1, 3]].std(axis=0), expected, rtol=4.5 / math.sqrt(2 * n))
