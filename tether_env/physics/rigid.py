"""Pitch/roll/length dynamics of an end mass on a massless rigid tether.

Pure functions of the physical state, with no reinforcement-learning import.
The equations are the note's Eqs. (1)-(3), per unit end mass, SI units:

    theta_ddot = -2 Ldot (omega + theta_dot) / L + 2 (omega + theta_dot) phi_dot tan(phi)
                 - 3 omega^2 sin(theta) cos(theta)
    phi_ddot   = -2 Ldot phi_dot / L - (omega + theta_dot)^2 sin(phi) cos(phi)
                 - 3 omega^2 cos^2(theta) sin(phi) cos(phi)
    T / m      = L [phi_dot^2 + (omega + theta_dot)^2 cos^2(phi)
                    + omega^2 (3 cos^2(theta) cos^2(phi) - 1)] - Lddot

theta is the in-plane (pitch) angle, phi the out-of-plane (roll) angle and L
the tether length.  Each equation is written once, below, as a plain function
of floats or numpy arrays; the batched integrator compiles those same
functions with numba.

A state array has the last axis ``(theta, theta_dot, phi, phi_dot, length,
length_dot)`` (rad, rad/s, rad, rad/s, m, m/s).  The length acceleration over
an integration interval is the affine law ``Lddot = gain * L + offset``
(gain in 1/s^2, offset in m/s^2), which holds both a constant acceleration
(gain = 0) and the note's deployment at a fixed fraction of c omega^2 L.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import jitable

FloatArray = npt.NDArray[np.float64]
ArrayLike = Any  # float or ndarray; the equations broadcast over both

#: Index of each state component in a state array's last axis.
THETA, THETA_DOT, PHI, PHI_DOT, LENGTH, LENGTH_DOT = range(6)
STATE_FIELDS = ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot")

#: Event codes returned by the integrator.
EVENT_NONE, EVENT_TENSION, EVENT_LENGTH, EVENT_ANGLE = 0, 1, 2, 3
EVENT_NAMES = {EVENT_NONE: "", EVENT_TENSION: "tension", EVENT_LENGTH: "length", EVENT_ANGLE: "angle"}


class TetherState(NamedTuple):
    """Physical state, SI units (floats for one system, arrays for a batch)."""

    theta: Any
    """Pitch (in-plane) angle (rad)."""
    theta_dot: Any
    """Pitch rate relative to the orbiting frame (rad/s)."""
    phi: Any
    """Roll (out-of-plane) angle (rad)."""
    phi_dot: Any
    """Roll rate (rad/s)."""
    length: Any
    """Tether length (m)."""
    length_dot: Any
    """Tether length rate, positive when deploying (m/s)."""

    def as_array(self) -> FloatArray:
        """Stack into an array with the components on the last axis."""
        return stack_components(self)

    @classmethod
    def from_array(cls, state: npt.ArrayLike) -> TetherState:
        return cls(*split_components(state, 6))


def stack_components(components: Iterable[ArrayLike]) -> FloatArray:
    """A state's components (floats, or arrays of one shape) stacked into one float64 array, on its last axis."""
    return np.stack([np.asarray(v, dtype=np.float64) for v in components], axis=-1)


def split_components(state: npt.ArrayLike, count: int) -> tuple[Any, ...]:
    """The first ``count`` components of a state array (the slices of its last axis), as float64."""
    arr = np.asarray(state, dtype=np.float64)
    return tuple(arr[..., i] for i in range(count))


def orbit_rate(altitude: float, earth_mu: float = 3.986004418e14, earth_radius: float = 6_378_137.0) -> float:
    """Angular rate of a circular orbit at ``altitude`` (m) above ``earth_radius`` (rad/s)."""
    if altitude <= -earth_radius or earth_mu <= 0:
        raise ValueError("orbit radius and earth_mu must be positive")
    return math.sqrt(earth_mu / (earth_radius + altitude) ** 3)


# ---------------------------------------------------------------------------
# The equations, written once, in terms of the sines and cosines of the two
# angles (the batched integrator reuses them between RK4 stages).  They are
# plain arithmetic, so they work on floats and arrays in Python and compile
# to scalar code under numba.
# ---------------------------------------------------------------------------


@jitable
def accelerations_from_trig(
    sin_theta: ArrayLike,
    cos_theta: ArrayLike,
    sin_phi: ArrayLike,
    cos_phi: ArrayLike,
    theta_dot: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_dot: ArrayLike,
    orbit_rate: float,
) -> tuple[Any, Any]:
    """Eqs. (1)-(2) given sin and cos of theta and phi (rad/s^2)."""
    inertial_pitch_rate = orbit_rate + theta_dot
    gravity = 3.0 * orbit_rate * orbit_rate
    theta_ddot = (
        -2.0 * length_dot * inertial_pitch_rate / length
        + 2.0 * inertial_pitch_rate * phi_dot * sin_phi / cos_phi
        - gravity * sin_theta * cos_theta
    )
    phi_ddot = (
        -2.0 * length_dot * phi_dot / length
        - inertial_pitch_rate * inertial_pitch_rate * sin_phi * cos_phi
        - gravity * cos_theta * cos_theta * sin_phi * cos_phi
    )
    return theta_ddot, phi_ddot


@jitable
def tension_from_trig(
    cos_theta: ArrayLike,
    cos_phi: ArrayLike,
    theta_dot: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_accel: ArrayLike,
    orbit_rate: float,
) -> Any:
    """Eq. (3) given cos theta and cos phi (N/kg = m/s^2)."""
    inertial_pitch_rate = orbit_rate + theta_dot
    return (
        length
        * (
            phi_dot * phi_dot
            + inertial_pitch_rate * inertial_pitch_rate * cos_phi * cos_phi
            + orbit_rate * orbit_rate * (3.0 * cos_theta * cos_theta * cos_phi * cos_phi - 1.0)
        )
        - length_accel
    )


