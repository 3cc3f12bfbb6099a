"""observation_mode="measured" of TetherLibration-v0: the observation is the sensors' reading,
the state mode is untouched, the noise comes from the env's seeds, info stays the truth."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import tether_env  # noqa: F401  (registers the envs)
from tether_env import SensorParams, TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.sensing.sensors import history_states, observation_to_measurement

SHORT = dataclasses.replace(TetherParams(), horizon_orbits=0.05)  # 33 control steps
NOISY = SensorParams(angle_noise_std=1e-3, angle_bias_std=2e-3, length_noise_std=0.1, reel_rate_noise_std=0.01)
TRUE_KEYS = ("tension", "roll_amplitude", "pitch_amplitude", "length_error", "captured", "termination_reason", "cost")


def actions(steps: int, n: int, seed: int = 5) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.6, (steps, n, 1)).astype(np.float32)


def test_state_mode_is_todays_observation_bit_for_bit() -> None:
    acts = actions(30, 1)
    plain, explicit = TetherLibrationEnv(), TetherLibrationEnv(observation_mode="state")
    a, _ = plain.reset(seed=3)
    b, info = explicit.reset(seed=3)
    assert "measurement_history" not in info and explicit.sensor is None
    np.testing.assert_array_equal(a, b)
    for act in acts:
        np.testing.assert_array_equal(plain.step(act[0])[0], explicit.step(act[0])[0])


def test_measured_observation_is_the_reading_of_the_true_state() -> None:
    env = TetherLibrationEnv(observation_mode="measured", sensor=SensorParams())  # exact sensor
    obs, info = env.reset(seed=2)
    assert obs.shape == (4,) and env.observation_space.shape == (4,) and env.observation_space.contains(obs)
    s = env.state
    np.testing.assert_allclose(observation_to_measurement(obs, env.params), [s.theta, s.phi, s.length, s.length_dot],
                               rtol=1e-6, atol=1e-7)  # fmt: skip
    # The history: the coasting libration into the initial state, read at -300 s ... -10 s.
    hist = observation_to_measurement(info["measurement_history"], env.params)
    assert hist.shape == (30, 4)
    past = history_states(np.array([list(s)]), env.params, 30)[0]
    np.testing.assert_allclose(hist, past[:, (0, 2, 4, 5)], rtol=1e-6, atol=1e-7)
    obs, *_ = env.step(np.array([0.5], dtype=np.float32))
    s = env.state
    np.testing.assert_allclose(observation_to_measurement(obs, env.params), [s.theta, s.phi, s.length, s.length_dot],
                               rtol=1e-6, atol=1e-7)  # fmt: skip


def test_same_seed_same_readings_and_the_initial_state_and_info_are_the_state_modes() -> None:
    acts = actions(40, 1)
    runs = []
    for mode, sensor in (("measured", NOISY), ("measured", NOISY), ("state", None)):
        env = TetherLibrationEnv(SHORT, observation_mode=mode, sensor=sensor)
        obs, info = env.reset(seed=11)
        seen, infos = [obs], [info]
        for act in acts:
            obs, _, terminated, truncated, info = env.step(act[0])
            seen.append(obs)
            infos.append(info)
            if terminated or truncated:
                break
        runs.append((np.array(seen), infos))
    (m1, i1), (m2, _), (st, i3) = runs
    np.testing.assert_array_equal(m1, m2)
    assert len(i1) == len(i3)
    for a, b in zip(i1, i3, strict=True):  # the truth's figures, whatever is observed
        assert {k: a[k] for k in TRUE_KEYS} == {k: b[k] for k in TRUE_KEYS}
    # The readings scatter about the truth by the stated noise (angles: noise plus the episode bias).
    truth = st[:, (0, 2)] * 0.2
    err = m1[:, :2] * 0.2 - truth
    assert np.all(np.abs(err - err.mean(axis=0)) < 5e-3)
    other = TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY)
    assert not np.array_equal(other.reset(seed=12)[0], m1[0])


def test_the_vector_env_reads_what_n_single_envs_read_through_autoresets() -> None:
    n, steps = 3, 80
    acts = actions(steps, n)
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        venv = TetherLibrationVectorEnv(n, SHORT, observation_mode="measured", sensor=NOISY, autoreset_mode=mode)
        obs, info = venv.reset(seed=20)
        assert info["measurement_history"].shape == (n, 30, 4) and info["_measurement_history"].all()
        seen, finals, histories = [obs], [[] for _ in range(n)], [[info["measurement_history"][i]] for i in range(n)]
        for a in acts:
            obs, _, _, _, info = venv.step(a)
            seen.append(obs)
            for i in np.flatnonzero(info.get("_final_obs", np.zeros(n, bool))):
                finals[i].append(info["final_obs"][i])
            for i in np.flatnonzero(info.get("_measurement_history", np.zeros(n, bool))):
                histories[i].append(info["measurement_history"][i])
            started = info.get("_measurement_history", np.zeros(n, bool))
            assert np.isnan(info["measurement_history"][~started]).all() if started.any() else True
        for i in range(n):
            env = TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY)
            o, inf = env.reset(seed=20 + i)
            expect, expect_finals, expect_hist = [o], [], [inf["measurement_history"]]
            done = False
            for a in acts[:, i]:
                if done and mode is AutoresetMode.NEXT_STEP:
                    o, inf = env.reset()
                    expect_hist.append(inf["measurement_history"])
                    done = False
                else:
                    o, _, terminated, truncated, _ = env.step(a)
                    done = terminated or truncated
                    if done and mode is AutoresetMode.SAME_STEP:
                        expect_finals.append(o)
                        o, inf = env.reset()
                        expect_hist.append(inf["measurement_history"])
                        done = False
                expect.append(o)
            np.testing.assert_array_equal(np.array([v[i] for v in seen]), np.array(expect))
            np.testing.assert_array_equal(np.array(histories[i]), np.array(expect_hist))
            if mode is AutoresetMode.SAME_STEP:
                assert len(expect_finals) == 2
                np.testing.assert_array_equal(np.array(finals[i]), np.array(expect_finals))


def test_gym_make_and_make_vec_take_the_mode() -> None:
    env = gym.make("TetherLibration-v0", observation_mode="measured", sensor=NOISY)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,)
    venv = gym.make_vec("TetherLibration-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        observation_mode="measured", sensor=NOISY)  # fmt: skip
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 4) and venv.single_observation_space.shape == (4,)
    np.testing.assert_array_equal(obs[0], env.reset(seed=0)[0])


def test_the_measured_space_has_no_rates_and_passes_the_env_checker() -> None:
    from gymnasium.utils.env_checker import check_env

    env = TetherLibrationEnv(observation_mode="measured", sensor=NOISY)
    assert env.observation_space.shape == (4,)
    assert math.isclose(float(env.observation_space.high[0]), (math.pi / 2 + 10 * 3e-3) / 0.2, rel_tol=1e-6)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"observation_mode": "noisy"}, "observation_mode must be one of"),
        ({"observation_mode": "state", "sensor": SensorParams()}, "sensor is used only with"),
        ({"observation_mode": "measured", "sensor": {"angle_noise_std": 1e-3}}, "sensor must be a tether_env"),
    ],
)
def test_bad_modes_and_sensors_get_one_line(kwargs: dict, message: str) -> None:
    for make in (TetherLibrationEnv, lambda **k: TetherLibrationVectorEnv(2, **k)):
        with pytest.raises(ValueError, match=message) as err:
            make(**kwargs)
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("value", [-1e-3, float("nan"), float("inf")])
def test_negative_or_nan_noise_is_refused(value: float) -> None:
    with pytest.raises(ValueError, match="angle_noise_std") as err:
        SensorParams(angle_noise_std=value)
    assert "\n" not in str(err.value)


def test_the_elastic_tether_refuses_the_measured_mode_in_one_line() -> None:
    elastic = TetherParams(tether_model="elastic")
    for make in (TetherLibrationEnv, lambda **k: TetherLibrationVectorEnv(2, **k)):
        with pytest.raises(ValueError, match="models the rigid tether only") as err:
            make(params=elastic, observation_mode="measured", sensor=NOISY)
        assert "\n" not in str(err.value)
        assert make(params=elastic).observation_mode == "state"  # the state observation stays available


def test_an_initial_state_whose_past_passes_a_stop_or_overflows_is_refused() -> None:
    """The readings before t = 0 are of the tether coasting into the initial state: a past
    that runs through a length stop (L - Ldot * history) or overflows has no readings."""
    at_rest = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": 1000.0, "length_dot": 0.0}
    single = TetherLibrationEnv(observation_mode="measured")  # 300 s of history
    vector = TetherLibrationVectorEnv(2, observation_mode="measured")
    single.reset(options={"initial_state": at_rest | {"length_dot": 1.6}})  # 520 m 300 s earlier
    vector.reset(options={"initial_state": at_rest | {"length_dot": [1.6, -1.6]}})  # 520 m and 1,480 m
    for rate in (1.7, -1.7, 100.0):
        with pytest.raises(ValueError, match=r"outside the stops \(500, 1500\) m: in measured mode"):
            single.reset(options={"initial_state": at_rest | {"length_dot": rate}})
        with pytest.raises(ValueError, match=r"outside the stops"):
            vector.reset(options={"initial_state": at_rest | {"length_dot": [0.0, rate]}})
    tumbling = at_rest | {"phi": 1.0, "phi_dot": 0.0389}  # its coasting past overflows
    with pytest.raises(ValueError, match=r"has no finite past"):
        single.reset(options={"initial_state": tumbling})
    obs, _ = TetherLibrationEnv().reset(options={"initial_state": tumbling})  # the state mode needs no past
    assert np.all(np.isfinite(obs))
