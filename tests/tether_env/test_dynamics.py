"""Physics of tether_env.physics.rigid: invariants, periods, momentum results, tension.

Every expected value is derived here from the mechanics of an end mass on a
massless rigid tether in a circular orbit (Lagrangian in the orbiting frame,
Hill / Clohessy-Wiltshire gravity gradient), not read from the code.

Lagrangian per unit mass in the orbiting frame (x up the local vertical, y
along the velocity, z along the orbit normal, frame rate omega about z),
tether direction u = (cos th cos ph, sin th cos ph, sin ph):

    Lag = 1/2 Ldot^2 + 1/2 L^2 (phdot^2 + (omega + thdot)^2 cos^2 ph)
          + 1/2 omega^2 L^2 (3 cos^2 th cos^2 ph - 1)

Its theta and phi equations are Eqs. (1)-(2), its L equation with the
tension force gives Eq. (3).  The Jacobi function is
h = J + 1/2 Ldot^2 with J as in NOTES.md, and dh/dt = Q_L Ldot = -(T/m) Ldot.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from tether_env.params import EARTH_MU, EARTH_RADIUS, NOTE_ALTITUDE, TetherParams
from tether_env.physics.rigid import (
    EVENT_NONE,
    TetherState,
    jacobi_integral,
    libration_accelerations,
    linear_pitch_frequency,
    linear_roll_frequency,
    linearized_accelerations,
    orbit_rate,
    reeling_energy,
    tension_per_mass,
)
from tether_env.physics.rigid_integrator import integrate, simulate

OMEGA = TetherParams().orbit_rate
ORBIT = 2 * math.pi / OMEGA


def trajectory(
    state0: list[float] | np.ndarray,
    duration: float,
    sample: float,
    gain: float = 0.0,
    offset: float = 0.0,
    substep: float = 1.0,
) -> np.ndarray:
    """States every ``sample`` s from the batched kernel (``integrate``), substeps <= ``substep``."""
    state = np.array(state0, dtype=np.float64).reshape(1, 6)
    n = round(duration / sample)
    out = np.empty((n + 1, 6))
    out[0] = state[0]
    for k in range(n):
        res = integrate(state, gain, offset, OMEGA, sample, max_substep=substep, stop_on_slack=False)
        assert res.event[0] == EVENT_NONE
        out[k + 1] = state[0]
    return out


def jacobi(traj: np.ndarray) -> np.ndarray:
    s = TetherState.from_array(traj)
    return np.asarray(jacobi_integral(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, OMEGA))


def cumulative_simpson(y: np.ndarray, h: float) -> np.ndarray:
    """Integral of uniformly sampled y from 0 to every even sample index (Simpson's rule)."""
    panels = h / 3.0 * (y[:-2:2] + 4.0 * y[1:-1:2] + y[2::2])
    return np.concatenate([[0.0], np.cumsum(panels)])


# A numpy RK4 of the same state vector, with the accelerations pluggable, used to show that the
# invariant tests are sharp: they fail for a sign error in Eq. (1) or (2).
Accel = Callable[..., tuple[np.ndarray, np.ndarray]]


def numpy_rk4(accel: Accel, y0: np.ndarray, gain: float, offset: float, dt: float, n: int) -> np.ndarray:
    """Integrate (theta, theta_dot, phi, phi_dot, L, Ldot, W) with W' = (T/m) Ldot; returns all samples."""

    def rhs(y: np.ndarray) -> np.ndarray:
        th, thd, ph, phd, ln, lnd, _ = y
        lndd = gain * ln + offset
        a, b = accel(th, thd, ph, phd, ln, lnd, OMEGA)
        work = tension_per_mass(th, thd, ph, phd, ln, lndd, OMEGA) * lnd
        return np.array([thd, a, phd, b, lnd, lndd, work])

    out = np.empty((n + 1, 7))
    y = np.array(y0, dtype=np.float64)
    out[0] = y
    for k in range(n):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * dt * k1)
        k3 = rhs(y + 0.5 * dt * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = y
    return out


def perturbed_roll_coriolis(th, thd, ph, phd, ln, lnd, w):  # type: ignore[no-untyped-def]
    """Eq. (1) with the sign of 2 (omega + thdot) phdot tan(phi) flipped."""
    a, b = libration_accelerations(th, thd, ph, phd, ln, lnd, w)
    return a - 4.0 * (w + thd) * phd * np.tan(ph), b


def perturbed_reel_coriolis(th, thd, ph, phd, ln, lnd, w):  # type: ignore[no-untyped-def]
    """Eq. (1) and (2) with the sign of the -2 Ldot (...) / L terms flipped."""
    a, b = libration_accelerations(th, thd, ph, phd, ln, lnd, w)
    return a + 4.0 * lnd * (w + thd) / ln, b + 4.0 * lnd * phd / ln


def perturbed_roll_stiffness(th, thd, ph, phd, ln, lnd, w):  # type: ignore[no-untyped-def]
    """Eq. (2) with (omega - thdot)^2 instead of (omega + thdot)^2."""
    a, b = libration_accelerations(th, thd, ph, phd, ln, lnd, w)
    s, c = np.sin(ph), np.cos(ph)
    return a, b + (w + thd) ** 2 * s * c - (w - thd) ** 2 * s * c


LIBRATION = [0.1, 0.3 * OMEGA, 0.2, -0.4 * OMEGA, 1000.0, 0.0]
"""A sizeable libration: pitch 0.1 rad, roll 0.2 rad, both with rates (theta, theta_dot, phi, phi_dot, L, Ldot)."""


# ---------------------------------------------------------------------------
# Jacobi integral and energy balance
# ---------------------------------------------------------------------------


def test_jacobi_integral_conserved_over_ten_orbits_at_default_substep() -> None:
    traj = trajectory(LIBRATION, 10 * ORBIT, sample=100.0)  # 1-s substeps inside each sample
    J = jacobi(traj)
    assert np.max(np.abs(J - J[0])) / abs(J[0]) <= 1e-9
    # The libration part of J (J minus its value at rest on the local vertical) is what a sign
    # error would change; it is ~1% of J here, and conserved to better than 1e-7 of itself.
    J_rest = -1.5 * OMEGA**2 * LIBRATION[4] ** 2
    assert np.max(np.abs(J - J[0])) / abs(J[0] - J_rest) <= 1e-7
    # ...while the motion is far from trivial: both angles swing through their amplitude.
    assert np.ptp(traj[:, 0]) > 0.15 and np.ptp(traj[:, 2]) > 0.3


@pytest.mark.parametrize("wrong", [perturbed_roll_coriolis, perturbed_roll_stiffness])
def test_jacobi_check_detects_a_sign_error(wrong: Accel) -> None:
    y0 = np.array([*LIBRATION, 0.0])
    n = round(2 * ORBIT)
    good = numpy_rk4(libration_accelerations, y0, 0.0, 0.0, 1.0, n)
    bad = numpy_rk4(wrong, y0, 0.0, 0.0, 1.0, n)
    drift_good = np.max(np.abs(jacobi(good[:, :6]) - jacobi(good[:1, :6])))
    drift_bad = np.max(np.abs(jacobi(bad[:, :6]) - jacobi(bad[:1, :6])))
    J0 = abs(float(jacobi(good[:1, :6])[0]))
    assert drift_good / J0 <= 1e-9
    assert drift_bad / J0 > 1e-4


# Prescribed length accelerations Lddot = gain * L + offset, with an initial Ldot.
REELING_CASES = {
    # deployment from rest at 2/3 of the tension-safe limit c omega^2 L: L = L0 cosh(1.22 omega t)
    "deploy": (0.0, (2.0 / 3.0) * TetherParams().deploy_accel_gain, 0.0),
    # braking a 1 m/s deployment at a constant -0.005 m/s^2 (stops after 200 s)
    "brake": (1.0, 0.0, -0.005),
    # a retraction started at -0.8 m/s and slowed by a constant +0.002 m/s^2 (below 3 omega^2 L)
    "retract": (-0.8, 0.0, 0.002),
}


@pytest.mark.parametrize("case", sorted(REELING_CASES))
def test_energy_balance_with_moving_tether(case: str) -> None:
    length_dot0, gain, offset = REELING_CASES[case]
    h = 1.0
    duration = 400.0
    state0 = [*LIBRATION[:5], length_dot0]
    traj = trajectory(state0, duration, sample=h, gain=gain, offset=offset, substep=h)
    s = TetherState.from_array(traj)
    length_accel = gain * s.length + offset
    power = tension_per_mass(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, length_accel, OMEGA) * s.length_dot
    work = cumulative_simpson(power, h)
    Jp = reeling_energy(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, s.length_dot, OMEGA)[::2]
    balance = Jp + work
    change = np.max(np.abs(Jp - Jp[0]))
    assert np.ptp(s.length) > 30.0  # the tether really moved
    assert change > 1e-3 * abs(Jp[0])  # ...and J' really changed
    assert np.max(np.abs(balance - balance[0])) <= 1e-9 * abs(Jp[0])
    # J alone (without the reeling terms) is not conserved here: the test is not vacuous.
    J = jacobi(traj)
    assert np.max(np.abs(J - J[0])) > 1e3 * np.max(np.abs(balance - balance[0]))


@pytest.mark.parametrize("wrong", [perturbed_reel_coriolis, perturbed_roll_coriolis, perturbed_roll_stiffness])
def test_energy_balance_detects_a_sign_error(wrong: Accel) -> None:
    _, gain, offset = REELING_CASES["deploy"]
    y0 = np.array([*LIBRATION, 0.0])
    n = 1000

    def worst(accel: Accel) -> float:
        y = numpy_rk4(accel, y0, gain, offset, 1.0, n)
        Jp = reeling_energy(y[:, 0], y[:, 1], y[:, 2], y[:, 3], y[:, 4], y[:, 5], OMEGA)
        b = Jp + y[:, 6]  # W integrated as a seventh state (an independent augmented ODE)
        return float(np.max(np.abs(b - b[0])) / abs(Jp[0]))

    assert worst(libration_accelerations) <= 1e-9
    assert worst(wrong) > 1e-5


def test_numpy_reference_agrees_with_the_kernel() -> None:
    """The numpy RK4 above integrates the same equations as the compiled kernel."""
    _, gain, offset = REELING_CASES["deploy"]
    ref = numpy_rk4(libration_accelerations, np.array([*LIBRATION, 0.0]), gain, offset, 1.0, 500)
    traj = trajectory(LIBRATION, 500.0, sample=1.0, gain=gain, offset=offset)
    np.testing.assert_allclose(traj, ref[:, :6], rtol=1e-11, atol=1e-13)


# ---------------------------------------------------------------------------
# Linearized periods (Eqs. 4-5)
# ---------------------------------------------------------------------------


def rising_zero_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    idx = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])


