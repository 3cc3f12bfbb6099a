"""Finite-difference libration rates: the naive estimator, for comparison with the filter.

:class:`DifferenceEstimator` reports the latest angle readings (less the known mean
bias) and, as rates, the least-squares slope of the readings over the last ``window``
seconds; length and reel rate as read.  Same ``reset``/``update`` calls as
:class:`~tether_env.sensing.kalman.LibrationFilter`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import TetherParams
from tether_env.sensing.inputs import (
    BoolArray,
    FloatArray,
    check_history,
    check_mask,
    check_measurement,
    check_positive_int,
)
from tether_env.sensing.kalman import state_observation
from tether_env.sensing.sensors import SensorParams


@njit
def _difference_batch(
    angles: FloatArray, count: npt.NDArray[np.int64], mask: BoolArray, step: float, rates: FloatArray
) -> None:
    """Least-squares slope of the last ``count[i]`` readings (oldest first in ``angles[i]``)."""
    for i in range(angles.shape[0]):
        if not mask[i]:
            continue
        m = count[i]
        if m < 2:
            rates[i, 0] = 0.0
            rates[i, 1] = 0.0
            continue
        start = angles.shape[1] - m
        t_mean = 0.5 * (m - 1)
        denom = 0.0
        for k in range(m):
            denom += (k - t_mean) ** 2
        for j in range(2):
            y_mean = 0.0
            for k in range(m):
                y_mean += angles[i, start + k, j]
            y_mean /= m
            acc = 0.0
            for k in range(m):
                acc += (k - t_mean) * (angles[i, start + k, j] - y_mean)
            rates[i, j] = acc / denom / step


class DifferenceEstimator:
    """Rates as the least-squares slope of the angle readings over the last ``window`` seconds;
    angles, length and reel rate as read (less the known mean angle bias).  Same
    ``reset``/``update`` calls as :class:`LibrationFilter`; ``update`` returns no covariance."""

    def __init__(self, params: TetherParams, sensor: SensorParams, num_envs: int, *, window: float = 60.0) -> None:
        if not isinstance(params, TetherParams):
            raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
        if not isinstance(sensor, SensorParams):
            raise ValueError(f"sensor must be a SensorParams, got {type(sensor).__name__}")
        if not (isinstance(window, (int, float)) and math.isfinite(window) and window >= params.control_interval):
            raise ValueError(
                f"window must be at least one control interval ({params.control_interval} s), got {window!r}"
            )
        self.num_envs = check_positive_int("num_envs", num_envs)
        self.params = params
        self.sensor = sensor
        self.window = float(window)
        samples = math.floor(window / params.control_interval + 1e-9) + 1
        n = self.num_envs
        self._angles = np.zeros((n, samples, 2))
        self._count = np.zeros(n, dtype=np.int64)
        self._rates = np.zeros((n, 2))
        self._state = np.zeros((n, 6))

    @property
    def state(self) -> FloatArray:
        """The estimated physical state (N, 6), SI units (a copy)."""
        return self._state.copy()

    def reset(self, measurement: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> FloatArray:
        """Forget the masked sub-envs' history and start from ``measurement`` (N, 4), or from
        the measurements (N, K, 4), oldest first, one control interval apart."""
        m = check_mask(mask, self.num_envs)
        history = check_history(measurement, self.num_envs)
        self._count[m] = 0
        for k in range(history.shape[1]):
            self._record(np.ascontiguousarray(history[:, k]), m)
        return self.state

    def update(
        self,
        measurement: npt.ArrayLike,
        gain: npt.ArrayLike,
        offset: npt.ArrayLike,
        mask: npt.ArrayLike | None = None,
    ) -> tuple[FloatArray, None]:
        """Add ``measurement`` (N, 4) to the masked sub-envs' history (the length law is not used)."""
        m = check_mask(mask, self.num_envs)
        return self._record(check_measurement(measurement, self.num_envs), m), None

    def observation(self) -> npt.NDArray[np.float32]:
        """The estimate as the env's state observation (N, 6) float32."""
        return state_observation(self._state, self.params)

    def _record(self, z: FloatArray, mask: BoolArray) -> FloatArray:
        angles = z[:, :2] - self.sensor.angle_bias
        self._angles[mask, :-1] = self._angles[mask, 1:]
        self._angles[mask, -1] = angles[mask]
        self._count[mask] = np.minimum(self._count[mask] + 1, self._angles.shape[1])
        _difference_batch(self._angles, self._count, mask, self.params.control_interval, self._rates)
        s = self._state
        s[mask, 0] = angles[mask, 0]
        s[mask, 2] = angles[mask, 1]
        s[mask, 1] = self._rates[mask, 0]
        s[mask, 3] = self._rates[mask, 1]
        s[mask, 4] = z[mask, 2]
        s[mask, 5] = z[mask, 3]
        return self.state
