"""The SB3 VecEnv adapter: SB3's done/truncation protocol, and equality with single envs."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from agents.learning.sb3_adapter import SB3VecEnvAdapter
from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams

# 0.02 orbits = 13 control steps of 10 s: horizon truncations come quickly.
SHORT = TetherParams(horizon_orbits=0.02)
# Long enough that a full brake (-1: Lddot = -0.1 m/s^2) hits the 500 m stop first.
BRAKE = TetherParams(horizon_orbits=0.1)


def adapter(n: int, params: TetherParams) -> SB3VecEnvAdapter:
    return SB3VecEnvAdapter(TetherLibrationVectorEnv(n, params=params, autoreset_mode=AutoresetMode.SAME_STEP))


def test_horizon_truncation_is_flagged_and_carries_the_terminal_observation() -> None:
    env = adapter(4, SHORT)
    env.seed(0)
    env.reset()
    horizon = SHORT.max_episode_steps
    for k in range(1, horizon + 1):
        obs, rewards, dones, infos = env.step(np.zeros((4, 1), dtype=np.float32))
        assert obs.shape == (4, 6) and rewards.dtype == np.float32 and dones.dtype == np.bool_
        if k < horizon:
            assert not dones.any()
            assert all(info["TimeLimit.truncated"] is False for info in infos)
            assert all("terminal_observation" not in info for info in infos)
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True  # SB3 bootstraps these
        assert info["terminal_observation"].shape == (6,)
        assert info["termination_reason"] == ""
        assert info["episode"]["l"] == horizon
    # The returned observation is the next episode's first, not the terminal one.
    assert not np.allclose(obs, np.stack([info["terminal_observation"] for info in infos]))


def test_termination_is_not_flagged_as_truncation() -> None:
    env = adapter(2, BRAKE)
    env.seed(1)
    env.reset()
    actions = np.array([[-1.0], [0.0]], dtype=np.float32)  # env 0 reels in at full brake
    for _ in range(BRAKE.max_episode_steps):
        _, rewards, dones, infos = env.step(actions)
        if dones[0]:
            break
    else:
        pytest.fail("the full brake never reached the length stop")
    assert not dones[1]
    assert infos[0]["termination_reason"] == "length"
    assert infos[0]["TimeLimit.truncated"] is False  # SB3 does not bootstrap a termination
    assert infos[0]["terminal_observation"].shape == (6,)
    assert rewards[0] < -1.0  # the termination charge
    assert infos[1]["TimeLimit.truncated"] is False


def test_adapter_rollout_equals_single_envs() -> None:
    """Same seeds and actions: the adapter steps exactly like N single envs reset on done."""
    n, seed = 3, 11
    params = TetherParams(horizon_orbits=0.05)  # 33 steps: several episodes each
    env = adapter(n, params)
    env.seed(seed)
    obs = env.reset()
    singles = [TetherLibrationEnv(params=params) for _ in range(n)]
    single_obs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(single_obs))
    rng = np.random.default_rng(0)
    terminations = truncations = 0
    for _ in range(120):
        actions = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        actions[0] = -1.0  # env 0 brakes hard and terminates now and then
        obs, rewards, dones, infos = env.step(actions)
        for i, single in enumerate(singles):
            o, r, term, trunc, info = single.step(actions[i])
            assert rewards[i] == np.float32(r)
            assert dones[i] == (term or trunc)
            if term or trunc:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                assert infos[i]["termination_reason"] == info["termination_reason"]
                terminations += term
                truncations += trunc
                o, _ = single.reset()
            else:
                assert infos[i]["time"] == info["time"]
            single_obs[i] = o
            np.testing.assert_array_equal(obs[i], o)
    assert truncations > 0 and terminations > 0


def test_seeded_resets_repeat() -> None:
    env = adapter(5, TetherParams())
    env.seed(42)
    first = env.reset()
    env.seed(42)
    np.testing.assert_array_equal(env.reset(), first)
    env.seed(43)
    assert not np.array_equal(env.reset(), first)


def test_next_step_autoreset_is_refused() -> None:
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnvAdapter(TetherLibrationVectorEnv(2))


def test_sb3_ppo_runs_on_the_adapter() -> None:
    from stable_baselines3 import PPO

    env = adapter(4, SHORT)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    assert model.num_timesteps == 64
    # Episodes of the short horizon were logged through info["episode"].
    assert len(model.ep_info_buffer) > 0
