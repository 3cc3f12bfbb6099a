"""The libration state estimators of tether_env.sensing.kalman.

Expectations come from the mechanics and from estimation theory, not from the code:
the transition matrix is the derivative of the simulator's flow; a Kalman filter whose
model is the simulator's must be consistent (its normalized estimation error squared,
NEES, follows a chi-square law with as many degrees of freedom as it has states); and
a sinusoid of known frequency read n times with white noise sigma is known, per
quadrature component, to sigma sqrt(2 / n).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from statistics import NormalDist

import numpy as np
import pytest

from tether_env.envs.libration import TetherLibrationEnv
from tether_env.params import TetherParams
from tether_env.physics.rigid import linear_mode_state
from tether_env.physics.rigid_integrator import integrate
from tether_env.sensing.difference import DifferenceEstimator
from tether_env.sensing.kalman import (
    LibrationFilter,
    length_accel_law,
    state_observation,
    transition_matrix,
)
from tether_env.sensing.sensors import Sensor, SensorParams

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
DT = PARAMS.control_interval
ORBIT_STEPS = round(PARAMS.orbit_period / DT)
PITCH_RATE = math.sqrt(3.0) * OMEGA
ROLL_RATE = 2.0 * OMEGA
Command = Callable[[int, np.ndarray], np.ndarray]


def chi2_band(dof: int, tail: float) -> tuple[float, float]:
    """Two-sided chi-square quantiles (Wilson-Hilferty; 0.1 % accurate for dof >= 100)."""
    z = NormalDist().inv_cdf(1 - tail / 2)
    c = 2.0 / (9.0 * dof)
    return dof * (1 - c - z * math.sqrt(c)) ** 3, dof * (1 - c + z * math.sqrt(c)) ** 3


def initial_states(n: int, seed: int, roll: float = 0.2, pitch: float = 0.1, length: float = 50.0) -> np.ndarray:
    """Linear-mode librations with amplitudes up to ``roll``, ``pitch``, random phases."""
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(
        linear_mode_state(
            rng.uniform(0, roll, n), rng.uniform(0, 2 * math.pi, n),
            rng.uniform(0, pitch, n), rng.uniform(0, 2 * math.pi, n),
            rng.uniform(1000 - length, 1000 + length, n), OMEGA,
        )
    )  # fmt: skip


def reeling(k: int, state: np.ndarray) -> np.ndarray:
    """A yo-yo-like length profile (the harness may look at the truth; the filter does not):
    every 320 steps (about a roll period) deploy at the +1 limit for 200 s and brake to rest,
    then half a cycle later retract at 0.043 m/s^2 for 10 s and slow down at the +1 limit
    for 200 s; in between, null the reel rate in one step."""
    n = state.shape[0]
    phase = k % 320
    if phase < 20 or 160 < phase <= 180:
        return np.ones(n)
    if phase == 160:
        return np.full(n, -0.43)
    rate, length = state[:, 5], state[:, 4]
    null_outward = np.clip(-rate / (PARAMS.brake_accel_limit * DT), -1, 0)
    null_inward = np.clip(-rate / (PARAMS.deploy_accel_gain * length * DT), 0, 1)
    return np.where(rate > 0, null_outward, null_inward)


def run(
    sensor: SensorParams,
    truth: np.ndarray,
    steps: int,
    seed: int,
    command: Command | None = None,
    model: str = "extended",
    record: Callable[[int, np.ndarray, LibrationFilter, Sensor], None] | None = None,
) -> LibrationFilter:
    """Simulate ``truth`` (updated in place) for ``steps`` control steps with the env's
    integrator, read it with ``sensor`` (sub-env i seeded seed + i) and filter it,
    starting from the t = 0 reading alone; ``record(k, truth, filter, sensor)`` after each."""
    n = truth.shape[0]
    everyone = np.ones(n, dtype=np.bool_)
    sens = Sensor(sensor, n)
    for i in range(n):
        sens.seed(i, seed + i)
    sens.start_episodes(everyone)
    filt = LibrationFilter(PARAMS, sensor, n, model=model)
    filt.reset(sens.sample(truth, everyone))
    for k in range(1, steps + 1):
        action = command(k, truth) if command is not None else np.zeros(n)
        gain, offset = length_accel_law(action, PARAMS)
        integrate(truth, gain, offset, OMEGA, DT, PARAMS.physics_substep, stop_on_slack=False)
        filt.update(sens.sample(truth, everyone), gain, offset)
        if record is not None:
            record(k, truth, filt, sens)
    return filt


def errors(truth: np.ndarray, filt: LibrationFilter, sens: Sensor) -> np.ndarray:
    """Estimate minus truth, (N, 8): the physical state and the two angle biases."""
    return np.concatenate([filt.mean[:, :6] - truth, filt.mean[:, 6:] - sens.bias], axis=1)


def nees(err: np.ndarray, cov: np.ndarray) -> np.ndarray:
    return np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err)


# -- the model ----------------------------------------------------------------------------------


def flow(state: np.ndarray, gain: float, offset: float) -> np.ndarray:
    x = np.array(state, dtype=np.float64).reshape(1, 6)
    integrate(x, gain, offset, OMEGA, DT, PARAMS.physics_substep, stop_on_slack=False)
    return x[0]


def flow_jacobian(state: np.ndarray, gain: float, offset: float, scale: np.ndarray) -> np.ndarray:
    jac = np.empty((6, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = 1e-6 * scale[k]
        jac[:, k] = (flow(state + d, gain, offset) - flow(state - d, gain, offset)) / (2 * d[k])
    return jac


#: Natural units of the state components: 0.1 rad librations, 100 m strokes at 0.1 m/s.
SCALE = np.array([0.1, 0.1 * OMEGA, 0.1, 0.1 * OMEGA, 100.0, 0.1])
LARGE = [  # (state, command): coasting, deploying at +1, braking at -1, at 0.15-0.18 rad
    ([0.08, -1e-4, 0.15, 2e-4, 1020.0, 0.0], 0.0),
    ([0.05, 1e-4, -0.18, -1.5e-4, 980.0, 0.4], 1.0),
    ([0.05, 1e-4, -0.18, -1.5e-4, 1050.0, 0.7], -1.0),
]


@pytest.mark.parametrize(("state", "action"), LARGE)
def test_transition_matrix_is_the_derivative_of_the_simulated_flow(state: list[float], action: float) -> None:
    """exp(A dt) with A at mid-step differs from the flow's derivative by the change of A
    over the step (Magnus, O((omega dt)^3) ~ 1e-5 in natural units, more while braking);
    a wrong sign or factor in any entry of A shows at omega dt ~ 0.02."""
    gain, offset = (v[0] for v in length_accel_law([action], PARAMS))
    x0 = np.array(state)
    mid = 0.5 * (x0 + flow(x0, gain, offset))
    exact = flow_jacobian(x0, gain, offset, SCALE)
    scaled = lambda m: m * SCALE[None, :] / SCALE[:, None]  # noqa: E731
    assert np.abs(scaled(transition_matrix(mid, gain, PARAMS) - exact)).max() < 1e-4
    # the linearized Eqs. (4)-(5) miss the coupling of 0.15-rad librations by far more
    assert np.abs(scaled(transition_matrix(mid, gain, PARAMS, model="linear") - exact)).max() > 1e-3


def test_linear_transition_matrix_holds_for_small_librations() -> None:
    """Eqs. (4)-(5) drop terms first order in the libration (e.g. d(theta_ddot)/d(phi_dot) =
    2 (omega + theta_dot) tan(phi)): each missing Jacobian entry is at most 2 omega a in natural
    units, a the largest of the angles and rates / omega, so the transition matrices differ by
    about 2 omega dt a; a wrong gravity-gradient term (3 or 4 omega^2) would show at (omega dt)^2 / a."""
    x0 = np.array([0.004, 5e-6, -0.005, -8e-6, 1000.0, 0.0])
    exact = flow_jacobian(x0, 0.0, 0.0, SCALE)
    mid = 0.5 * (x0 + flow(x0, 0.0, 0.0))
    scaled = (transition_matrix(mid, 0.0, PARAMS, model="linear") - exact) * SCALE[None, :] / SCALE[:, None]
    a = max(abs(x0[0]), abs(x0[2]), abs(x0[1]) / OMEGA, abs(x0[3]) / OMEGA)
    assert np.abs(scaled).max() < 2 * OMEGA * DT * a + 1e-5


def test_length_law_is_the_one_the_env_applies() -> None:
    env = TetherLibrationEnv()
    env.reset(seed=3)
    for action in (0.7, -0.2, 1.5, -3.0, 0.0, 0.3):
        length = env.state.length
        gain, offset = length_accel_law([action], PARAMS)
        *_, info = env.step(np.array([action], dtype=np.float32))
        assert info["length_accel"] == pytest.approx(gain[0] * length + offset[0], rel=1e-6, abs=1e-12)
    with pytest.raises(ValueError, match="finite"):
        length_accel_law([math.nan], PARAMS)


def test_state_observation_is_the_env_observation() -> None:
    env = TetherLibrationEnv()
    obs, _ = env.reset(seed=8)
    for _ in range(5):
        np.testing.assert_array_equal(state_observation(np.array(env.state), PARAMS), obs)
        obs, *_ = env.step(np.array([0.5], dtype=np.float32))


# -- convergence and consistency ----------------------------------------------------------------


def test_with_exact_readings_the_filter_tracks_the_truth_through_reeling() -> None:
    """Exact readings: the filter assumes its floor noise (1e-7 rad), so its error must stay
    inside 3 of its own standard deviations, and the rates follow from two readings to about
    sqrt(2) 1e-7 rad / 10 s."""
    truth = initial_states(20, seed=1)
    worst = np.zeros(6)

    def record(k: int, x: np.ndarray, filt: LibrationFilter, sens: Sensor) -> None:
        if k >= 2:
            std = np.sqrt(np.einsum("nii->ni", filt.covariance)[:, :6])
            worst[:] = np.maximum(worst, np.abs(filt.mean[:, :6] - x).max(axis=0) / std.max(axis=0))

    filt = run(SensorParams(), truth, 2 * 320, seed=0, command=reeling, record=record)
    assert np.all(worst < 3.0)
    assert np.abs(filt.mean[:, [1, 3]] - truth[:, [1, 3]]).max() < 3 * math.sqrt(2) * 1e-7 / DT


def amplitude_phase(x: np.ndarray, angle: int, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear-mode amplitude and phase: angle = A cos(psi), angle_dot / rate = -A sin(psi)."""
    a, b = x[:, angle], x[:, angle + 1] / rate
    return np.hypot(a, b), np.arctan2(-b, a)


