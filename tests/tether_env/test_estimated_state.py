"""tether_env.EstimatedState: the state observation rebuilt from measurements, for single and vector envs."""

from __future__ import annotations

import dataclasses
import math
from statistics import NormalDist

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import tether_env  # noqa: F401  (registers the envs)
from tether_env import EstimatedState, SensorParams, TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.sensing.kalman import state_observation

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
        obs, *_ = wrapped.step(a)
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


class ReadingsOnly(gym.Wrapper):
    """Passes the measured env's observations and info on, and hides its true state: ``state`` and the
    internal arrays of the unwrapped env raise if anything above reads them."""

    @property
    def unwrapped(self) -> object:  # what EstimatedState inspects: the mode, params, sensor only
        inner = self.env.unwrapped

        class View:
            observation_mode = inner.observation_mode
            params = inner.params
            sensor = inner.sensor

            @property
            def state(self) -> None:
                raise AssertionError("the estimator looked at the true state")

        return View()


def test_it_never_sees_the_true_state() -> None:
    """The wrapper gives the same estimates over an env whose true state it cannot read."""
    acts = actions(30, 1)
    hidden = EstimatedState(ReadingsOnly(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY)))
    plain = EstimatedState(TetherLibrationEnv(SHORT, observation_mode="measured", sensor=NOISY))
    np.testing.assert_array_equal(hidden.reset(seed=1)[0], plain.reset(seed=1)[0])
    for a in acts:
        np.testing.assert_array_equal(hidden.step(a[0])[0], plain.step(a[0])[0])
    assert plain.observation_space == TetherLibrationEnv(SHORT).observation_space


def chi2_band(dof: int, tail: float) -> tuple[float, float]:
    """Two-sided chi-square quantiles (Wilson-Hilferty; 0.1 % accurate for dof >= 100)."""
    z = NormalDist().inv_cdf(1 - tail / 2)
    c = 2.0 / (9.0 * dof)
    return dof * (1 - c - z * math.sqrt(c)) ** 3, dof * (1 - c + z * math.sqrt(c)) ** 3


@pytest.mark.parametrize("noise", [1e-4, 3e-3])
def test_through_the_wrapper_the_filter_is_consistent_from_its_300_s_history(noise: float) -> None:
    """The default pipeline (300 s of readings before t = 0, then the episode): over 200 "paper"
    episodes under random reeling commands (none ends: a terminating step stops the physics
    mid-step, where the filter's full-step prediction is not meant to follow), the mean NEES of
    the 4 libration states after 10 steps and after half an orbit lies in the 99.9 % band of
    chi-square(800) / 200 of the filter's own covariance."""
    n, dof = 200, 4
    venv = TetherLibrationVectorEnv(n, observation_mode="measured", sensor=SensorParams(angle_noise_std=noise))
    wrapped = EstimatedState(venv)
    wrapped.reset(seed=500 + round(noise * 1e5))
    # Zero-mean commands: a random walk of the reel rate that keeps the tether between its stops,
    # as often out as in, with accelerations up to a fifth of the deployment limit either way.
    p = venv.params
    rng = np.random.default_rng(2)
    size = rng.uniform(0.0, 0.2, (330, n, 1))
    inward = size * p.deploy_accel_gain * p.nominal_length / p.brake_accel_limit
    acts = np.where(rng.random((330, n, 1)) < 0.5, size, -inward).astype(np.float32)
    low, high = chi2_band(n * dof, 1e-3)
    means = []
    for k, a in enumerate(acts, start=1):
        _, _, terminated, truncated, _ = wrapped.step(a)
        assert not (terminated | truncated).any()
        if k in (10, 330):
            err = wrapped.estimator.mean[:, :dof] - np.column_stack(venv.state)[:, :dof]
            cov = wrapped.estimator.covariance[:, :dof, :dof]
            means.append(float(np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err).mean()))
    for value in means:
        assert low / n < value < high / n, (means, (low / n, high / n))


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


def test_the_wrapped_env_passes_gymnasiums_env_checker() -> None:
    import warnings

    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*is different from the unwrapped version")  # it is a wrapper
        check_env(EstimatedState(TetherLibrationEnv(observation_mode="measured", sensor=NOISY)), skip_render_check=True)
