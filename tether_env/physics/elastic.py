"""Elastic tether: the end mass on a damped axial spring paid out by the reel.

The note models the tether as a massless rigid rod.  Here it is a massless
spring-damper whose unstretched length is paid out by the reel.  Per unit end
mass, SI units.  The state has eight components, the six of the rigid model
followed by the reel's two::

    (theta, theta_dot, phi, phi_dot, length, length_dot, reel_length, reel_rate)

``length`` L is the distance of the end mass from the attachment point and
``reel_length`` l the unstretched tether length deployed; the stretch is
x = L - l.  The equations:

    theta_ddot, phi_ddot   Eqs. (1)-(2) of the note, unchanged, in L and Ldot
    Lddot = L [phi_dot^2 + (omega + theta_dot)^2 cos^2 phi
               + omega^2 (3 cos^2 theta cos^2 phi - 1)] - T/m
    T/m   = max(0, (k/l) (L - l) + 2 zeta sqrt(k/l) (Ldot - l_dot))
    l_ddot = the reel law: the normalized action's acceleration applied to the reel
             (+1 is c omega^2 l, following l through the step; -1 is minus the brake limit)

with k = EA/m (m/s^2) and zeta the damping ratio of the axial mode.  The
tether pulls but never pushes.  The radial equation is Eq. (3) read the other
way: the rigid model's tension is whatever makes Lddot equal the command; here
the spring sets T and the end mass's Lddot follows.

Energy.  With J the Jacobi integral of the note (in L) and V = 1/2 (k/l) x^2
the spring energy, E = J + 1/2 Ldot^2 + V obeys exactly

    dE/dt = -(T l_dot + 1/2 (k/l^2) x^2 l_dot + (T - (k/l) x) xdot)

The first term is the work the reel takes from the end mass (the rigid model's
dJ'/dt = -T Ldot with the reel's rate in place of the end mass's), the second
the change of the spring energy at fixed stretch as the spring grows softer
with l (k/l), the third the damper's power 2 zeta sqrt(k/l) xdot^2 >= 0 while
the tether is taut.  With a fixed reel and zeta = 0, E is conserved.
Derivation: dJ'/dt = -T Ldot holds for any radial force T on the end mass
(the rigid model's balance, which does not use Eq. 3's Lddot), and
dV/dt = (k/l) x xdot - 1/2 (k/l^2) x^2 l_dot; add them and use
Ldot = l_dot + xdot.

Every equation is written once below as a plain function of floats or numpy
arrays (the rigid Eqs. 1-3 are reused from :mod:`tether_env.physics.rigid`); the
integrators in :mod:`tether_env.physics.elastic_integrator` compile the same
functions.  No gymnasium import.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import jitable
from tether_env.params import TetherParams
from tether_env.physics.rigid import (
    STATE_FIELDS,
    FloatArray,
    accelerations_from_trig,
    jacobi_integral,
    split_components,
    stack_components,
    tension_from_trig,
)

ArrayLike = Any  # float or ndarray; the equations broadcast over both

#: Index of the reel's components in an elastic state's last axis (after the six rigid ones).
REEL_LENGTH, REEL_RATE = 6, 7
ELASTIC_STATE_FIELDS = (*STATE_FIELDS, "reel_length", "reel_rate")

#: Young's modulus of a high-modulus polyethylene (HMPE) fibre line (Pa).
HMPE_YOUNG_MODULUS = 100e9
#: Diameter of the default line (m).
DEFAULT_LINE_DIAMETER = 1e-3
#: End mass of the default system (kg).
DEFAULT_END_MASS = 50.0


class ElasticTetherState(NamedTuple):
    """Physical state of the elastic model, SI units (floats for one system, arrays for a batch)."""

    theta: Any
    """Pitch (in-plane) angle of the end mass (rad)."""
    theta_dot: Any
    """Pitch rate relative to the orbiting frame (rad/s)."""
    phi: Any
    """Roll (out-of-plane) angle of the end mass (rad)."""
    phi_dot: Any
    """Roll rate (rad/s)."""
    length: Any
    """Distance of the end mass from the attachment point, L (m)."""
    length_dot: Any
    """Its rate, Ldot (m/s)."""
    reel_length: Any
    """Unstretched tether length deployed by the reel, l (m): what the reel encoder measures."""
    reel_rate: Any
    """Reel pay-out rate, l_dot (m/s)."""

    def as_array(self) -> FloatArray:
        """Stack into an array with the components on the last axis."""
        return stack_components(self)

    @classmethod
    def from_array(cls, state: npt.ArrayLike) -> ElasticTetherState:
        arr = np.asarray(state, dtype=np.float64)
        if arr.shape[-1] != 8:
            raise ValueError(f"an elastic state has 8 components on its last axis, got shape {arr.shape}")
        return cls(*split_components(arr, 8))


class AxialSpring(NamedTuple):
    """The tether's axial spring as the compiled kernels take it (the elastic integrator, the yo-yo law's
    stretch limits): built from :class:`~tether_env.TetherParams` by :func:`axial_spring`, which is where
    its two numbers are set and validated."""

    axial_stiffness: float
    """k = EA / m (m/s^2): the spring constant per unit end mass is k / l (1/s^2)."""
    damping_ratio: float
    """zeta (-): the damper's coefficient per unit mass is 2 zeta sqrt(k / l) (1/s)."""