@pytest.mark.parametrize("noise", [1e-4, 1e-3, 3e-3])
def test_free_libration_amplitude_and_phase_converge_within_one_orbit(noise: float) -> None:
    """From the t = 0 reading alone (rates unknown), after one orbit (645 readings: two roll
    periods, 1.7 pitch periods) each quadrature component of a libration of known frequency is
    known to sigma sqrt(2 dt / T_orbit) = 0.056 sigma, and so are the amplitude and A times the
    phase.  The RMS over 40 runs must be within 1.5 times that (the RMS of 40 draws exceeds 1.29
    times their std with probability 1e-3), and the filter's own amplitude std within a factor 2."""
    runs = 40
    rng = np.random.default_rng(int(noise * 1e6))
    phases = rng.uniform(0, 2 * math.pi, (2, runs))
    truth = np.ascontiguousarray(
        linear_mode_state(np.full(runs, 0.15), phases[0], np.full(runs, 0.08), phases[1], np.full(runs, 1000.0), OMEGA)
    )
    filt = run(SensorParams(angle_noise_std=noise, history=0.0), truth, ORBIT_STEPS, seed=500)
    expected = noise * math.sqrt(2 * DT / PARAMS.orbit_period)
    for angle, rate in ((0, PITCH_RATE), (2, ROLL_RATE)):
        amp, phase = amplitude_phase(truth, angle, rate)
        est_amp, est_phase = amplitude_phase(filt.mean, angle, rate)
        phase_err = np.angle(np.exp(1j * (est_phase - phase)))
        assert math.sqrt(np.mean((est_amp - amp) ** 2)) < 1.5 * expected
        assert math.sqrt(np.mean((amp * phase_err) ** 2)) < 1.5 * expected
        # the filter's amplitude std: gradient of A = hypot(angle, rate / f) through the covariance
        grad = np.stack([truth[:, angle] / amp, truth[:, angle + 1] / (rate**2 * amp)], axis=1)
        block = filt.covariance[:, angle : angle + 2, angle : angle + 2]
        own = np.sqrt(np.einsum("ni,nij,nj->n", grad, block, grad))
        assert 0.5 * expected < np.median(own) < 2.0 * expected


