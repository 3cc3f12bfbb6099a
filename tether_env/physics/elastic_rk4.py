"""RK4 on all eight components of the elastic tether model: the reference integrator, and the one that
integrates through slack (``method="rk4"`` of :func:`tether_env.physics.elastic_integrator.integrate_elastic`).

Classical RK4 with the exact max(0, .) of the tension, the reel law l_ddot = gain * l + offset plus the
slew limit's lag (:func:`tether_env.physics.elastic.slew_lag`), the tension checked at the substep ends.
The events are those of the split (:mod:`tether_env.physics.elastic_integrator`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.physics.elastic import axial_tension, end_mass_accel_from_trig, slew_lag, spring_damper_force
from tether_env.physics.rigid import FloatArray, accelerations_from_trig
from tether_env.physics.rigid_integrator import StepResult

if TYPE_CHECKING:  # the struct lives with the split, which imports this module
    from tether_env.physics.elastic_integrator import ElasticIntegratorParams

State8 = tuple[float, float, float, float, float, float, float, float]
Trig = tuple[float, float, float, float]


@njit
def angle_trig(theta: float, phi: float) -> Trig:
    """(sin theta, cos theta, sin phi, cos phi): what the equations take of the two angles."""
    return (math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi))


@njit
def _rates(s: State8, trig: Trig, reel_accel: float, p: ElasticIntegratorParams) -> State8:
    """d/dt of an elastic state (the same equations as :func:`tether_env.physics.elastic.elastic_derivatives`)."""
    a, b = accelerations_from_trig(trig[0], trig[1], trig[2], trig[3], s[1], s[3], s[4], s[5], p.orbit_rate)
    tension = axial_tension(s[4] - s[6], s[5] - s[7], s[6], p.spring.axial_stiffness, p.spring.damping_ratio)
    length_ddot = end_mass_accel_from_trig(trig[1], trig[3], s[1], s[3], s[4], tension, p.orbit_rate)
    return (s[1], a, s[3], b, s[5], length_ddot, s[7], reel_accel)


@njit
def _spring_force(s: State8, p: ElasticIntegratorParams) -> float:
    return spring_damper_force(s[4] - s[6], s[5] - s[7], s[6], p.spring.axial_stiffness, p.spring.damping_ratio)


@njit
def _axpy(s: State8, w: float, d: State8) -> State8:
    return (s[0] + w * d[0], s[1] + w * d[1], s[2] + w * d[2], s[3] + w * d[3],
            s[4] + w * d[4], s[5] + w * d[5], s[6] + w * d[6], s[7] + w * d[7])  # fmt: skip


@njit
def _rk4_step(
    s: State8, trig: Trig, gain: float, offset: float, lag0: float, t0: float, p: ElasticIntegratorParams
) -> State8:
    h = p.substep
    lag_mid = slew_lag(lag0, p.max_jerk, t0 + 0.5 * h)
    k1 = _rates(s, trig, gain * s[6] + offset + slew_lag(lag0, p.max_jerk, t0), p)
    s2 = _axpy(s, 0.5 * h, k1)
    k2 = _rates(s2, angle_trig(s2[0], s2[2]), gain * s2[6] + offset + lag_mid, p)
    s3 = _axpy(s, 0.5 * h, k2)
    k3 = _rates(s3, angle_trig(s3[0], s3[2]), gain * s3[6] + offset + lag_mid, p)
    s4 = _axpy(s, h, k3)
    k4 = _rates(s4, angle_trig(s4[0], s4[2]), gain * s4[6] + offset + slew_lag(lag0, p.max_jerk, t0 + h), p)
    w = h / 6.0
    out = _axpy(s, w, k1)
    out = _axpy(out, 2.0 * w, k2)
    out = _axpy(out, 2.0 * w, k3)
    return _axpy(out, w, k4)


@njit
def integrate_rk4_batch(
    state: FloatArray,
    gain: FloatArray,
    offset: FloatArray,
    reel_accel: FloatArray,
    active: npt.NDArray[np.bool_],
    p: ElasticIntegratorParams,
    out: StepResult,
) -> None:
    """Advance the active rows of an (N, 8) ``state`` over one interval by RK4 on all components."""
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        s: State8 = (state[i, 0], state[i, 1], state[i, 2], state[i, 3],
                     state[i, 4], state[i, 5], state[i, 6], state[i, 7])  # fmt: skip
        lag0 = reel_accel[i] - (gain[i] * s[6] + offset[i]) if math.isfinite(p.max_jerk) else 0.0
        lowest = _spring_force(s, p)
        code = 1 if lowest < p.tension_floor else 0
        t = 0.0
        k = 0
        while code == 0 and k < p.n_substeps:
            s = _rk4_step(s, angle_trig(s[0], s[2]), gain[i], offset[i], lag0, t, p)
            k += 1
            t += p.substep
            force = _spring_force(s, p)
            lowest = min(lowest, force)
            if force < p.tension_floor:
                code = 1
            elif s[6] < p.min_length or s[6] > p.max_length:
                code = 2
            elif abs(s[0]) > p.angle_limit or abs(s[2]) > p.angle_limit:
                code = 3
        for j in range(8):
            state[i, j] = s[j]
        reel_accel[i] = gain[i] * s[6] + offset[i] + slew_lag(lag0, p.max_jerk, t)
        out.min_tension[i] = lowest
        out.event[i] = code
        out.elapsed[i] = t