def axial_spring(params: TetherParams) -> AxialSpring:
    """The :class:`AxialSpring` of ``params`` (``axial_stiffness``, ``axial_damping_ratio``)."""
    return AxialSpring(float(params.axial_stiffness), float(params.axial_damping_ratio))


def line_axial_stiffness(young_modulus: float, diameter: float, end_mass: float) -> float:
    """k = E pi (d/2)^2 / m of a round line (m/s^2): ``TetherParams(axial_stiffness=...)`` for a line.

    The default 1,570 m/s^2 is a 1-mm line (A = 7.85e-7 m^2) of high-modulus polyethylene (HMPE:
    Dyneema / Spectra fibre, tensile modulus of order 100 GPa; a braided line is somewhat softer than
    its fibre), EA = 7.85e4 N, on a 50-kg end mass.  The axial mode then runs at sqrt(k/l) = 1.25 rad/s
    at 1 km (period 5.0 s), 1,300 times the orbit rate.  Such a line breaks near 2-3 kN, far above the
    0.14 N (2.8e-3 N/kg x 50 kg) of static tension at 1 km, so strength is not the issue; stretch is
    (1.8 mm).  The default damping ratio 0.05: braided polymer lines dissipate a few percent of the
    strain energy per cycle (loss factors of order 0.05-0.1); a middle value, not a measurement.  The
    derived limits depend little on it: the first tension trough after a step is (1 + exp(-pi zeta ...))
    times the step, 2.0 at zeta = 0 and 1.86 at 0.05.
    """
    if not (young_modulus > 0 and diameter > 0 and end_mass > 0):
        raise ValueError("young_modulus, diameter and end_mass must be > 0")
    return float(young_modulus * math.pi * (0.5 * diameter) ** 2 / end_mass)


def axial_rate(axial_stiffness: float, reel_length: ArrayLike) -> Any:
    """Undamped axial frequency sqrt(k / l) (rad/s)."""
    return np.sqrt(axial_stiffness / np.asarray(reel_length, dtype=np.float64))


def axial_period(axial_stiffness: float, damping_ratio: float, reel_length: ArrayLike) -> Any:
    """Damped axial period 2 pi / (sqrt(k / l) sqrt(1 - zeta^2)) (s)."""
    return 2 * math.pi / (axial_rate(axial_stiffness, reel_length) * math.sqrt(1.0 - damping_ratio**2))


# ---------------------------------------------------------------------------
# The equations, written once (plain arithmetic: floats and arrays in Python,
# scalar code under numba).
# ---------------------------------------------------------------------------


@jitable
def spring_damper_force(
    stretch: ArrayLike, stretch_rate: ArrayLike, reel_length: ArrayLike, axial_stiffness: float, damping_ratio: float
) -> Any:
    """(k/l) x + 2 zeta sqrt(k/l) xdot per unit mass (N/kg), before the tether's max(0, .).

    Negative values are the push a rod would need: the tether is then slack.
    """
    stiffness = axial_stiffness / reel_length
    return stiffness * stretch + 2.0 * damping_ratio * np.sqrt(stiffness) * stretch_rate