CONSISTENCY = [(noise, command) for noise in (1e-4, 1e-3, 3e-3) for command in (None, reeling)]


@pytest.mark.parametrize(
    ("noise", "command"), CONSISTENCY, ids=[f"{n:g}-{'reel' if c else 'free'}" for n, c in CONSISTENCY]
)
def test_nees_stays_in_the_chi_square_band(noise: float, command: Command | None) -> None:
    """100 runs from "paper"-like librations over 2 orbits: every 250 steps (2,500 s, well past
    the start-up transient), the mean NEES of the 4 libration components lies in the 99.9 % band of
    chi-square(400) / 100 (the exact encoder's L and Ldot, read at the floor noise, are left out)."""
    runs, dof = 100, 4
    low, high = chi2_band(runs * dof, 1e-3)
    means: list[float] = []

    def record(k: int, x: np.ndarray, filt: LibrationFilter, sens: Sensor) -> None:
        if k % 250 == 0:
            err = errors(x, filt, sens)[:, :dof]
            means.append(float(nees(err, filt.covariance[:, :dof, :dof]).mean()))

    # a seed per noise level: in this near-linear regime the same draws would give the same NEES at every level
    seed = 900 + round(noise * 1e6)
    run(
        SensorParams(angle_noise_std=noise, history=0.0),
        initial_states(runs, seed),
        2 * ORBIT_STEPS,
        seed,
        command,
        record=record,
    )
    assert len(means) == 5
    for value in means:
        assert low / runs < value < high / runs, (means, (low / runs, high / runs))


