"""The sensor model of tether_env.sensing.sensors: validation, noise statistics, quantization,
bias, determinism, and N sub-envs drawing what N single envs draw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils import seeding

from tether_env.params import TetherParams
from tether_env.physics.rigid import linear_mode_state
from tether_env.physics.rigid_integrator import integrate
from tether_env.sensing.sensors import (
    MAX_HISTORY,
    MAX_HISTORY_SAMPLES,
    Sensor,
    SensorParams,
    check_observation_mode,
    history_states,
    measure,
    measured_observation,
    measured_observation_space,
    observation_to_measurement,
    sensor_seed_sequences,
)

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
FIELDS = (
    "angle_noise_std",
    "angle_bias",
    "angle_bias_std",
    "angle_quantization",
    "length_noise_std",
    "reel_rate_noise_std",
    "history",
)


def states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = linear_mode_state(
        rng.uniform(0, 0.2, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(0, 0.1, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(900, 1100, n), OMEGA,
    )  # fmt: skip
    s[:, 5] = rng.uniform(-0.5, 0.5, n)
    return np.ascontiguousarray(s)


def seeded(sensor: SensorParams, n: int, seed: int, block: int = 64) -> Sensor:
    s = Sensor(sensor, n, block=block)
    for i in range(n):
        s.seed(i, seed + i)
    s.start_episodes(np.ones(n, dtype=np.bool_))
    return s


# -- validation ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", FIELDS)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, True, "0.1", None])
def test_non_numbers_and_non_finite_values_are_refused(name: str, value: object) -> None:
    with pytest.raises(ValueError, match=name):
        SensorParams(**{name: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("name", [f for f in FIELDS if f != "angle_bias"])
def test_negative_noise_is_refused(name: str) -> None:
    with pytest.raises(ValueError, match=f"{name} must be >= 0"):
        SensorParams(**{name: -1e-4})


def test_a_bias_may_be_negative_and_defaults_are_exact() -> None:
    assert SensorParams(angle_bias=-1e-3).angle_bias == -1e-3
    assert SensorParams().exact
    assert not SensorParams(length_noise_std=0.1).exact


def test_angle_variance_adds_the_rounding_error() -> None:
    # uniform rounding error over one step q: variance q^2 / 12
    assert SensorParams(angle_noise_std=3e-4, angle_quantization=1e-3).angle_variance == pytest.approx(9e-8 + 1e-6 / 12)


def test_sensor_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="SensorParams"):
        Sensor(0.1, 3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="num_envs"):
        Sensor(SensorParams(), 0)
    with pytest.raises(ValueError, match="block"):
        Sensor(SensorParams(), 2, block=0)
    with pytest.raises(ValueError, match="entropy"):
        sensor_seed_sequences(-1)
    with pytest.raises(RuntimeError, match="seed"):
        Sensor(SensorParams(angle_noise_std=1e-3), 1).sample(states(1), np.ones(1, dtype=np.bool_))
    with pytest.raises(ValueError, match="measure needs"):
        measure(states(3), SensorParams(), np.zeros((3, 3)), np.zeros((3, 2)))


# -- the measurement ----------------------------------------------------------------------------


def test_an_exact_sensor_reads_the_true_angles_length_and_rate() -> None:
    s = states(50)
    z = seeded(SensorParams(), 50, 7).sample(s, np.ones(50, dtype=np.bool_))
    np.testing.assert_array_equal(z, s[:, [0, 2, 4, 5]])


def test_noise_has_the_stated_mean_and_standard_deviation() -> None:
    sensor = SensorParams(angle_noise_std=1e-3, length_noise_std=0.2, reel_rate_noise_std=0.01)
    n, samples = 200, 50
    sens = seeded(sensor, n, 11)
    s = states(n)
    mask = np.ones(n, dtype=np.bool_)
    err = np.concatenate([sens.sample(s, mask) - s[:, [0, 2, 4, 5]] for _ in range(samples)])
    count = n * samples
    stds = np.array([1e-3, 1e-3, 0.2, 0.01])
    # mean of `count` draws: std sigma / sqrt(count); 4.5 sigma is a 1-in-150,000 event per column
    assert np.all(np.abs(err.mean(axis=0)) < 4.5 * stds / math.sqrt(count))
    # sample std: relative std 1 / sqrt(2 count) = 0.0022
    np.testing.assert_allclose(err.std(axis=0), stds, rtol=4.5 / math.sqrt(2 * count))
    # pitch and roll noise independent: correlation of `count` pairs has std 1 / sqrt(count)
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 4.5 / math.sqrt(count)


def test_quantized_readings_lie_on_the_grid_within_half_a_step() -> None:
    q = 1e-3
    sensor = SensorParams(angle_noise_std=2e-4, angle_quantization=q)
    s = states(400)
    normals = np.random.default_rng(3).standard_normal((400, 4))
    z = measure(s, sensor, normals, np.zeros((400, 2)))
    ideal = s[:, [0, 2]] + 2e-4 * normals[:, :2]
    np.testing.assert_allclose(z[:, :2] / q, np.rint(z[:, :2] / q), atol=1e-9)
    assert np.all(np.abs(z[:, :2] - ideal) <= q / 2 + 1e-15)
    # the rounding error is about uniform on [-q/2, q/2]: variance q^2/12 (std of the estimate ~ 7 %)
    assert np.var(z[:, :2] - ideal) == pytest.approx(q * q / 12, rel=0.3)


def test_bias_is_constant_in_an_episode_and_drawn_anew_per_episode() -> None:
    sensor = SensorParams(angle_bias=2e-3, angle_bias_std=5e-4)
    n = 4000
    sens = seeded(sensor, n, 5)
    s = states(n)
    mask = np.ones(n, dtype=np.bool_)
    first = sens.sample(s, mask)[:, :2] - s[:, [0, 2]]
    second = sens.sample(s, mask)[:, :2] - s[:, [0, 2]]
    np.testing.assert_array_equal(first, second)  # no white noise: the bias alone
    bias = first
    assert abs(bias.mean() - 2e-3) < 4.5 * 5e-4 / math.sqrt(2 * n)
    np.testing.assert_allclose(bias.std(axis=0), 5e-4, rtol=4.5 / math.sqrt(2 * n))
    assert abs(np.corrcoef(bias[:, 0], bias[:, 1])[0, 1]) < 4.5 / math.sqrt(n)
    sens.start_episodes(mask)
    assert np.all(sens.bias != bias)


# -- random streams -----------------------------------------------------------------------------


def test_same_seed_same_measurements_other_seed_others() -> None:
    sensor = SensorParams(angle_noise_std=1e-3, angle_bias_std=1e-3, length_noise_std=0.1, reel_rate_noise_std=0.01)
    s = states(20)
    mask = np.ones(20, dtype=np.bool_)
    a, b, c = seeded(sensor, 20, 100), seeded(sensor, 20, 100), seeded(sensor, 20, 101)
    for _ in range(70):  # past one block of 64 samples
        za, zb, zc = a.sample(s, mask), b.sample(s, mask), c.sample(s, mask)
        np.testing.assert_array_equal(za, zb)
        assert not np.any(za[:-1] == zc[:-1])  # c's sub-env i is a's sub-env i + 1 ...
    truth = s[:, [0, 2, 4, 5]]
    noise_a, noise_c = a.sample(s, mask) - truth, c.sample(s, mask) - truth
    np.testing.assert_allclose(noise_a[1:], noise_c[:-1], rtol=1e-9, atol=1e-12)  # ... seeded alike


def test_n_sub_envs_draw_what_n_single_envs_draw_through_resets() -> None:
    sensor = SensorParams(angle_noise_std=1e-3, angle_bias_std=1e-3, length_noise_std=0.1, reel_rate_noise_std=0.01)
    n, seed = 6, 40
    batch = seeded(sensor, n, seed, block=5)  # another block size than the singles'
    singles = [seeded(sensor, 1, seed + i, block=64) for i in range(n)]
    s = states(n)
    rng = np.random.default_rng(0)
    for _ in range(150):
        restart = rng.random(n) < 0.05  # episodes ending at different times
        batch.start_episodes(restart)
        measuring = rng.random(n) < 0.9  # SAME_STEP-like extra samples or skipped ones
        z = batch.sample(s, measuring)
        for i, single in enumerate(singles):
            if restart[i]:
                single.start_episodes(np.ones(1, dtype=np.bool_))
            if measuring[i]:
                np.testing.assert_array_equal(single.sample(s[i : i + 1], np.ones(1, dtype=np.bool_))[0], z[i])
            else:
                assert np.all(np.isnan(z[i]))


def test_sensor_streams_are_not_the_env_stream() -> None:
    env_rng, entropy = seeding.np_random(123)
    noise_seq, bias_seq = sensor_seed_sequences(entropy)
    first_env = env_rng.standard_normal(8)
    first_noise = np.random.Generator(np.random.PCG64(noise_seq)).standard_normal(8)
    first_bias = np.random.Generator(np.random.PCG64(bias_seq)).standard_normal(8)
    assert len({*first_env, *first_noise, *first_bias}) == 24


# -- the measured observation -------------------------------------------------------------------


def test_measured_observation_scales_like_the_state_observation_and_inverts() -> None:
    z = np.array([[0.2, -0.1, 1100.0, 0.5]])
    obs = measured_observation(z, PARAMS)
    assert obs.dtype == np.float32
    np.testing.assert_allclose(obs, [[1.0, -0.5, 1.0, 0.5]], rtol=1e-7)
    np.testing.assert_allclose(observation_to_measurement(obs, PARAMS), z, rtol=1e-7)
    with pytest.raises(ValueError, match="4 components"):
        measured_observation(np.zeros((2, 6)), PARAMS)


def test_the_space_has_four_entries_and_holds_noisy_readings_inside_the_limits() -> None:
    sensor = SensorParams(angle_noise_std=3e-3, angle_bias=1e-3, length_noise_std=1.0, reel_rate_noise_std=0.1)
    space = measured_observation_space(PARAMS, sensor)
    assert space.shape == (4,) and space.dtype == np.float32
    extreme = np.array(
        [
            [PARAMS.angle_limit, -PARAMS.angle_limit, PARAMS.min_length, -15.0],
            [-PARAMS.angle_limit, PARAMS.angle_limit, PARAMS.max_length, 15.0],
        ]
    )
    s = np.zeros((2, 6))
    s[:, [0, 2, 4, 5]] = extreme
    z = seeded(sensor, 2, 0).sample(s, np.ones(2, dtype=np.bool_))
    for row in measured_observation(z, PARAMS):
        assert space.contains(row)


# -- the readings before t = 0 ------------------------------------------------------------------


def test_history_states_coast_forward_into_the_initial_state() -> None:
    """The time-reversal symmetry used to integrate backwards: coasting forward from each
    history state (RK4, Lddot = 0) must reach the next one and, at last, the initial state
    (RK4 at 1-s substeps is accurate to ~1e-14 over these 300 s)."""
    initial = states(8, seed=4)  # moving tethers too (Ldot up to 0.5 m/s)
    past = history_states(initial, PARAMS, 30)
    x = np.ascontiguousarray(past[:, 0])
    for k in range(1, 31):
        integrate(x, 0.0, 0.0, OMEGA, PARAMS.control_interval, PARAMS.physics_substep, stop_on_slack=False)
        target = past[:, k] if k < 30 else initial
        np.testing.assert_allclose(x, target, rtol=1e-11, atol=1e-13)
    assert history_states(initial, PARAMS, 0).shape == (8, 0, 6)
    with pytest.raises(ValueError, match="samples"):
        history_states(initial, PARAMS, -1)


def test_history_readings_are_taken_in_time_order_before_the_t0_reading() -> None:
    sensor = SensorParams(angle_noise_std=1e-3, history=300.0)
    assert sensor.history_samples(PARAMS) == 30
    assert SensorParams(history=25.0).history_samples(PARAMS) == 2
    initial = states(3)
    mask = np.ones(3, dtype=np.bool_)
    a, b = seeded(sensor, 3, 9), seeded(sensor, 3, 9)
    readings = np.concatenate([a.sample_history(initial, mask, PARAMS), a.sample(initial, mask)[:, None]], axis=1)
    past = history_states(initial, PARAMS, 30)
    expected = [b.sample(past[:, k], mask) for k in range(30)] + [b.sample(initial, mask)]
    np.testing.assert_array_equal(readings, np.stack(expected, axis=1))


def test_history_has_an_upper_bound_in_seconds_and_readings() -> None:
    """Every reading before t = 0 is integrated and held at each reset: the history is bounded."""
    assert SensorParams(history=MAX_HISTORY).history_samples(PARAMS) == MAX_HISTORY_SAMPLES
    for too_long in (np.nextafter(MAX_HISTORY, math.inf), 1e9, 1e12):
        with pytest.raises(ValueError, match=r"SensorParams.history must be at most 10000 s"):
            SensorParams(history=too_long)
    fine_steps = TetherParams(control_interval=1.0)  # 10,000 s are 10,000 readings of 1 s
    with pytest.raises(ValueError, match=r"10000 readings of 1 s; at most 1000"):
        check_observation_mode("measured", SensorParams(history=MAX_HISTORY), fine_steps)
    assert check_observation_mode("measured", SensorParams(history=1000.0), fine_steps) is not None