@pytest.mark.parametrize(
    ("component", "state0", "period"),
    [
        ("pitch", [0.01, 0.0, 0.0, 0.0, 1000.0, 0.0], 2 * math.pi / (math.sqrt(3) * OMEGA)),
        ("roll", [0.0, 0.0, 0.01, 0.0, 1000.0, 0.0], math.pi / OMEGA),
    ],
)
def test_small_amplitude_periods(component: str, state0: list[float], period: float) -> None:
    n_periods = 5
    traj = trajectory(state0, (n_periods + 0.5) * period, sample=1.0)
    t = np.arange(len(traj)) * 1.0
    x = traj[:, 0 if component == "pitch" else 2]
    crossings = rising_zero_crossings(t, x)
    assert len(crossings) == n_periods
    measured = (crossings[-1] - crossings[0]) / (n_periods - 1)
    assert measured == pytest.approx(period, rel=1e-3)
    # and the helpers name the same frequencies
    expected_freq = linear_pitch_frequency(OMEGA) if component == "pitch" else linear_roll_frequency(OMEGA)
    assert 2 * math.pi / expected_freq == pytest.approx(period, rel=1e-12)


def test_pitch_and_roll_periods_are_not_swapped() -> None:
    """Pitch (3,724 s) is slower than roll (3,225 s) at 600 nmi, as the note says."""
    assert 2 * math.pi / linear_pitch_frequency(OMEGA) == pytest.approx(3724.0, abs=1.0)
    assert 2 * math.pi / linear_roll_frequency(OMEGA) == pytest.approx(3225.0, abs=1.0)


