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
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import TetherParams
from tether_env.physics.elastic import reel_law_from_action
from tether_env.physics.rigid import accelerations_from_trig
from tether_env.sensing.inputs import (
    BoolArray,
    FloatArray,
    check_history,
    check_mask,
    check_measurement,
    check_nonnegative,
    check_positive_int,
)
from tether_env.sensing.sensors import SensorParams
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE

#: Filter state: the six physical components, then the pitch and roll angle biases (rad).
FILTER_FIELDS = ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot", "theta_bias", "phi_bias")
N_FILTER = len(FILTER_FIELDS)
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


class FilterConfig(NamedTuple):
    """Constants of the filter kernels (floats, SI units)."""

    orbit_rate: float
    step: float
    """Control interval: the time between updates (s)."""
    substeps: int
    """RK4 substeps of the state prediction over one step."""
    linear: bool
    """Predict with Eqs. (4)-(5) instead of (1)-(2)."""
    angle_variance: float
    length_variance: float
    rate_variance: float
    angle_accel_psd: float
    """Spectral density of the white angular-acceleration process noise (rad^2/s^3)."""
    length_accel_psd: float
    """Spectral density of the white length-acceleration process noise (m^2/s^5)."""
    bias_mean: float
    bias_variance: float
    pitch_rate_variance: float
    """Prior variance of the pitch rate at reset (rad^2/s^2)."""
    roll_rate_variance: float
    """Prior variance of the roll rate at reset (rad^2/s^2)."""


# ---------------------------------------------------------------------------
# Kernels
# ---------------------------------------------------------------------------


@njit
def _accelerations(
    theta: float, theta_dot: float, phi: float, phi_dot: float, length: float, length_dot: float,
    omega: float, linear: bool,
) -> tuple[float, float]:  # fmt: skip
    if linear:  # Eqs. (4)-(5)
        theta_ddot = -2.0 * length_dot * (omega + theta_dot) / length - 3.0 * omega * omega * theta
        phi_ddot = -2.0 * length_dot * phi_dot / length - 4.0 * omega * omega * phi
        return theta_ddot, phi_ddot
    return accelerations_from_trig(
        math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi), theta_dot, phi_dot, length, length_dot, omega
    )


@njit
def _predict_state(x: FloatArray, gain: float, offset: float, cfg: FilterConfig) -> None:
    """RK4 of the libration and the length law over one step, in place on x[:6]."""
    h = cfg.step / cfg.substeps
    th, thd, ph, phd, ln, lnd = x[0], x[1], x[2], x[3], x[4], x[5]
    for _ in range(cfg.substeps):
        a1, b1 = _accelerations(th, thd, ph, phd, ln, lnd, cfg.orbit_rate, cfg.linear)
        c1 = gain * ln + offset
        t2, td2, p2, pd2, l2, ld2 = (
            th + 0.5 * h * thd, thd + 0.5 * h * a1, ph + 0.5 * h * phd, phd + 0.5 * h * b1,
            ln + 0.5 * h * lnd, lnd + 0.5 * h * c1,
        )  # fmt: skip
        a2, b2 = _accelerations(t2, td2, p2, pd2, l2, ld2, cfg.orbit_rate, cfg.linear)
        c2 = gain * l2 + offset
        t3, td3, p3, pd3, l3, ld3 = (
            th + 0.5 * h * td2, thd + 0.5 * h * a2, ph + 0.5 * h * pd2, phd + 0.5 * h * b2,
            ln + 0.5 * h * ld2, lnd + 0.5 * h * c2,
        )  # fmt: skip
        a3, b3 = _accelerations(t3, td3, p3, pd3, l3, ld3, cfg.orbit_rate, cfg.linear)
        c3 = gain * l3 + offset
        t4, td4, p4, pd4, l4, ld4 = (
            th + h * td3, thd + h * a3, ph + h * pd3, phd + h * b3, ln + h * ld3, lnd + h * c3,
        )  # fmt: skip
        a4, b4 = _accelerations(t4, td4, p4, pd4, l4, ld4, cfg.orbit_rate, cfg.linear)
        c4 = gain * l4 + offset
        s = h / 6.0
        th, thd = th + s * (thd + 2.0 * td2 + 2.0 * td3 + td4), thd + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        ph, phd = ph + s * (phd + 2.0 * pd2 + 2.0 * pd3 + pd4), phd + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        ln, lnd = ln + s * (lnd + 2.0 * ld2 + 2.0 * ld3 + ld4), lnd + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    x[0], x[1], x[2], x[3], x[4], x[5] = th, thd, ph, phd, ln, lnd