def test_nees_with_bias_quantization_and_encoder_noise_stays_in_the_band() -> None:
    """All eight filter states (with the per-episode angle biases and a noisy encoder): the
    readings are rounded to 1e-3 rad on top of 1e-3 rad noise, which dithers the rounding
    into about uniform white noise of variance q^2 / 12."""
    sensor = SensorParams(
        angle_noise_std=1e-3, angle_bias=2e-3, angle_bias_std=1e-3, angle_quantization=1e-3,
        length_noise_std=0.1, reel_rate_noise_std=0.01, history=0.0,
    )  # fmt: skip
    runs, dof = 100, 8
    low, high = chi2_band(runs * dof, 1e-3)
    means: list[float] = []

    def record(k: int, x: np.ndarray, filt: LibrationFilter, sens: Sensor) -> None:
        if k % 250 == 0:
            means.append(float(nees(errors(x, filt, sens), filt.covariance).mean()))

    run(sensor, initial_states(runs, seed=3), 2 * ORBIT_STEPS, 1300, reeling, record=record)
    for value in means:
        assert low / runs < value < high / runs, (means, (low / runs, high / runs))


def test_the_linear_filter_is_consistent_only_for_small_librations() -> None:
    """Eqs. (4)-(5) hold for small angles: at 0.005 rad the linear filter is consistent; at
    the paper's 0.2 rad its model error (pitch-roll coupling) puts the NEES far out of the band."""
    runs, dof = 100, 4
    low, high = chi2_band(runs * dof, 1e-3)
    sensor = SensorParams(angle_noise_std=1e-4, history=0.0)
    for roll, consistent in ((0.005, True), (0.2, False)):
        truth = initial_states(runs, seed=4, roll=roll, pitch=roll / 2)
        filt = run(sensor, truth, ORBIT_STEPS, 50, model="linear")
        value = float(nees(errors(truth, filt, Sensor(sensor, runs))[:, :dof], filt.covariance[:, :dof, :dof]).mean())
        assert (low / runs < value < high / runs) == consistent, value