# ---------------------------------------------------------------------------
# Angular momentum across a fast length change (Eqs. 6-7 and the roll pump-down)
# ---------------------------------------------------------------------------


def fast_stroke(state0: list[float], accel: float, t_half: float, h: float = 0.1) -> np.ndarray:
    """Reel out with Lddot = +accel for t_half, then -accel for t_half: Ldot returns to 0, L grows accel t_half^2."""
    first = trajectory(state0, t_half, sample=h, offset=accel, substep=h)
    second = trajectory(first[-1], t_half, sample=h, offset=-accel, substep=h)
    return np.concatenate([first, second[1:]])


def test_pitch_momentum_conserved_across_fast_deployment() -> None:
    """At phi = 0 the pitch angular momentum L^2 (omega + theta_dot) survives a 20-s, 50-m stroke.

    Only the gravity-gradient torque -3 omega^2 L^2 sin(theta) cos(theta) changes it; over a stroke
    centred on theta = 0 that impulse is ~1e-5 of the momentum, while L^2 changes by 10%.
    """
    theta_dot0 = 0.1 * OMEGA
    t_half = 10.0
    h = 0.1
    state0 = [-theta_dot0 * t_half, theta_dot0, 0.0, 0.0, 1000.0, 0.0]
    traj = fast_stroke(state0, accel=0.5, t_half=t_half, h=h)
    s = TetherState.from_array(traj)
    assert s.length[-1] == pytest.approx(1050.0, abs=1e-6)
    assert s.length_dot[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(s.phi == 0.0)
    momentum = s.length**2 * (OMEGA + s.theta_dot)
    assert np.max(np.abs(momentum - momentum[0])) <= 1e-4 * momentum[0]
    assert (s.length[-1] / s.length[0]) ** 2 - 1 > 0.1  # ...although L^2 grew by 10%
    assert abs(s.theta_dot[-1] - theta_dot0) > 0.5 * theta_dot0  # ...and the pitch rate fell by more than half
    # The small change left is the torque impulse (angular momentum theorem).
    torque = -3 * OMEGA**2 * s.length**2 * np.sin(s.theta) * np.cos(s.theta)
    impulse = cumulative_simpson(torque, h)
    np.testing.assert_allclose(momentum[::2] - momentum[0], impulse, rtol=0, atol=1e-9 * momentum[0])


def test_eq7_deployment_nulls_the_pitch_rate() -> None:
    """2 omega dL = L theta_dot: a 5% stroke at a 10%-of-omega pitch rate leaves a second-order residue."""
    theta_dot0 = 0.1 * OMEGA
    length0 = 1000.0
    dL = length0 * theta_dot0 / (2 * OMEGA)  # Eq. (7): 50 m
    t_half = 10.0
    traj = fast_stroke([-theta_dot0 * t_half, theta_dot0, 0.0, 0.0, length0, 0.0], dL / t_half**2, t_half)
    residual = traj[-1, 1]
    # Momentum conservation, Eq. (6) taken exactly, predicts
    # theta_dot = (L0/L1)^2 (omega + theta_dot0) - omega ~ -(eps^2/4) omega with eps = theta_dot0/omega;
    # the torque impulse during the 20-s stroke shifts it by ~1%.
    predicted = (length0 / (length0 + dL)) ** 2 * (OMEGA + theta_dot0) - OMEGA
    assert predicted == pytest.approx(-0.25 * (theta_dot0 / OMEGA) ** 2 * OMEGA, rel=0.1)
    assert residual == pytest.approx(predicted, rel=0.02)
    assert abs(residual) < 0.05 * theta_dot0


def test_roll_momentum_conserved_across_fast_deployment() -> None:
    """At theta = 0 a fast 10% lengthening through phi = 0 cuts the roll rate by ~20%, keeping L^2 phi_dot."""
    phi_dot0 = 0.2 * 2 * OMEGA  # roll amplitude 0.2 rad
    t_half = 10.0
    h = 0.1
    state0 = [0.0, 0.0, -phi_dot0 * t_half, phi_dot0, 1000.0, 0.0]
    traj = fast_stroke(state0, accel=1.0, t_half=t_half, h=h)
    s = TetherState.from_array(traj)
    assert s.length[-1] == pytest.approx(1100.0, abs=1e-6)
    momentum = s.length**2 * s.phi_dot
    # the restoring torque over the stroke centred on phi = 0 is ~2e-4 of the momentum
    assert np.max(np.abs(momentum - momentum[0])) <= 1e-3 * abs(momentum[0])
    assert s.phi_dot[-1] / phi_dot0 == pytest.approx(1 / 1.1**2, rel=1e-3)  # "10% longer, ~20% slower"
    torque = (
        -(s.length**2)
        * ((OMEGA + s.theta_dot) ** 2 + 3 * OMEGA**2 * np.cos(s.theta) ** 2)
        * np.sin(s.phi)
        * np.cos(s.phi)
    )
    impulse = cumulative_simpson(torque, h)
    np.testing.assert_allclose(momentum[::2] - momentum[0], impulse, rtol=0, atol=1e-9 * abs(momentum[0]))


def yoyo_cycle(first_stroke: float) -> float:
    """Roll amplitude ratio after one stroke at phi = 0 and the opposite stroke at the next roll extreme."""
    amplitude = 0.2
    length0 = 1000.0 - 25.0 * np.sign(first_stroke)
    state = [0.0, 0.0, 0.0, 2 * OMEGA * amplitude, length0, 0.0]
    out = fast_stroke(state, accel=first_stroke, t_half=10.0)  # +-50 m through the vertical
    # coast to the roll extreme (phi_dot changes sign), as the note's law does, and centre the
    # opposite stroke on it
    coast = trajectory(out[-1], 0.4 * math.pi / OMEGA, sample=1.0)
    extreme = int(np.flatnonzero(coast[:, 3] <= 0)[0])
    back = fast_stroke(list(coast[extreme - 10]), accel=-first_stroke, t_half=10.0)
    assert back[-1, 4] == pytest.approx(length0, abs=1e-6)
    # the roll metric of Eq. (12a) before and after (the second stroke ends near the extreme)
    e0 = state[3] ** 2 + 4 * OMEGA**2 * state[2] ** 2
    e1 = back[-1, 3] ** 2 + 4 * OMEGA**2 * back[-1, 2] ** 2
    return float(math.sqrt(e1 / e0))


def test_yoyo_pumps_roll_down_and_reverse_pumps_it_up() -> None:
    """Lengthening at the vertical and shortening at the extreme removes roll energy (the swing in reverse).

    The ideal ratio is (L_short / L_long)^2 = 0.95; the pitch rate that every stroke induces
    (the ice-skater effect) lowers the roll stiffness in between, so the measured ratio is a little
    closer to 1.  Doing it the other way round pumps the roll up.
    """
    ideal = (975.0 / 1025.0) ** 2
    down = yoyo_cycle(+0.5)
    up = yoyo_cycle(-0.5)
    assert ideal - 0.01 < down < 0.5 * (1 + ideal)
    assert 1 / (0.5 * (1 + ideal)) < up < 1 / ideal + 0.01


# ---------------------------------------------------------------------------
# Tension: Eq. (3) against Newton's law in the orbiting frame
# ---------------------------------------------------------------------------


def tether_direction(theta: np.ndarray, phi: np.ndarray, pitch_sign: float = 1.0) -> np.ndarray:
    """Unit vector (radial, along-track, normal): pitch about the orbit normal, then roll out of the plane.

    ``pitch_sign=+1`` measures theta in the sense of the orbital rate (r towards v).
    """
    return np.stack(
        [np.cos(theta) * np.cos(phi), pitch_sign * np.sin(theta) * np.cos(phi), np.sin(phi)],
        axis=-1,
    )


def five_point_derivatives(r: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives at the interior samples (4th-order central differences)."""
    d1 = (-r[4:] + 8 * r[3:-1] - 8 * r[1:-3] + r[:-4]) / (12 * h)
    d2 = (-r[4:] + 16 * r[3:-1] - 30 * r[2:-2] + 16 * r[1:-3] - r[:-4]) / (12 * h * h)
    return d1, d2


def newton_specific_force(traj: np.ndarray, h: float, pitch_sign: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Force per unit mass that the tether must apply, from the simulated motion, and the tether direction.

    The attachment point is in free fall on its circular orbit, so relative to it the end mass obeys
    the Hill / Clohessy-Wiltshire equations  a_rel + 2 w x v_rel - w^2 (3x, 0, -z) = f,  with f the
    non-gravitational force per unit mass (here only the tether's).
    """
    s = TetherState.from_array(traj)
    u = tether_direction(s.theta, s.phi, pitch_sign)
    r = s.length[:, None] * u
    v, a = five_point_derivatives(r, h)
    rc = r[2:-2]
    coriolis = 2 * OMEGA * np.stack([-v[:, 1], v[:, 0], np.zeros(len(v))], axis=-1)  # 2 w z_hat x v
    gravity_gradient_and_centrifugal = OMEGA**2 * np.stack([3 * rc[:, 0], np.zeros(len(rc)), -rc[:, 2]], axis=-1)
    return a + coriolis - gravity_gradient_and_centrifugal, u[2:-2]


TENSION_CASES = {
    "free libration": ([0.3, 0.5 * OMEGA, -0.25, 0.6 * OMEGA, 1000.0, 0.0], 0.0, 0.0),
    "deploying at 2/3 of c omega^2 L": (
        [0.2, -0.4 * OMEGA, 0.15, 0.3 * OMEGA, 1000.0, 0.3],
        (2 / 3) * TetherParams().deploy_accel_gain,
        0.0,
    ),
    "braking": ([-0.2, 0.8 * OMEGA, 0.3, -0.2 * OMEGA, 1200.0, 0.8], 0.0, -0.004),
    "large pitch rate against the orbit": ([0.5, -1.2 * OMEGA, 0.1, 0.0, 900.0, 0.0], 0.0, 0.0),
}


@pytest.mark.parametrize("case", sorted(TENSION_CASES))
def test_tension_matches_newton_in_orbiting_frame(case: str) -> None:
    state0, gain, offset = TENSION_CASES[case]
    h = 1.0
    traj = trajectory(state0, 600.0, sample=h, gain=gain, offset=offset, substep=h)
    force, u = newton_specific_force(traj, h)
    s = TetherState.from_array(traj[2:-2])
    eq3 = tension_per_mass(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, gain * s.length + offset, OMEGA)
    tension_newton = -np.einsum("ij,ij->i", force, u)  # the tether pulls the mass towards the attachment
    scale = 3 * OMEGA**2 * 1000.0
    np.testing.assert_allclose(eq3, tension_newton, rtol=0, atol=1e-7 * scale)
    # A massless rigid tether can only pull along itself: no force across it.  This checks Eqs. (1)-(2).
    across = force + tension_newton[:, None] * u
    assert np.max(np.linalg.norm(across, axis=1)) <= 1e-7 * scale
    # The tension varies along the case (it is not a constant that happens to match).
    assert np.ptp(eq3) > 1e-3 * scale


def test_tension_check_is_sensitive_to_the_pitch_convention() -> None:
    """Measuring theta against the orbital rate breaks Newton's law: the check sees frame conventions."""
    state0 = TENSION_CASES["free libration"][0]
    traj = trajectory(state0, 300.0, sample=1.0)
    force, u = newton_specific_force(traj, 1.0, pitch_sign=-1.0)
    tension = -np.einsum("ij,ij->i", force, u)
    across = force + tension[:, None] * u
    assert np.max(np.linalg.norm(across, axis=1)) > 1e-2 * 3 * OMEGA**2 * 1000.0


def test_tension_at_rest_and_slack_threshold() -> None:
    """On the local vertical T/m = 3 omega^2 L - Lddot, so the tether slackens exactly at Lddot = 3 omega^2 L."""
    length = np.array([600.0, 1000.0, 1400.0])
    at_rest = tension_per_mass(0.0, 0.0, 0.0, 0.0, length, 0.0, OMEGA)
    np.testing.assert_allclose(at_rest, 3 * OMEGA**2 * length, rtol=1e-14)
    at_limit = tension_per_mass(0.0, 0.0, 0.0, 0.0, length, 3 * OMEGA**2 * length, OMEGA)
    np.testing.assert_allclose(at_limit, 0.0, atol=1e-18)
    # The note's c = 2.25 keeps T > 0 at rest for pitch and roll of about 20 deg together: the exact
    # limit of cos^2(a) (1 + 3 cos^2(a)) - 1 > c is a = 19.6 deg (pitch alone 30 deg, roll alone 25.7 deg).
    c = TetherParams().deploy_accel_coeff
    deploy = c * OMEGA**2 * 1000.0
    assert tension_per_mass(math.radians(19.5), 0.0, math.radians(19.5), 0.0, 1000.0, deploy, OMEGA) > 0
    assert tension_per_mass(math.radians(19.7), 0.0, math.radians(19.7), 0.0, 1000.0, deploy, OMEGA) < 0
    assert tension_per_mass(math.radians(29.9), 0.0, 0.0, 0.0, 1000.0, deploy, OMEGA) > 0
    assert tension_per_mass(math.radians(30.1), 0.0, 0.0, 0.0, 1000.0, deploy, OMEGA) < 0


def test_integrator_stops_at_slack() -> None:
    """integrate() reports the tension event when Lddot exceeds the slack threshold."""
    state = np.array([[0.0, 0.0, 0.0, 0.0, 1000.0, 0.0]])
    res = integrate(state, 3.1 * OMEGA**2, 0.0, OMEGA, 10.0)
    assert res.event[0] == 1 and res.min_tension[0] < 0
    state = np.array([[0.0, 0.0, 0.0, 0.0, 1000.0, 0.0]])
    res = integrate(state, 2.9 * OMEGA**2, 0.0, OMEGA, 10.0)
    assert res.event[0] == 0 and res.min_tension[0] > 0


# ---------------------------------------------------------------------------
# Linearization and orbit rate
# ---------------------------------------------------------------------------


def test_linearized_accelerations_agree_to_second_order() -> None:
    rng = np.random.default_rng(7)
    direction = rng.normal(size=(50, 6))
    errors = []
    for eps in (1e-2, 5e-3, 2.5e-3):
        th = eps * direction[:, 0]
        thd = eps * OMEGA * direction[:, 1]
        ph = eps * direction[:, 2]
        phd = eps * OMEGA * direction[:, 3]
        ln = 1000.0 * (1 + 0.1 * direction[:, 4])
        lnd = eps * 1000.0 * OMEGA * direction[:, 5]
        full = np.array(libration_accelerations(th, thd, ph, phd, ln, lnd, OMEGA))
        lin = np.array(linearized_accelerations(th, thd, ph, phd, ln, lnd, OMEGA))
        # the first-order part is of size eps * omega^2: the difference is smaller by a factor ~eps
        assert np.max(np.abs(full - lin)) < 10 * eps**2 * OMEGA**2
        errors.append(np.max(np.abs(full - lin), axis=1))
    errors_arr = np.array(errors)
    ratio = errors_arr[:-1] / errors_arr[1:]
    np.testing.assert_allclose(ratio, 4.0, rtol=0.05)  # halving the amplitude quarters the error


def test_orbit_rate_at_600_nmi_matches_kepler() -> None:
    a = EARTH_RADIUS + NOTE_ALTITUDE
    kepler_period = 2 * math.pi * math.sqrt(a**3 / EARTH_MU)
    assert math.isclose(NOTE_ALTITUDE, 1_111_200.0)
    assert 2 * math.pi / orbit_rate(NOTE_ALTITUDE) == pytest.approx(kepler_period, rel=1e-12)
    assert TetherParams().orbit_period == pytest.approx(kepler_period, rel=1e-12)
    assert kepler_period == pytest.approx(6450.0, abs=5.0)  # the note says "about 6400 s"


def test_orbit_rate_rejects_bad_orbits() -> None:
    with pytest.raises(ValueError, match="positive"):
        orbit_rate(-7e6)
    with pytest.raises(ValueError, match="positive"):
        orbit_rate(1e6, earth_mu=0.0)


def test_simulate_samples_the_kernel() -> None:
    """simulate() returns n + 1 samples that match integrate() at the same substep."""
    out = simulate(LIBRATION, OMEGA, 50.0, step=1.0)
    assert out.shape == (51, 6)
    np.testing.assert_array_equal(out, trajectory(LIBRATION, 50.0, sample=1.0))


def test_integrate_rejects_bad_state_arrays() -> None:
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        integrate(np.zeros(6), 0.0, 0.0, OMEGA, 1.0)
    with pytest.raises(ValueError, match="float64"):
        integrate(np.zeros((2, 6), dtype=np.float32), 0.0, 0.0, OMEGA, 1.0)
    with pytest.raises(ValueError, match="> 0"):
        integrate(np.zeros((2, 6)), 0.0, 0.0, OMEGA, 0.0)


def test_batch_members_are_independent() -> None:
    """Each row of a batch integrates exactly as it would alone (the inactive row is untouched)."""
    rng = np.random.default_rng(3)
    batch = np.column_stack(
        [rng.uniform(-0.2, 0.2, 5), rng.uniform(-1, 1, 5) * OMEGA, rng.uniform(-0.2, 0.2, 5),
         rng.uniform(-1, 1, 5) * OMEGA, rng.uniform(900, 1100, 5), rng.uniform(-0.5, 0.5, 5)]
    )  # fmt: skip
    gains = rng.uniform(0, 2, 5) * OMEGA**2
    offsets = rng.uniform(-0.01, 0.0, 5)
    active = np.array([True, True, False, True, True])
    original = batch.copy()
    integrate(batch, gains, offsets, OMEGA, 30.0, active=active)
    for i in range(5):
        single = original[i : i + 1].copy()
        if active[i]:
            integrate(single, gains[i], offsets[i], OMEGA, 30.0)
        np.testing.assert_array_equal(batch[i], single[0])