@njit
def _jacobian(
    theta: float, theta_dot: float, phi: float, phi_dot: float, length: float, length_dot: float,
    gain: float, cfg: FilterConfig, jac: FloatArray,
) -> None:  # fmt: skip
    """d(state rate)/d(state) of the 6 physical components, into ``jac`` (6, 6)."""
    omega = cfg.orbit_rate
    w = omega + theta_dot
    jac[:, :] = 0.0
    jac[0, 1] = 1.0
    jac[2, 3] = 1.0
    jac[4, 5] = 1.0
    jac[5, 4] = gain
    jac[1, 1] = -2.0 * length_dot / length
    jac[1, 4] = 2.0 * length_dot * w / (length * length)
    jac[1, 5] = -2.0 * w / length
    jac[3, 3] = -2.0 * length_dot / length
    jac[3, 4] = 2.0 * length_dot * phi_dot / (length * length)
    jac[3, 5] = -2.0 * phi_dot / length
    if cfg.linear:
        jac[1, 0] = -3.0 * omega * omega
        jac[3, 2] = -4.0 * omega * omega
        return
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    tan_phi = sp / cp
    jac[1, 0] = -3.0 * omega * omega * (ct * ct - st * st)
    jac[1, 1] += 2.0 * phi_dot * tan_phi
    jac[1, 2] = 2.0 * w * phi_dot / (cp * cp)
    jac[1, 3] = 2.0 * w * tan_phi
    jac[3, 0] = 6.0 * omega * omega * ct * st * sp * cp
    jac[3, 1] = -2.0 * w * sp * cp
    jac[3, 2] = -(w * w + 3.0 * omega * omega * ct * ct) * (cp * cp - sp * sp)


@njit
def _jacobian_times(jac: FloatArray, m: FloatArray, out: FloatArray) -> None:
    """out = A m for the Jacobian A of :func:`_jacobian`, using its sparsity (rows 0, 2, 4
    are unit rows, row 5 is gain * e_4)."""
    for c in range(6):
        out[0, c] = m[1, c]
        out[2, c] = m[3, c]
        out[4, c] = m[5, c]
        out[5, c] = jac[5, 4] * m[4, c]
        acc1 = 0.0
        acc3 = 0.0
        for k in range(6):
            acc1 += jac[1, k] * m[k, c]
            acc3 += jac[3, k] * m[k, c]
        out[1, c] = acc1
        out[3, c] = acc3


@njit
def _transition(jac: FloatArray, h: float, phi: FloatArray, work: FloatArray) -> None:
    """phi = I + hA (I + hA/2 (I + hA/3)): exp(hA) to third order (Horner), A = ``jac``."""
    for r in range(6):
        for c in range(6):
            phi[r, c] = (1.0 if r == c else 0.0) + h / 3.0 * jac[r, c]
    for factor in (h / 2.0, h):
        _jacobian_times(jac, phi, work)
        for r in range(6):
            for c in range(6):
                phi[r, c] = (1.0 if r == c else 0.0) + factor * work[r, c]


@njit
def _propagate_covariance(cov: FloatArray, phi: FloatArray, work: FloatArray, cfg: FilterConfig, n: int) -> None:
    """cov <- Phi cov Phi' + Q in place on the first ``n`` states, Phi acting on the 6 physical
    components (biases constant).

    The length block (rows 4-5 of Phi) does not depend on the angles: its sums skip them."""
    for r in range(6):  # work = Phi cov[:6, :]
        k0 = 4 if r >= 4 else 0
        for c in range(n):
            acc = 0.0
            for k in range(k0, 6):
                acc += phi[r, k] * cov[k, c]
            work[r, c] = acc
    for r in range(6):  # cov[:6, :6] = work[:, :6] Phi'; cov[:6, 6:] = work[:, 6:]
        for c in range(r, 6):
            k0 = 4 if c >= 4 else 0
            acc = 0.0
            for k in range(k0, 6):
                acc += work[r, k] * phi[c, k]
            cov[r, c] = acc
            cov[c, r] = acc
        for c in range(6, n):
            cov[r, c] = work[r, c]
            cov[c, r] = work[r, c]
    h = cfg.step
    for j, psd in ((0, cfg.angle_accel_psd), (2, cfg.angle_accel_psd), (4, cfg.length_accel_psd)):
        cov[j, j] += psd * h * h * h / 3.0
        cov[j, j + 1] += psd * h * h / 2.0
        cov[j + 1, j] += psd * h * h / 2.0
        cov[j + 1, j + 1] += psd * h


