"""Libration state estimators: the state observation rebuilt from measurements.

:class:`LibrationFilter` is a batched Kalman filter over ``num_envs`` sub-envs.
Its state is ``(theta, theta_dot, phi, phi_dot, L, Ldot, b_theta, b_phi)``: the
physical state and the two per-episode angle biases of the sensor
(:mod:`tether_env.sensing.sensors`).  Each control step it

1. predicts with the known length-acceleration law of the step,
   ``Lddot = gain * L + offset`` (what the env applied, :func:`length_accel_law`),
   by RK4 of the note's Eqs. (1)-(2) (``model="extended"``: an extended Kalman
   filter) or of the linearized Eqs. (4)-(5) (``model="linear"``), and carries the
   covariance with the transition matrix exp(A dt) to third order, A the Jacobian
   at the mid-step state, plus white-acceleration process noise;
2. corrects with the four measurements, one scalar update each (the noises are
   independent): pitch + pitch bias, roll + roll bias, length, reel rate.

It starts from the first measurement alone (:meth:`LibrationFilter.reset`): angles
from the readings less the known mean bias, rates zero with the spread of a
libration of ``prior_amplitude``, length and rate from the encoder.  It never sees
the true state.  The updates are one numba kernel over the batch.

:class:`~tether_env.sensing.difference.DifferenceEstimator` is the naive
alternative with the same calls.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from tether_env.params import TetherParams
from tether_env.physics.elastic import reel_law_from_action
from tether_env.sensing.inputs import (
    FloatArray,
    check_history,
    check_mask,
    check_measurement,
    check_nonnegative,
    check_positive_int,
)
from tether_env.sensing.kalman_kernels import (
    N_FILTER,
    FilterConfig,
    jacobian,
    reset_batch,
    transition,
    update_batch,
)
from tether_env.sensing.sensors import SensorParams
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE

MODELS = ("extended", "linear")


#: Smallest measurement standard deviations the filter assumes (rad, m, m/s).  An exact
#: reading would make the update divide by zero; these are about the float32 rounding of
#: the measured observation the filter is fed (1e-7 of a unit), and far below any noise
#: that changes an estimate.
ANGLE_STD_FLOOR = 1e-7
LENGTH_STD_FLOOR = 1e-3
RATE_STD_FLOOR = 1e-4
#: Default white-acceleration process noise on each libration angle, sqrt of its spectral
#: density (rad/s^2/sqrt(Hz)), and on the length (m/s^2/sqrt(Hz)): none, as the filter's model
#: is the simulator's and the length law is the one the env applied (consistent, measured).
#: Where the law may differ from the applied one, give length noise (1e-6 keeps the length
#: estimate within metres of the encoder); with none it trusts the law alone (README, "Sensing").
DEFAULT_ANGLE_ACCEL_NOISE = 0.0
DEFAULT_LENGTH_ACCEL_NOISE = 0.0


def length_accel_law(action: npt.ArrayLike, params: TetherParams) -> tuple[FloatArray, FloatArray]:
    """The env's length-acceleration law for normalized commands: ``(gain, offset)``
    arrays with ``Lddot = gain * L + offset`` held over the step.

    The command is clipped to [-1, 1]; ``a >= 0`` gives gain ``a * c * omega^2``,
    offset 0; ``a < 0`` gives gain 0, offset ``a * brake_accel_limit``.
    """
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite (no NaN or inf), got {action!r}")
    return reel_law_from_action(a, params.deploy_accel_gain, params.brake_accel_limit)


def state_observation(state: npt.ArrayLike, params: TetherParams) -> npt.NDArray[np.float32]:
    """The env's state observation (float32, last axis 6) of SI states: theta / 0.2,
    theta_dot / (sqrt(3) omega 0.2), phi / 0.2, phi_dot / (2 omega 0.2),
    (L - L_nom) / 100 m, Ldot / (1 m/s); the inverse of ``observation_to_state``."""
    s = np.asarray(state, dtype=np.float64)
    if s.shape[-1] < 6:
        raise ValueError(f"state must have 6 components on its last axis, got shape {s.shape}")
    omega = params.orbit_rate
    obs = np.empty((*s.shape[:-1], 6), dtype=np.float32)
    obs[..., 0] = s[..., 0] / OBS_ANGLE_SCALE
    obs[..., 1] = s[..., 1] / (math.sqrt(3.0) * omega * OBS_ANGLE_SCALE)
    obs[..., 2] = s[..., 2] / OBS_ANGLE_SCALE
    obs[..., 3] = s[..., 3] / (2.0 * omega * OBS_ANGLE_SCALE)
    obs[..., 4] = (s[..., 4] - params.nominal_length) / OBS_LENGTH_SCALE
    obs[..., 5] = s[..., 5] / OBS_LENGTH_RATE_SCALE
    return obs


def transition_matrix(state: npt.ArrayLike, gain: float, params: TetherParams, model: str = "extended") -> FloatArray:
    """The filter's transition matrix over one control interval (6, 6) for the physical
    state ``state`` (6,) at mid-step under the length law gain ``gain`` (1/s^2):
    exp(A dt) to third order, A the Jacobian of Eqs. (1)-(2) (or (4)-(5)) there."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    s = np.asarray(state, dtype=np.float64)
    if s.shape != (6,):
        raise ValueError(f"state must have shape (6,), got {s.shape}")
    cfg = LibrationFilter(params, SensorParams(), 1, model=model).config
    jac, phi, work = np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6))
    jacobian(s[0], s[1], s[2], s[3], s[4], s[5], float(gain), cfg, jac)
    transition(jac, cfg.step, phi, work)
    return phi