# -- batches, masks, histories, bad input -------------------------------------------------------


def test_a_batch_filter_equals_single_filters_and_masks_leave_others_alone() -> None:
    sensor = SensorParams(angle_noise_std=1e-3, angle_bias_std=1e-3, length_noise_std=0.1)
    n = 5
    rng = np.random.default_rng(0)
    readings = initial_states(n, seed=5)[:, [0, 2, 4, 5]] + 1e-3 * rng.standard_normal((30, n, 4))
    actions = rng.uniform(-1, 1, (30, n))
    batch = LibrationFilter(PARAMS, sensor, n)
    singles = [LibrationFilter(PARAMS, sensor, 1) for _ in range(n)]
    batch.reset(readings[0])
    for i, f in enumerate(singles):
        f.reset(readings[0, i : i + 1])
    for k in range(1, 30):
        mask = rng.random(n) < 0.7
        before = batch.mean.copy()
        gain, offset = length_accel_law(actions[k], PARAMS)
        batch.update(readings[k], gain, offset, mask)
        np.testing.assert_array_equal(batch.mean[~mask], before[~mask])
        for i in np.flatnonzero(mask):
            singles[i].update(readings[k, i : i + 1], gain[i : i + 1], offset[i : i + 1])
    for i, f in enumerate(singles):
        np.testing.assert_array_equal(f.mean[0], batch.mean[i])
        np.testing.assert_array_equal(f.covariance[0], batch.covariance[i])
    restart = np.array([True, False, True, False, False])
    kept = batch.mean[~restart].copy()
    batch.reset(readings[0], restart)
    np.testing.assert_array_equal(batch.mean[~restart], kept)
    np.testing.assert_array_equal(batch.mean[restart, 0], readings[0, restart, 0])


def test_a_reset_on_a_history_is_a_reset_and_coasting_updates() -> None:
    sensor = SensorParams(angle_noise_std=1e-3)
    readings = initial_states(3, seed=6)[:, [0, 2, 4, 5]] + 1e-3 * np.random.default_rng(1).standard_normal((7, 3, 4))
    a, b = LibrationFilter(PARAMS, sensor, 3), LibrationFilter(PARAMS, sensor, 3)
    a.reset(np.swapaxes(readings, 0, 1))
    b.reset(readings[0])
    for k in range(1, 7):
        b.update(readings[k], np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.covariance, b.covariance)


def test_bad_arguments_get_one_clear_error() -> None:
    sensor = SensorParams()
    with pytest.raises(ValueError, match="model must be one of"):
        LibrationFilter(PARAMS, sensor, 2, model="unscented")
    with pytest.raises(ValueError, match="angle_accel_noise"):
        LibrationFilter(PARAMS, sensor, 2, angle_accel_noise=-1.0)
    with pytest.raises(ValueError, match="num_envs"):
        LibrationFilter(PARAMS, sensor, 0)
    with pytest.raises(ValueError, match="SensorParams"):
        LibrationFilter(PARAMS, 1e-3, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="TetherParams"):
        DifferenceEstimator(None, sensor, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="window"):
        DifferenceEstimator(PARAMS, sensor, 2, window=5.0)
    filt = LibrationFilter(PARAMS, sensor, 2)
    with pytest.raises(ValueError, match=r"shape \(2, 4\)"):
        filt.reset(np.zeros((2, 6)))
    filt.reset(np.array([[0.0, 0.0, 1000.0, 0.0]] * 2))
    with pytest.raises(ValueError, match="mask"):
        filt.update(np.zeros((2, 4)), np.zeros(2), np.zeros(2), mask=np.array([1, 0]))
    with pytest.raises(ValueError, match=r"shape \(2, 4\)"):
        filt.update(np.zeros((3, 4)), np.zeros(2), np.zeros(2))