@njit
def _correct(x: FloatArray, cov: FloatArray, a: int, b: int, z: float, variance: float, ph: FloatArray, n: int) -> None:
    """Scalar Kalman update with the measurement z = x[a] (+ x[b] if b >= 0) + noise, on the
    first ``n`` states (the others have zero covariance and stay as they are)."""
    with_b = 0 <= b < n
    for k in range(n):
        ph[k] = cov[k, a] + (cov[k, b] if with_b else 0.0)
    s = ph[a] + (ph[b] if with_b else 0.0) + variance
    innovation = z - x[a] - (x[b] if b >= 0 else 0.0)
    for k in range(n):
        x[k] += ph[k] / s * innovation
    for r in range(n):
        for c in range(r, n):
            cov[r, c] -= ph[r] * ph[c] / s
            cov[c, r] = cov[r, c]


@njit
def _update_batch(
    cfg: FilterConfig,
    measurement: FloatArray,
    gain: FloatArray,
    offset: FloatArray,
    mask: BoolArray,
    x: FloatArray,
    cov: FloatArray,
) -> None:
    jac = np.empty((6, 6))
    phi = np.empty((6, 6))
    work = np.empty((6, N_FILTER))
    work6 = np.empty((6, 6))
    ph = np.empty(N_FILTER)
    mid = np.empty(6)
    # With known biases (no bias spread) their covariance stays zero: leave them out of the sums.
    n = N_FILTER if cfg.bias_variance > 0.0 else 6
    for i in range(x.shape[0]):
        if not mask[i]:
            continue
        xi = x[i]
        for k in range(6):
            mid[k] = xi[k]
        _predict_state(xi, gain[i], offset[i], cfg)
        for k in range(6):
            mid[k] = 0.5 * (mid[k] + xi[k])
        _jacobian(mid[0], mid[1], mid[2], mid[3], mid[4], mid[5], gain[i], cfg, jac)
        _transition(jac, cfg.step, phi, work6)
        _propagate_covariance(cov[i], phi, work, cfg, n)
        z = measurement[i]
        _correct(xi, cov[i], 0, 6, z[0], cfg.angle_variance, ph, n)
        _correct(xi, cov[i], 2, 7, z[1], cfg.angle_variance, ph, n)
        _correct(xi, cov[i], 4, -1, z[2], cfg.length_variance, ph, n)
        _correct(xi, cov[i], 5, -1, z[3], cfg.rate_variance, ph, n)


@njit
def _reset_batch(cfg: FilterConfig, measurement: FloatArray, mask: BoolArray, x: FloatArray, cov: FloatArray) -> None:
    for i in range(x.shape[0]):
        if not mask[i]:
            continue
        z = measurement[i]
        x[i, :] = 0.0
        cov[i, :, :] = 0.0
        x[i, 4] = z[2]
        x[i, 5] = z[3]
        cov[i, 4, 4] = cfg.length_variance
        cov[i, 5, 5] = cfg.rate_variance
        cov[i, 1, 1] = cfg.pitch_rate_variance
        cov[i, 3, 3] = cfg.roll_rate_variance
        for angle, bias, reading in ((0, 6, z[0]), (2, 7, z[1])):
            # angle = reading - bias: its error is the reading noise minus the bias error.
            x[i, bias] = cfg.bias_mean
            x[i, angle] = reading - cfg.bias_mean
            cov[i, angle, angle] = cfg.angle_variance + cfg.bias_variance
            cov[i, angle, bias] = -cfg.bias_variance
            cov[i, bias, angle] = -cfg.bias_variance
            cov[i, bias, bias] = cfg.bias_variance


# ---------------------------------------------------------------------------
# Python front ends
# ---------------------------------------------------------------------------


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
    _jacobian(s[0], s[1], s[2], s[3], s[4], s[5], float(gain), cfg, jac)
    _transition(jac, cfg.step, phi, work)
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
        _reset_batch(self.config, np.ascontiguousarray(history[:, 0]), m, self.mean, self.covariance)
        zeros = np.zeros(n)
        for k in range(1, history.shape[1]):
            _update_batch(self.config, np.ascontiguousarray(history[:, k]), zeros, zeros, m, self.mean, self.covariance)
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
        _update_batch(self.config, z, g, c, check_mask(mask, n), self.mean, self.covariance)
        covariance = self.covariance.view()
        covariance.flags.writeable = False
        return self.state, covariance

    def observation(self) -> npt.NDArray[np.float32]:
        """The estimate as the env's state observation (N, 6) float32."""
        return state_observation(self.mean, self.params)
