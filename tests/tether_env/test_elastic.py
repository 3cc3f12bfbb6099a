"""The elastic tether model, checked against its mechanics.

Trajectories here come from the eight-component RK4 integrator at short substeps
(20 ms on an axial mode of 5 s: w h = 0.025), whose truncation errors are far
below every tolerance stated; the split integrator's accuracy is checked
against it in test_elastic_integrator.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson

from tether_env.params import TetherParams
from tether_env.physics.elastic import (
    ElasticTetherState,
    axial_period,
    axial_rate,
    elastic_derivatives,
    elastic_energy,
    elastic_state_from_rigid,
    energy_flows,
    equilibrium_reel,
    line_axial_stiffness,
    stretch_of_state,
    tension_of_state,
)
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_elastic, simulate_elastic
from tether_env.physics.rigid import linear_mode_state, reeling_energy, tension_per_mass
from tether_env.physics.rigid_integrator import integrate

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
DT = 0.02


def librating(length: float = 1000.0) -> np.ndarray:
    """A 0.2 rad roll and 0.1 rad pitch libration, tether at rest (rigid-model state)."""
    return linear_mode_state(0.2, 0.7, 0.1, 2.0, length, OMEGA)


def rk4(elastic: TetherParams, dt: float = DT):
    return elastic_integrator_params(elastic, duration=dt, max_substep=dt)


def trajectory(elastic: TetherParams, start: np.ndarray, pieces: list[tuple[float, float, int]]) -> list[np.ndarray]:
    """RK4 trajectories (sampled every DT) of consecutive reel laws (gain, offset, samples); none may end early."""
    out = []
    state = start
    for gain, offset, n in pieces:
        states, _ = simulate_elastic(state, rk4(elastic), n, gain, offset)
        assert not np.isnan(states).any(), "the tether went slack or hit a stop"
        out.append(states)
        state = states[-1]
    return out


# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------


def test_default_stiffness_is_the_one_mm_hmpe_line_on_50_kg() -> None:
    line = line_axial_stiffness(young_modulus=100e9, diameter=1e-3, end_mass=50.0)
    default = TetherParams()
    # k = E pi (d/2)^2 / m = 1e11 * 7.854e-7 / 50 = 1,570.8 m/s^2; the default 1,570 rounds it.
    assert line == pytest.approx(1570.8, rel=1e-4)
    assert default.axial_stiffness == pytest.approx(line, rel=1e-3)
    # "axial period about 5 s at 1 km": 2 pi / sqrt(1.57 / s^2) = 5.01 s (5.02 s damped).
    period = axial_period(default.axial_stiffness, default.axial_damping_ratio, 1000.0)
    assert period == pytest.approx(2 * math.pi / math.sqrt(1.57 * (1 - 0.05**2)), rel=1e-9)
    assert 4.9 < period < 5.1
    with pytest.raises(ValueError):
        line_axial_stiffness(100e9, 0.0, 50.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"axial_stiffness": 0.0},
        {"axial_stiffness": -1.0},
        {"axial_stiffness": math.nan},
        {"axial_stiffness": True},
        {"axial_damping_ratio": -0.01},
        {"axial_damping_ratio": 1.0},
        {"axial_damping_ratio": math.inf},
    ],
)
def test_bad_parameters_raise(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        TetherParams(**kwargs)


# ---------------------------------------------------------------------------
# The tether pulls, never pushes; the equilibrium start
# ---------------------------------------------------------------------------


def test_tension_is_the_spring_damper_force_and_never_negative() -> None:
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=0.05)
    k_over_l = 1570.0 / 1000.0
    state = np.array(
        [[0, 0, 0, 0, 1000.002, 0.0, 1000.0, 0.0],  # stretched 2 mm, at rest
         [0, 0, 0, 0, 1000.002, -0.03, 1000.0, 0.0],  # stretched, closing fast: the damper would push
         [0, 0, 0, 0, 999.999, 0.0, 1000.0, 0.0]]  # shorter than the unstretched tether
    )  # fmt: skip
    tension = tension_of_state(state, elastic.axial_stiffness, elastic.axial_damping_ratio)
    assert tension[0] == pytest.approx(k_over_l * 0.002, rel=1e-9)
    damper = 2 * 0.05 * math.sqrt(k_over_l) * -0.03
    assert k_over_l * 0.002 + damper < 0 and tension[1] == 0.0
    assert tension[2] == 0.0


def test_equilibrium_start_carries_the_eq3_tension_at_rest() -> None:
    elastic = TetherParams()
    rigid = librating(950.0)
    state = elastic_state_from_rigid(rigid, OMEGA, elastic.axial_stiffness)
    s = ElasticTetherState.from_array(state)
    eq3 = tension_per_mass(*rigid[:5], 0.0, OMEGA)  # Eq. (3) with Lddot = 0
    # To round-off: the stretch x = L - l (1.5 mm) carries the rounding of L (1e-13 m), 1e-10 of it.
    tension = tension_of_state(state, elastic.axial_stiffness, elastic.axial_damping_ratio)
    assert tension == pytest.approx(eq3, rel=1e-9)
    assert s.reel_rate == s.length_dot
    assert stretch_of_state(state) == pytest.approx(eq3 * s.reel_length / elastic.axial_stiffness, rel=1e-9)
    # Static: no acceleration along the tether, to the (k/l) * 1e-13 m = 2e-13 m/s^2 of that rounding
    # (against the 2.7e-3 m/s^2 of tension).
    assert abs(elastic_derivatives(state, 0.0, OMEGA, elastic.axial_stiffness, 0.05)[5]) < 1e-12


def test_equilibrium_start_does_not_ring() -> None:
    """From the equilibrium start with a fixed reel, the stretch follows its quasi-static value.

    The start is static (xdot = 0) while the quasi-static stretch x_qs = l F / (k/l - F) drifts
    as the libration changes F (by tens of percent at the pitch frequency).  That mismatch rings
    with amplitude |x_qs'| / w, and the damper makes the stretch lag by 2 zeta |x_qs'| / w: the
    deviation stays below (1 + 2 zeta) max|x_qs'| / w, and we allow twice that.  A start 0.5 mm
    off equilibrium rings by 0.5 mm (a third of the stretch), which the same check rejects.
    """
    elastic = TetherParams()
    start = elastic_state_from_rigid(librating(), OMEGA, elastic.axial_stiffness)
    rate = float(axial_rate(elastic.axial_stiffness, 1000.0))

    def deviation_and_bound(state0: np.ndarray) -> tuple[float, float]:
        (states,) = trajectory(elastic, state0, [(0.0, 0.0, 5000)])  # 100 s
        s = ElasticTetherState.from_array(states)
        # Quasi-static stretch: (k/l) x = (l + x) F with F the bracket of Eq. (3).
        bracket = tension_per_mass(s.theta, s.theta_dot, s.phi, s.phi_dot, 1.0, 0.0, OMEGA)
        quasi_static = s.reel_length * bracket / (elastic.axial_stiffness / s.reel_length - bracket)
        drift = np.max(np.abs(np.gradient(quasi_static, DT)))
        return float(np.max(np.abs(stretch_of_state(states) - quasi_static))), 2 * (1 + 0.1) * drift / rate

    static_stretch = float(stretch_of_state(start))
    deviation, bound = deviation_and_bound(start)
    assert deviation < bound < 2e-3 * static_stretch
    off = start.copy()
    off[6] += 0.5e-3
    assert deviation_and_bound(off)[0] > 0.3 * static_stretch
    # With no libration the equilibrium is an exact fixed point.
    still = elastic_state_from_rigid(np.array([0, 0, 0, 0, 1000.0, 0]), OMEGA, elastic.axial_stiffness)
    (states,) = trajectory(elastic, still, [(0.0, 0.0, 500)])
    assert np.ptp(stretch_of_state(states)) < 1e-15


def test_no_taut_equilibrium_raises() -> None:
    # Inertial pitch rate zero (theta_dot = -omega) at 55 deg pitch: Eq. (3)'s bracket is
    # omega^2 (3 cos^2(55 deg) - 1) < 0, so the rigid tether is slack too.
    with pytest.raises(ValueError, match="no taut equilibrium"):
        equilibrium_reel(math.radians(55), -OMEGA, 0.0, 0.0, 1000.0, 0.0, OMEGA, 1570.0)


# ---------------------------------------------------------------------------
# Energy
# ---------------------------------------------------------------------------


def ringing_start(elastic: TetherParams) -> np.ndarray:
    """The librating state with the reel 1 mm short of equilibrium: 1 mm of axial ringing, still taut."""
    state = elastic_state_from_rigid(librating(), OMEGA, elastic.axial_stiffness)
    state[6] -= 1e-3
    return state


def test_fixed_reel_undamped_conserves_jacobi_plus_spring_energy() -> None:
    """J + Ldot^2 / 2 + (k/l)(L - l)^2 / 2 is constant with a fixed reel and zeta = 0.

    Tolerance 1e-11 m^2/s^2: RK4 at w h = 0.025 loses (w h)^6 / 72 = 3e-12 of the axial energy
    (2e-6 m^2/s^2) per step, 1e-11 of it over 15,000 steps; the end mass's own energy J' swings
    by 5e-6 m^2/s^2 as the spring stores and returns it, so J' alone fails the check.
    """
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=0.0)
    (states,) = trajectory(elastic, ringing_start(elastic), [(0.0, 0.0, 15000)])  # 300 s, 60 axial periods
    energy = elastic_energy(states, OMEGA, elastic.axial_stiffness)
    assert np.max(np.abs(energy - energy[0])) < 1e-11
    end_mass_only = reeling_energy(*(states[:, i] for i in range(6)), OMEGA)
    assert np.ptp(end_mass_only) > 1e-6


def test_damper_removes_energy_at_its_power() -> None:
    """E(t) - E(0) = -integral of 2 zeta sqrt(k/l) xdot^2 (fixed reel).

    The damper's power oscillates at twice the axial rate; Simpson's rule on 20-ms samples
    errs by (2 w h)^4 / 180 ~ 3e-8 of it, so the balance must hold to 1e-6 of the energy
    dissipated; a damper coefficient off by any factor misses by its whole size.
    """
    zeta = 0.05
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=zeta)
    (states,) = trajectory(elastic, ringing_start(elastic), [(0.0, 0.0, 15000)])
    energy = elastic_energy(states, OMEGA, elastic.axial_stiffness)
    flows = energy_flows(states, elastic.axial_stiffness, zeta)
    stretch_rate = states[:, 5] - states[:, 7]
    assert np.allclose(flows.damper, 2 * zeta * np.sqrt(1570.0 / states[:, 6]) * stretch_rate**2, rtol=1e-9)
    dissipated = simpson(flows.damper, dx=DT)
    # 300 s is 19 decay times 1 / (zeta w): nearly all of the ringing's 7.9e-7 m^2/s^2 is gone.
    assert dissipated > 0.9 * (energy[0] - energy[-1]) > 0
    assert abs(energy[-1] - energy[0] + dissipated) < 1e-6 * dissipated


def test_moving_reel_energy_balance() -> None:
    """E + integral (T l_dot + 1/2 (k/l^2) x^2 l_dot + damper power) dt is constant (module docstring).

    A deployment at half the c omega^2 l limit, a gentle brake and a coast (60 s each) move the
    reel 1.9 m and pass 1.1e-2 m^2/s^2 through it.  Required to 1e-8 of that exchange (RK4 and
    Simpson errors at w h = 0.025 are below 1e-9 of it); the softening term alone is 1e-6 of it,
    so dropping it fails.
    """
    zeta = 0.05
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=zeta)
    start = elastic_state_from_rigid(librating(), OMEGA, elastic.axial_stiffness)
    pieces = trajectory(
        elastic, start, [(0.5 * PARAMS.deploy_accel_gain, 0.0, 3000), (0.0, -1e-3, 3000), (0.0, 0.0, 3000)]
    )
    change = elastic_energy(pieces[-1][-1], OMEGA, 1570.0) - elastic_energy(pieces[0][0], OMEGA, 1570.0)
    flows = [energy_flows(states, 1570.0, zeta) for states in pieces]
    total = sum(simpson(f.reel + f.softening + f.damper, dx=DT) for f in flows)
    exchanged = sum(simpson(np.abs(f.reel), dx=DT) for f in flows)
    softening = sum(simpson(f.softening, dx=DT) for f in flows)
    assert exchanged > 1e-2
    assert abs(change + total) < 1e-8 * exchanged
    assert abs(change + total - softening) > 1e-7 * exchanged


# ---------------------------------------------------------------------------
# The rigid limit
# ---------------------------------------------------------------------------


def rigid_limit_error(stiffness: float) -> np.ndarray:
    """Largest |difference| in theta, phi and L between the elastic and rigid models over 900 s.

    Same initial libration (the elastic one in its equilibrium), the reel driven by the rigid
    model's length command: a deployment at half the c omega^2 limit, a brake, a coast (300 s each).
    """
    commands = [(0.5 * PARAMS.deploy_accel_gain, 0.0), (0.0, -1e-3), (0.0, 0.0)]
    rigid = librating().reshape(1, 6).copy()
    elastic = TetherParams(axial_stiffness=stiffness, axial_damping_ratio=0.05)
    dt = DT * math.sqrt(1570.0 / stiffness)  # the same w h = 0.025 at every stiffness
    p = elastic_integrator_params(elastic, duration=10.0, max_substep=dt)
    state = elastic_state_from_rigid(rigid, OMEGA, stiffness)
    reel_accel = np.zeros(1)
    worst = np.zeros(3)
    for gain, offset in commands:
        for _ in range(30):
            integrate(rigid, gain, offset, OMEGA, 10.0, 0.05)
            result = integrate_elastic(state, gain, offset, p, reel_accel, method="rk4")
            assert result.event[0] == 0
            worst = np.maximum(worst, np.abs(state[0, [0, 2, 4]] - rigid[0, [0, 2, 4]]))
    return worst


def test_converges_to_the_rigid_model_as_one_over_stiffness() -> None:
    """The stretch (T l / k) and the ringing a reel step leaves (da l / k) both scale as 1/k, so
    every difference from the rigid model should fall 4-fold for each 4-fold stiffer tether."""
    errors = [rigid_limit_error(1570.0 * f) for f in (1, 4, 16)]
    ratios = np.array([errors[0] / errors[1], errors[1] / errors[2]])
    assert np.all((ratios > 3.6) & (ratios < 4.4)), ratios
    # At the default stiffness the models differ by under a millimetre and a microradian.
    assert errors[0][2] < 1e-3 and np.all(errors[0][:2] < 1e-6)
