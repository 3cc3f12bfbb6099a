"""Batched fixed-step RK4 of the rigid tether (:mod:`tether_env.physics.rigid`'s equations).

The length acceleration over an integration interval is held as the affine law
``Lddot = gain * L + offset``; a system stops at the first substep that leaves the length stops,
exceeds the angle limit or goes slack, and the event is reported.  ``integrate_batch`` is the
compiled kernel the env steps; ``integrate`` and ``simulate`` are its checked numpy front ends.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.physics.rigid import (
    FloatArray,
    accelerations_from_trig,
    tension_from_trig,
    tension_per_mass,
)

tension_jit = njit(tension_per_mass)
"""Eq. (3) compiled for numba callers (same arguments as :func:`tension_per_mass`)."""


class IntegratorParams(NamedTuple):
    """What the batched integrator needs, as one struct that numba accepts."""

    orbit_rate: float
    """omega (rad/s)."""
    n_substeps: int
    """Equal RK4 substeps per interval."""
    substep: float
    """Length of one substep (s)."""
    min_length: float
    """Lower length stop (m)."""
    max_length: float
    """Upper length stop (m)."""
    angle_limit: float
    """Largest |theta| or |phi| (rad)."""
    tension_floor: float
    """Tension per unit mass below which the tether counts as slack (N/kg); 0, or -inf to integrate through."""


class StepResult(NamedTuple):
    """What the integrator reports for each system."""

    min_tension: FloatArray
    """Lowest tension per unit mass at the start and the end of each substep (N/kg)."""
    event: npt.NDArray[np.int8]
    """0 none, 1 tension < 0, 2 length outside its stops, 3 angle beyond its limit."""
    elapsed: FloatArray
    """Time integrated before the event, or the full interval (s)."""


def zero_step_result(n: int) -> StepResult:
    """A zeroed :class:`StepResult` of ``n`` systems, for a kernel to fill."""
    return StepResult(np.zeros(n), np.zeros(n, dtype=np.int8), np.zeros(n))


def check_batch_state(state: FloatArray, width: int) -> None:
    """ValueError unless ``state`` is an (N, ``width``) C-contiguous float64 array (integrators update it in place)."""
    if state.ndim != 2 or state.shape[1] != width:
        raise ValueError(f"state must have shape (N, {width}), got {state.shape}")
    if state.dtype != np.float64 or not state.flags.c_contiguous:
        raise ValueError("state must be a C-contiguous float64 array (it is updated in place)")


def per_system(values: npt.ArrayLike, n: int) -> FloatArray:
    """A scalar or (n,) law coefficient as a fresh (n,) float64 array, one value per system."""
    return np.broadcast_to(np.asarray(values, dtype=np.float64), (n,)).copy()


@njit
def _rk4_substep(
    state: tuple[float, float, float, float, float, float],
    trig: tuple[float, float, float, float],
    gain: float,
    offset: float,
    omega: float,
    dt: float,
) -> tuple[float, float, float, float, float, float]:
    """One classical RK4 step; ``trig`` = sin/cos of the starting angles (the caller has them)."""
    theta, theta_dot, phi, phi_dot, length, length_dot = state
    sin_theta, cos_theta, sin_phi, cos_phi = trig
    # Stage 1
    a1, b1 = accelerations_from_trig(
        sin_theta, cos_theta, sin_phi, cos_phi, theta_dot, phi_dot, length, length_dot, omega
    )
    c1 = gain * length + offset
    h = 0.5 * dt
    # Stage 2
    t2, td2, p2, pd2, l2, ld2 = (
        theta + h * theta_dot,
        theta_dot + h * a1,
        phi + h * phi_dot,
        phi_dot + h * b1,
        length + h * length_dot,
        length_dot + h * c1,
    )
    a2, b2 = accelerations_from_trig(math.sin(t2), math.cos(t2), math.sin(p2), math.cos(p2), td2, pd2, l2, ld2, omega)
    c2 = gain * l2 + offset
    # Stage 3
    t3, td3, p3, pd3, l3, ld3 = (
        theta + h * td2,
        theta_dot + h * a2,
        phi + h * pd2,
        phi_dot + h * b2,
        length + h * ld2,
        length_dot + h * c2,
    )
    a3, b3 = accelerations_from_trig(math.sin(t3), math.cos(t3), math.sin(p3), math.cos(p3), td3, pd3, l3, ld3, omega)
    c3 = gain * l3 + offset
    # Stage 4
    t4, td4, p4, pd4, l4, ld4 = (
        theta + dt * td3,
        theta_dot + dt * a3,
        phi + dt * pd3,
        phi_dot + dt * b3,
        length + dt * ld3,
        length_dot + dt * c3,
    )
    a4, b4 = accelerations_from_trig(math.sin(t4), math.cos(t4), math.sin(p4), math.cos(p4), td4, pd4, l4, ld4, omega)
    c4 = gain * l4 + offset
    s = dt / 6.0
    return (
        theta + s * (theta_dot + 2.0 * td2 + 2.0 * td3 + td4),
        theta_dot + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        phi + s * (phi_dot + 2.0 * pd2 + 2.0 * pd3 + pd4),
        phi_dot + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        length + s * (length_dot + 2.0 * ld2 + 2.0 * ld3 + ld4),
        length_dot + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
    )


@njit
def integrate_batch(
    state: FloatArray,
    gain: FloatArray,
    offset: FloatArray,
    active: npt.NDArray[np.bool_],
    p: IntegratorParams,
    out: StepResult,
) -> None:
    """Advance the rows of ``state`` with ``active[i]`` over one interval, in place (see :func:`integrate`)."""
    omega = p.orbit_rate
    dt = p.substep
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        s = (state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5])
        g = gain[i]
        c = offset[i]
        # sin/cos of the angles at each substep boundary serve both the tension check there and
        # the first RK4 stage of the next substep: 4 trig calls per substep saved, same results.
        trig = (math.sin(s[0]), math.cos(s[0]), math.sin(s[2]), math.cos(s[2]))
        tension = tension_from_trig(trig[1], trig[3], s[1], s[3], s[4], g * s[4] + c, omega)
        lowest = tension
        code = 0
        steps_done = 0
        if tension < p.tension_floor:
            code = 1
        else:
            for _ in range(p.n_substeps):
                s = _rk4_substep(s, trig, g, c, omega, dt)
                steps_done += 1
                trig = (math.sin(s[0]), math.cos(s[0]), math.sin(s[2]), math.cos(s[2]))
                tension = tension_from_trig(trig[1], trig[3], s[1], s[3], s[4], g * s[4] + c, omega)
                if tension < lowest:
                    lowest = tension
                if tension < p.tension_floor:
                    code = 1
                elif s[4] < p.min_length or s[4] > p.max_length:
                    code = 2
                elif abs(s[0]) > p.angle_limit or abs(s[2]) > p.angle_limit:
                    code = 3
                if code != 0:
                    break
        for j in range(6):
            state[i, j] = s[j]
        out.min_tension[i] = lowest
        out.event[i] = code
        out.elapsed[i] = steps_done * dt


def integrate(
    state: FloatArray,
    length_accel_gain: npt.ArrayLike,
    length_accel_offset: npt.ArrayLike,
    orbit_rate: float,
    duration: float,
    max_substep: float = 1.0,
    min_length: float = 0.0,
    max_length: float = math.inf,
    angle_limit: float = math.inf,
    active: npt.NDArray[np.bool_] | None = None,
    stop_on_slack: bool = True,
) -> StepResult:
    """Advance a batch of systems in place by ``duration`` seconds with RK4.

    ``state`` is an ``(N, 6)`` float64 C-contiguous array, updated in place.
    Over the interval each system's length acceleration is
    ``gain * L + offset`` (zero-order hold of the command), integrated with
    ``ceil(duration / max_substep)`` equal substeps.  A system stops at the
    first substep end where tension is negative, the length leaves
    ``[min_length, max_length]`` or an angle exceeds ``angle_limit``; its
    state is left there and the event is reported (``stop_on_slack=False``
    integrates through negative tension, for analysis).  Systems with
    ``active[i] == False`` are not touched.
    """
    check_batch_state(state, 6)
    if not (duration > 0 and max_substep > 0):
        raise ValueError("duration and max_substep must be > 0 s")
    n = state.shape[0]
    gain = per_system(length_accel_gain, n)
    offset = per_system(length_accel_offset, n)
    n_substeps = max(1, math.ceil(duration / max_substep - 1e-9))
    if active is None:
        active = np.ones(n, dtype=np.bool_)
    p = IntegratorParams(
        float(orbit_rate),
        n_substeps,
        duration / n_substeps,
        float(min_length),
        float(max_length),
        float(angle_limit),
        0.0 if stop_on_slack else -math.inf,
    )
    result = zero_step_result(n)
    integrate_batch(state, gain, offset, active, p, result)
    return result


def simulate(
    initial_state: npt.ArrayLike,
    orbit_rate: float,
    duration: float,
    step: float = 1.0,
    length_accel_gain: float = 0.0,
    length_accel_offset: float = 0.0,
) -> FloatArray:
    """Trajectory of one system without limits, sampled every ``step`` seconds.

    Returns an ``(n + 1, 6)`` array of states at ``t = 0, step, ..., n * step``
    with ``n = round(duration / step)``, under ``Lddot = gain * L + offset``.
    """
    state = np.array(initial_state, dtype=np.float64).reshape(1, 6)
    n = round(duration / step)
    out = np.empty((n + 1, 6))
    out[0] = state[0]
    for k in range(n):
        integrate(state, length_accel_gain, length_accel_offset, orbit_rate, step, step, stop_on_slack=False)
        out[k + 1] = state[0]
    return out