@jitable
def axial_tension(
    stretch: ArrayLike, stretch_rate: ArrayLike, reel_length: ArrayLike, axial_stiffness: float, damping_ratio: float
) -> Any:
    """T/m = max(0, (k/l) x + 2 zeta sqrt(k/l) xdot) (N/kg): the tether pulls, never pushes."""
    force = spring_damper_force(stretch, stretch_rate, reel_length, axial_stiffness, damping_ratio)
    # 0.5 (f + |f|) is max(0, f) exactly, for floats and arrays alike.
    return 0.5 * (force + np.abs(force))


@jitable
def end_mass_accel_from_trig(
    cos_theta: ArrayLike,
    cos_phi: ArrayLike,
    theta_dot: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    tension: ArrayLike,
    orbit_rate: float,
) -> Any:
    """Lddot = L [phi_dot^2 + (omega + theta_dot)^2 cos^2 phi + omega^2 (3 cos^2 theta cos^2 phi - 1)] - T/m.

    Eq. (3) solved for Lddot, so the same function serves both (m/s^2).
    """
    return tension_from_trig(cos_theta, cos_phi, theta_dot, phi_dot, length, tension, orbit_rate)


def elastic_derivatives(
    state: npt.ArrayLike, reel_accel: ArrayLike, orbit_rate: float, axial_stiffness: float, damping_ratio: float
) -> FloatArray:
    """d/dt of an elastic state (shape (..., 8)) under the reel acceleration ``reel_accel`` (m/s^2)."""
    s = ElasticTetherState.from_array(state)
    sin_theta, cos_theta = np.sin(s.theta), np.cos(s.theta)
    sin_phi, cos_phi = np.sin(s.phi), np.cos(s.phi)
    theta_ddot, phi_ddot = accelerations_from_trig(
        sin_theta, cos_theta, sin_phi, cos_phi, s.theta_dot, s.phi_dot, s.length, s.length_dot, orbit_rate
    )
    tension = axial_tension(
        s.length - s.reel_length, s.length_dot - s.reel_rate, s.reel_length, axial_stiffness, damping_ratio
    )
    length_ddot = end_mass_accel_from_trig(cos_theta, cos_phi, s.theta_dot, s.phi_dot, s.length, tension, orbit_rate)
    reel = np.broadcast_to(np.asarray(reel_accel, dtype=np.float64), np.shape(s.theta))
    return ElasticTetherState(
        s.theta_dot, theta_ddot, s.phi_dot, phi_ddot, s.length_dot, length_ddot, s.reel_rate, reel
    ).as_array()


def tension_of_state(state: npt.ArrayLike, axial_stiffness: float, damping_ratio: float) -> Any:
    """T/m of elastic state(s) (N/kg)."""
    s = ElasticTetherState.from_array(state)
    return axial_tension(
        s.length - s.reel_length, s.length_dot - s.reel_rate, s.reel_length, axial_stiffness, damping_ratio
    )


def stretch_of_state(state: npt.ArrayLike) -> Any:
    """x = L - l (m): the end mass's distance beyond the unstretched tether."""
    s = ElasticTetherState.from_array(state)
    return s.length - s.reel_length


# ---------------------------------------------------------------------------
# Energy
# ---------------------------------------------------------------------------


def spring_energy(length: ArrayLike, reel_length: ArrayLike, axial_stiffness: float) -> Any:
    """V = 1/2 (k/l) (L - l)^2 per unit mass (m^2/s^2)."""
    return 0.5 * axial_stiffness / reel_length * (length - reel_length) ** 2


def elastic_energy(state: npt.ArrayLike, orbit_rate: float, axial_stiffness: float) -> Any:
    """E = J + 1/2 Ldot^2 + 1/2 (k/l) (L - l)^2 (m^2/s^2): constant with a fixed reel and zeta = 0."""
    s = ElasticTetherState.from_array(state)
    jacobi = jacobi_integral(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, orbit_rate)
    return jacobi + 0.5 * s.length_dot**2 + spring_energy(s.length, s.reel_length, axial_stiffness)


