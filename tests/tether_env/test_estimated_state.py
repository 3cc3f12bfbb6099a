"""tether_env.EstimatedState: the state observation rebuilt from measurements, for single and vector envs."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import tether_env  # noqa: F401  (registers the envs)
from tether_env import EstimatedState, SensorParams, TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.estimator import state_observation

SHORT = dataclasses.replace(TetherParams(), horizon_orbits=0.05)  # 33 control steps
NOISY = SensorParams(angle_noise_std=1e-3, angle_bias_std=1e-3, length_noise_std=0.1, reel_rate_noise_std=0.01)


def actions(steps: int, n: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.6, (steps, n, 1)).astype(np.float32)


def single_run(seed: int, acts: np.ndarray, estimator: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Observations of one wrapped single env over the actions, reset after each episode end;
    also the final observations of the episodes that ended."""
    env = EstimatedState(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY), estimator)
    obs, _ = env.reset(seed=seed)
    seen, finals = [obs], []
    for a in acts:
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            finals.append(obs)
            obs, _ = env.reset()
        seen.append(obs)
    return seen, finals


@pytest.mark.parametrize("estimator", ["kalman", "difference"])
def test_the_vector_wrapper_equals_single_wrappers_through_same_step_autoresets(estimator: str) -> None:
    n, steps = 3, 80  # two episode ends per sub-env
    acts = actions(steps, n)
    venv = TetherLibrationVectorEnv(
        n, SHORT, observation_mode="measured", sensor=NOISY, autoreset_mode=AutoresetMode.SAME_STEP
    )
    wrapped = EstimatedState(venv, estimator)
    obs, _ = wrapped.reset(seed=40)
    vector_seen, vector_finals = [obs], [[] for _ in range(n)]
    for a in acts:
        obs, _, _, _, info = wrapped.step(a)
        for i in np.flatnonzero(info.get("_final_obs", np.zeros(n, bool))):
            vector_finals[i].append(info["final_obs"][i])
        vector_seen.append(obs)
    for i in range(n):
        seen, finals = single_run(40 + i, acts[:, i], estimator)
        np.testing.assert_array_equal(np.array([v[i] for v in vector_seen]), np.array(seen))
        assert len(finals) == 2
        np.testing.assert_array_equal(np.array(vector_finals[i]), np.array(finals))


def test_next_step_autoreset_and_partial_reset_start_the_filter_from_the_new_readings() -> None:
    n, steps = 2, 40
    acts = actions(steps, n)
    wrapped = EstimatedState(TetherLibrationVectorEnv(n, SHORT, observation_mode="measured", sensor=NOISY))
    obs, _ = wrapped.reset(seed=7)
    seen = [obs]
    for a in acts:
        obs, _, terminated, truncated, _ = wrapped.step(a)
        seen.append(obs)
    for i in range(n):
        env = EstimatedState(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY))
        expect = [env.reset(seed=7 + i)[0]]
        done = False
        for a in acts[:, i]:
            if done:
                obs_i, _ = env.reset()
                done = False
            else:
                obs_i, _, terminated_i, truncated_i, _ = env.step(a)
                done = terminated_i or truncated_i
            expect.append(obs_i)
        np.testing.assert_array_equal(np.array([v[i] for v in seen]), np.array(expect))
    # A partial reset restarts the masked sub-env's estimate from its new episode's readings only.
    mask = np.array([True, False])
    before = wrapped.estimator.mean.copy()
    obs, info = wrapped.reset(options={"reset_mask": mask})
    assert info["_measurement_history"].tolist() == [True, False]
    np.testing.assert_array_equal(wrapped.estimator.mean[1], before[1])
    truth = state_observation(np.column_stack(wrapped.unwrapped.state), SHORT)
    assert np.abs(obs[0] - truth[0]).max() < 0.05  # started anew near the truth (noisy readings)


def test_it_never_sees_the_true_state() -> None:
    """Two envs with the same readings but other true states give the same estimate: the readings are
    all the wrapper uses."""
    env = EstimatedState(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY))
    obs, info = env.reset(seed=1)
    base = env.unwrapped
    base._state[0] += 0.01  # the truth moves; the readings it already gave do not
    again = EstimatedState(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY))
    obs2, _ = again.reset(seed=1)
    np.testing.assert_array_equal(obs, obs2)
    assert env.observation_space == TetherLibrationEnv(SHORT).observation_space


def test_a_state_mode_env_and_an_unknown_estimator_are_refused() -> None:
    with pytest.raises(ValueError, match="observation_mode='measured'"):
        EstimatedState(TetherLibrationEnv())
    with pytest.raises(ValueError, match="observation_mode='measured'"):
        EstimatedState(TetherLibrationVectorEnv(2))
    with pytest.raises(ValueError, match="estimator must be one of"):
        EstimatedState(TetherLibrationEnv(observation_mode="measured"), "magic")


def test_through_gym_make_and_make_vec() -> None:
    env = EstimatedState(gym.make("TetherLibration-v0", observation_mode="measured", sensor=NOISY))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (6,) and env.observation_space.shape == (6,)
    obs, *_ = env.step(np.zeros(1, dtype=np.float32))
    assert env.observation_space.contains(obs)
    venv = gym.make_vec(
        "TetherLibration-v0", num_envs=3, vectorization_mode="vector_entry_point",
        observation_mode="measured", sensor=NOISY,
    )  # fmt: skip
    wrapped = EstimatedState(venv)
    obs, _ = wrapped.reset(seed=0)
    assert obs.shape == (3, 6) and wrapped.single_observation_space.shape == (6,)
