"""The extended Kalman filter's compiled kernels (:class:`~tether_env.sensing.kalman.LibrationFilter` runs them).

One ``FilterConfig`` of constants; the state prediction by RK4 of Eqs. (1)-(2) (or the linearized
(4)-(5)), its Jacobian and the third-order transition matrix, the covariance propagation with
white-acceleration process noise, and the scalar measurement updates, over the batch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from tether_env.jit import njit
from tether_env.physics.rigid import accelerations_from_trig
from tether_env.sensing.inputs import BoolArray, FloatArray

#: Filter state: the six physical components, then the pitch and roll angle biases (rad).
FILTER_FIELDS = ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot", "theta_bias", "phi_bias")
N_FILTER = len(FILTER_FIELDS)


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
def accelerations(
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
def predict_state(x: FloatArray, gain: float, offset: float, cfg: FilterConfig) -> None:
    """RK4 of the libration and the length law over one step, in place on x[:6]."""
    h = cfg.step / cfg.substeps
    th, thd, ph, phd, ln, lnd = x[0], x[1], x[2], x[3], x[4], x[5]
    for _ in range(cfg.substeps):
        a1, b1 = accelerations(th, thd, ph, phd, ln, lnd, cfg.orbit_rate, cfg.linear)
        c1 = gain * ln + offset
        t2, td2, p2, pd2, l2, ld2 = (
            th + 0.5 * h * thd, thd + 0.5 * h * a1, ph + 0.5 * h * phd, phd + 0.5 * h * b1,
            ln + 0.5 * h * lnd, lnd + 0.5 * h * c1,
        )  # fmt: skip
        a2, b2 = accelerations(t2, td2, p2, pd2, l2, ld2, cfg.orbit_rate, cfg.linear)
        c2 = gain * l2 + offset
        t3, td3, p3, pd3, l3, ld3 = (
            th + 0.5 * h * td2, thd + 0.5 * h * a2, ph + 0.5 * h * pd2, phd + 0.5 * h * b2,
            ln + 0.5 * h * ld2, lnd + 0.5 * h * c2,
        )  # fmt: skip
        a3, b3 = accelerations(t3, td3, p3, pd3, l3, ld3, cfg.orbit_rate, cfg.linear)
        c3 = gain * l3 + offset
        t4, td4, p4, pd4, l4, ld4 = (
            th + h * td3, thd + h * a3, ph + h * pd3, phd + h * b3, ln + h * ld3, lnd + h * c3,
        )  # fmt: skip
        a4, b4 = accelerations(t4, td4, p4, pd4, l4, ld4, cfg.orbit_rate, cfg.linear)
        c4 = gain * l4 + offset
        s = h / 6.0
        th, thd = th + s * (thd + 2.0 * td2 + 2.0 * td3 + td4), thd + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        ph, phd = ph + s * (phd + 2.0 * pd2 + 2.0 * pd3 + pd4), phd + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        ln, lnd = ln + s * (lnd + 2.0 * ld2 + 2.0 * ld3 + ld4), lnd + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    x[0], x[1], x[2], x[3], x[4], x[5] = th, thd, ph, phd, ln, lnd


@njit
def jacobian(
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
def jacobian_times(jac: FloatArray, m: FloatArray, out: FloatArray) -> None:
    """out = A m for the Jacobian A of :func:`jacobian`, using its sparsity (rows 0, 2, 4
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
def transition(jac: FloatArray, h: float, phi: FloatArray, work: FloatArray) -> None:
    """phi = I + hA (I + hA/2 (I + hA/3)): exp(hA) to third order (Horner), A = ``jac``."""
    for r in range(6):
        for c in range(6):
            phi[r, c] = (1.0 if r == c else 0.0) + h / 3.0 * jac[r, c]
    for factor in (h / 2.0, h):
        jacobian_times(jac, phi, work)
        for r in range(6):
            for c in range(6):
                phi[r, c] = (1.0 if r == c else 0.0) + factor * work[r, c]


@njit
def propagate_covariance(cov: FloatArray, phi: FloatArray, work: FloatArray, cfg: FilterConfig, n: int) -> None:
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
def correct(x: FloatArray, cov: FloatArray, a: int, b: int, z: float, variance: float, ph: FloatArray, n: int) -> None:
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
def update_batch(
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
        predict_state(xi, gain[i], offset[i], cfg)
        for k in range(6):
            mid[k] = 0.5 * (mid[k] + xi[k])
        jacobian(mid[0], mid[1], mid[2], mid[3], mid[4], mid[5], gain[i], cfg, jac)
        transition(jac, cfg.step, phi, work6)
        propagate_covariance(cov[i], phi, work, cfg, n)
        z = measurement[i]
        correct(xi, cov[i], 0, 6, z[0], cfg.angle_variance, ph, n)
        correct(xi, cov[i], 2, 7, z[1], cfg.angle_variance, ph, n)
        correct(xi, cov[i], 4, -1, z[2], cfg.length_variance, ph, n)
        correct(xi, cov[i], 5, -1, z[3], cfg.rate_variance, ph, n)


@njit
def reset_batch(cfg: FilterConfig, measurement: FloatArray, mask: BoolArray, x: FloatArray, cov: FloatArray) -> None:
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