class LibrationFilter:
    """Kalman filter of the libration state of ``num_envs`` sub-envs (see the module docstring).

    ``model``: ``"extended"`` (Eqs. 1-2) or ``"linear"`` (Eqs. 4-5).
    ``angle_accel_noise`` (rad/s^2/sqrt(Hz)) and ``length_accel_noise`` (m/s^2/sqrt(Hz)):
    square roots of the white-acceleration process-noise spectral densities.
    ``prior_amplitude`` (rad): the rate spread at reset is that of a linear libration
    of this amplitude (sqrt(3) omega A for pitch, 2 omega A for roll).
    ``substeps``: RK4 substeps of the prediction over one control interval.
    """

    def __init__(
        self,
        params: TetherParams,
        sensor: SensorParams,
        num_envs: int,
        *,
        model: str = "extended",
        angle_accel_noise: float = DEFAULT_ANGLE_ACCEL_NOISE,
        length_accel_noise: float = DEFAULT_LENGTH_ACCEL_NOISE,
        prior_amplitude: float = 0.2,
        substeps: int = 1,
    ) -> None:
        if not isinstance(params, TetherParams):
            raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
        if not isinstance(sensor, SensorParams):
            raise ValueError(f"sensor must be a SensorParams, got {type(sensor).__name__}")
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        self.num_envs = check_positive_int("num_envs", num_envs)
        self.params = params
        self.sensor = sensor
        self.model = model
        omega = params.orbit_rate
        amplitude = check_nonnegative("prior_amplitude", prior_amplitude)
        self.config = FilterConfig(
            orbit_rate=omega,
            step=params.control_interval,
            substeps=check_positive_int("substeps", substeps),
            linear=model == "linear",
            angle_variance=max(sensor.angle_variance, ANGLE_STD_FLOOR**2),
            length_variance=max(sensor.length_noise_std, LENGTH_STD_FLOOR) ** 2,
            rate_variance=max(sensor.reel_rate_noise_std, RATE_STD_FLOOR) ** 2,
            angle_accel_psd=check_nonnegative("angle_accel_noise", angle_accel_noise) ** 2,
            length_accel_psd=check_nonnegative("length_accel_noise", length_accel_noise) ** 2,
            bias_mean=sensor.angle_bias,
            bias_variance=sensor.angle_bias_std**2,
            pitch_rate_variance=(math.sqrt(3.0) * omega * amplitude) ** 2,
            roll_rate_variance=(2.0 * omega * amplitude) ** 2,
        )
        n = self.num_envs
        self.mean = np.zeros((n, N_FILTER))
        """The estimate (N, 8): physical state, then the pitch and roll angle biases (SI)."""
        self.mean[:, 4] = params.nominal_length
        self.covariance = np.zeros((n, N_FILTER, N_FILTER))
        """Its covariance (N, 8, 8)."""

    @property
    def state(self) -> FloatArray:
        """The estimated physical state (N, 6), SI units (a copy)."""
        return self.mean[:, :6].copy()

    def reset(self, measurement: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> FloatArray:
        """Start the masked sub-envs (all if ``mask`` is None) from their first measurement
        ``(N, 4)``, or from their first measurements ``(N, K, 4)``, oldest first, one control
        interval apart with the tether coasting (Lddot = 0); returns the estimated state (N, 6)."""
        n = self.num_envs
        history = check_history(measurement, n)
        m = check_mask(mask, n)
        reset_batch(self.config, np.ascontiguousarray(history[:, 0]), m, self.mean, self.covariance)
        zeros = np.zeros(n)
        for k in range(1, history.shape[1]):
            update_batch(self.config, np.ascontiguousarray(history[:, k]), zeros, zeros, m, self.mean, self.covariance)
        return self.state

    def update(
        self,
        measurement: npt.ArrayLike,
        gain: npt.ArrayLike,
        offset: npt.ArrayLike,
        mask: npt.ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """One control step: predict with ``Lddot = gain * L + offset`` (arrays (N,), the law the
        env applied, see :func:`length_accel_law`), then correct with ``measurement`` (N, 4).
        Sub-envs outside ``mask`` are left as they are.  Returns (state (N, 6), a copy; covariance
        (N, 8, 8), a read-only view of the filter's own, valid until the next call)."""
        n = self.num_envs
        z = check_measurement(measurement, n)
        g = np.ascontiguousarray(np.broadcast_to(np.asarray(gain, dtype=np.float64), (n,)))
        c = np.ascontiguousarray(np.broadcast_to(np.asarray(offset, dtype=np.float64), (n,)))
        update_batch(self.config, z, g, c, check_mask(mask, n), self.mean, self.covariance)
        covariance = self.covariance.view()
        covariance.flags.writeable = False
        return self.state, covariance

    def observation(self) -> npt.NDArray[np.float32]:
        """The estimate as the env's state observation (N, 6) float32."""
        return state_observation(self.mean, self.params)