class EnergyFlows(NamedTuple):
    """The three ways :func:`elastic_energy` leaves the end mass and spring (W/kg = m^2/s^3).

    ``dE/dt = -(reel + softening + damper)``.
    """

    reel: Any
    """T l_dot: work taken by the reel (negative while it reels in against the tension)."""
    softening: Any
    """1/2 (k / l^2) x^2 l_dot: spring energy released at fixed stretch as k/l falls with l."""
    damper: Any
    """(T - (k/l) x) xdot: the damper's power, 2 zeta sqrt(k/l) xdot^2 while taut."""


def energy_flows(state: npt.ArrayLike, axial_stiffness: float, damping_ratio: float) -> EnergyFlows:
    """The terms of the exact energy balance of the elastic model (see the module docstring)."""
    s = ElasticTetherState.from_array(state)
    stretch = s.length - s.reel_length
    stretch_rate = s.length_dot - s.reel_rate
    tension = axial_tension(stretch, stretch_rate, s.reel_length, axial_stiffness, damping_ratio)
    stiffness = axial_stiffness / s.reel_length
    return EnergyFlows(
        reel=tension * s.reel_rate,
        softening=0.5 * stiffness / s.reel_length * stretch**2 * s.reel_rate,
        damper=(tension - stiffness * stretch) * stretch_rate,
    )


# ---------------------------------------------------------------------------
# The static-equilibrium start and the reel law
# ---------------------------------------------------------------------------


def equilibrium_reel(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    phi: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_dot: ArrayLike,
    orbit_rate: float,
    axial_stiffness: float,
) -> tuple[Any, Any]:
    """Reel length and rate that put a rigid-model state in static axial equilibrium.

    The spring carries the Eq. (3) tension at Lddot = 0, T_eq = L [phi_dot^2 + ...],
    with no damper force (reel rate = length rate): (k/l)(L - l) = T_eq, so
    l = k L / (k + T_eq) in closed form.  Raises ValueError where T_eq <= 0 (no
    taut equilibrium: the rigid tether would be slack at rest too).
    """
    t_eq = tension_from_trig(
        np.cos(theta), np.cos(phi), theta_dot, phi_dot, np.asarray(length, dtype=np.float64), 0.0, orbit_rate
    )
    if np.any(t_eq <= 0):
        raise ValueError(
            "no taut equilibrium: the Eq. (3) tension at rest is <= 0 for this state "
            f"(lowest {np.min(t_eq):.3g} N/kg); the tether would be slack"
        )
    reel_length = axial_stiffness * np.asarray(length, dtype=np.float64) / (axial_stiffness + t_eq)
    return reel_length, np.asarray(length_dot, dtype=np.float64) + np.zeros_like(reel_length)


def elastic_state_from_rigid(state: npt.ArrayLike, orbit_rate: float, axial_stiffness: float) -> FloatArray:
    """An (..., 6) rigid-model state extended to (..., 8) in static axial equilibrium (see :func:`equilibrium_reel`)."""
    arr = np.asarray(state, dtype=np.float64)
    if arr.shape[-1] != 6:
        raise ValueError(f"a rigid state has 6 components on its last axis, got shape {arr.shape}")
    theta, theta_dot, phi, phi_dot, length, length_dot = split_components(arr, 6)
    reel_length, reel_rate = equilibrium_reel(
        theta, theta_dot, phi, phi_dot, length, length_dot, orbit_rate, axial_stiffness
    )
    return np.ascontiguousarray(np.concatenate([arr, reel_length[..., None], reel_rate[..., None]], axis=-1))


def reel_law_from_action(
    action: ArrayLike, deploy_accel_gain: float, brake_accel_limit: float
) -> tuple[FloatArray, FloatArray]:
    """The env's normalized action map, applied to the reel: l_ddot = gain * l + offset.

    ``a`` is clipped to [-1, 1]; ``a >= 0``: gain = a c omega^2 (follows l through the
    step), offset = 0; ``a < 0``: gain = 0, offset = a * brake_accel_limit.
    """
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    gain = np.where(a >= 0.0, a * deploy_accel_gain, 0.0)
    offset = np.where(a >= 0.0, 0.0, a * brake_accel_limit)
    return gain, offset