def libration_accelerations(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    phi: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_dot: ArrayLike,
    orbit_rate: float,
) -> tuple[Any, Any]:
    """Pitch and roll accelerations of Eqs. (1)-(2) (rad/s^2)."""
    return accelerations_from_trig(
        np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi), theta_dot, phi_dot, length, length_dot, orbit_rate
    )


def tension_per_mass(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    phi: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_accel: ArrayLike,
    orbit_rate: float,
) -> Any:
    """Tether tension per unit end mass, Eq. (3) (N/kg = m/s^2)."""
    return tension_from_trig(np.cos(theta), np.cos(phi), theta_dot, phi_dot, length, length_accel, orbit_rate)


def linearized_accelerations(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    phi: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_dot: ArrayLike,
    orbit_rate: float,
) -> tuple[Any, Any]:
    """Small-angle pitch and roll accelerations of Eqs. (4)-(5) (rad/s^2)."""
    theta_ddot = -2.0 * length_dot * (orbit_rate + theta_dot) / length - 3.0 * orbit_rate**2 * theta
    phi_ddot = -2.0 * length_dot * phi_dot / length - 4.0 * orbit_rate**2 * phi
    return theta_ddot, phi_ddot


def linear_pitch_frequency(orbit_rate: float) -> float:
    """Small-amplitude pitch libration frequency sqrt(3) omega (rad/s)."""
    return math.sqrt(3.0) * orbit_rate


def linear_roll_frequency(orbit_rate: float) -> float:
    """Small-amplitude roll libration frequency 2 omega (rad/s)."""
    return 2.0 * orbit_rate


def jacobi_integral(
    theta: ArrayLike, theta_dot: ArrayLike, phi: ArrayLike, phi_dot: ArrayLike, length: ArrayLike, orbit_rate: float
) -> Any:
    """Jacobi-like integral J per unit mass (m^2/s^2), constant when Ldot = Lddot = 0.

    J = 1/2 L^2 (phi_dot^2 + theta_dot^2 cos^2 phi)
        - 1/2 omega^2 L^2 (3 cos^2 theta cos^2 phi - sin^2 phi)
    """
    cos_phi = np.cos(phi)
    sin_phi = np.sin(phi)
    cos_theta = np.cos(theta)
    kinetic = 0.5 * length**2 * (phi_dot**2 + theta_dot**2 * cos_phi**2)
    potential = 0.5 * orbit_rate**2 * length**2 * (3.0 * cos_theta**2 * cos_phi**2 - sin_phi**2)
    return kinetic - potential


def reeling_energy(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    phi: ArrayLike,
    phi_dot: ArrayLike,
    length: ArrayLike,
    length_dot: ArrayLike,
    orbit_rate: float,
) -> Any:
    """J' = J + 1/2 Ldot^2 (m^2/s^2); it obeys dJ'/dt = -(T/m) Ldot."""
    return jacobi_integral(theta, theta_dot, phi, phi_dot, length, orbit_rate) + 0.5 * length_dot**2


def roll_energy(phi: ArrayLike, phi_dot: ArrayLike, orbit_rate: float) -> Any:
    """The note's energy-like roll metric, Eq. (12a): phi_dot^2 + 4 omega^2 phi^2 (1/s^2)."""
    return phi_dot * phi_dot + 4.0 * orbit_rate * orbit_rate * phi * phi


def pitch_energy(theta: ArrayLike, theta_dot: ArrayLike, orbit_rate: float) -> Any:
    """The pitch analogue of Eq. (12a): theta_dot^2 + 3 omega^2 theta^2 (1/s^2)."""
    return theta_dot * theta_dot + 3.0 * orbit_rate * orbit_rate * theta * theta


def roll_amplitude(phi: ArrayLike, phi_dot: ArrayLike, orbit_rate: float) -> Any:
    """Equivalent linear roll amplitude sqrt(E_phi) / (2 omega) (rad)."""
    return np.sqrt(roll_energy(phi, phi_dot, orbit_rate)) / (2.0 * orbit_rate)


def pitch_amplitude(theta: ArrayLike, theta_dot: ArrayLike, orbit_rate: float) -> Any:
    """Equivalent linear pitch amplitude sqrt(E_theta) / (sqrt(3) omega) (rad)."""
    return np.sqrt(pitch_energy(theta, theta_dot, orbit_rate)) / (math.sqrt(3.0) * orbit_rate)


def linear_mode_state(
    roll_amplitude: ArrayLike,
    roll_phase: ArrayLike,
    pitch_amplitude: ArrayLike,
    pitch_phase: ArrayLike,
    length: ArrayLike,
    orbit_rate: float,
) -> FloatArray:
    """State on the linear roll and pitch modes: phi = A cos(psi), phi_dot = -2 omega A sin(psi)."""
    pitch_freq = math.sqrt(3.0) * orbit_rate
    roll_freq = 2.0 * orbit_rate
    return TetherState(
        theta=np.asarray(pitch_amplitude) * np.cos(pitch_phase),
        theta_dot=-pitch_freq * np.asarray(pitch_amplitude) * np.sin(pitch_phase),
        phi=np.asarray(roll_amplitude) * np.cos(roll_phase),
        phi_dot=-roll_freq * np.asarray(roll_amplitude) * np.sin(roll_phase),
        length=np.asarray(length, dtype=np.float64),
        length_dot=np.zeros_like(np.asarray(length, dtype=np.float64)),
    ).as_array()