@jitable
def slew_lag(initial_lag: float, max_jerk: float, time: float) -> float:
    """Reel acceleration minus its command, ``time`` s into an interval under the slew limit.

    The reel acceleration moves toward the command at the jerk limit until it
    gets there: lag(t) = sign(lag0) max(|lag0| - j t, 0).  With no limit
    (j = inf) the lag is 0 from the start.
    """
    if initial_lag == 0.0:
        return 0.0
    if initial_lag > 0.0:
        return max(initial_lag - max_jerk * time, 0.0)
    return min(initial_lag + max_jerk * time, 0.0)


@jitable
def _reel_segment(
    reel_length: float, reel_rate: float, gain: float, accel0: float, accel_slope: float, dt: float
) -> tuple[float, float]:
    """Exact solution of l_ddot = gain l + accel0 + accel_slope t over dt from (l, l_dot).

    l(t) = l c + l_dot s + a0 C2 + a1 C3 with c = cosh(r t), s = sinh(r t) / r, C2 = (c - 1) / g,
    C3 = (s - t) / g (r = sqrt(g)); their series in g t^2 (|g t^2| <= 2e-4 in the env) avoid the
    cancellation of the closed forms at small gain.
    """
    g = gain
    t = dt
    q = g * t * t
    if abs(q) < 0.01:  # the first omitted term is q^5 / 10! < 3e-17 of the leading one
        c = 1.0 + q * (1.0 / 2.0 + q * (1.0 / 24.0 + q * (1.0 / 720.0 + q / 40320.0)))
        s = t * (1.0 + q * (1.0 / 6.0 + q * (1.0 / 120.0 + q * (1.0 / 5040.0 + q / 362880.0))))
        c2 = t * t * (0.5 + q * (1.0 / 24.0 + q * (1.0 / 720.0 + q * (1.0 / 40320.0 + q / 3628800.0))))
        c3 = t * t * t * (1.0 / 6.0 + q * (1.0 / 120.0 + q * (1.0 / 5040.0 + q * (1.0 / 362880.0 + q / 39916800.0))))
    elif g > 0.0:
        r = math.sqrt(g)
        c = math.cosh(r * t)
        s = math.sinh(r * t) / r
        c2 = (c - 1.0) / g
        c3 = (s - t) / g
    else:
        r = math.sqrt(-g)
        c = math.cos(r * t)
        s = math.sin(r * t) / r
        c2 = (c - 1.0) / g
        c3 = (s - t) / g
    return (
        reel_length * c + reel_rate * s + accel0 * c2 + accel_slope * c3,
        reel_length * g * s + reel_rate * c + accel0 * s + accel_slope * c2,
    )


@jitable
def reel_advance(
    reel_length: float,
    reel_rate: float,
    time: float,
    dt: float,
    gain: float,
    offset: float,
    initial_lag: float,
    max_jerk: float,
) -> tuple[float, float]:
    """The reel's (l, l_dot) at ``time + dt`` from their values at ``time`` (s into the interval), exactly.

    The reel law l_ddot = gain l + offset + lag(t) is an input, independent of the end mass;
    lag(t) (:func:`slew_lag`) is linear until it reaches 0 at |lag0| / max_jerk, then 0, so the
    motion is two closed-form pieces.
    """
    if initial_lag == 0.0:
        return _reel_segment(reel_length, reel_rate, gain, offset, 0.0, dt)
    closes = abs(initial_lag) / max_jerk
    slope = -max_jerk if initial_lag > 0.0 else max_jerk
    end = time + dt
    if time >= closes:
        return _reel_segment(reel_length, reel_rate, gain, offset, 0.0, dt)
    lag_now = initial_lag + slope * time
    if end <= closes:
        return _reel_segment(reel_length, reel_rate, gain, offset + lag_now, slope, dt)
    mid_length, mid_rate = _reel_segment(reel_length, reel_rate, gain, offset + lag_now, slope, closes - time)
    return _reel_segment(mid_length, mid_rate, gain, offset, 0.0, end - closes)
