"""The interface wrappers: the single and the vector env seen through the AgentInterface."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface
from tether_env.envs.wrappers import AgentInterfaceWrapper, VectorAgentInterface

SHORT = TetherParams(horizon_orbits=0.05)


def test_single_wrapper_passes_gymnasium_check_env() -> None:
    env = AgentInterfaceWrapper(TetherLibrationEnv(params=SHORT))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version.*")
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (13,)


def test_single_wrapper_steps_the_command_of_the_last_observation() -> None:
    wrapped = AgentInterfaceWrapper(gym.make("TetherLibration-v0"))
    bare = TetherLibrationEnv()
    interface = AgentInterface(TetherParams())
    features, _ = wrapped.reset(seed=4)
    obs, _ = bare.reset(seed=4)
    assert np.array_equal(features, interface.features(obs))
    for u in (0.3, -0.7, 1.0, 0.0):
        features, reward, *_, info = wrapped.step(np.array([u], dtype=np.float32))
        command = interface.command(np.array([u], dtype=np.float32), obs).astype(np.float32)
        obs, bare_reward, *_ = bare.step(command)
        assert info["command"] == pytest.approx(float(command[0]))
        assert np.array_equal(features, interface.features(obs)) and reward == bare_reward


@pytest.mark.parametrize("step_limit", [0.0, 1e-4])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_wrapper_equals_single_wrappers(mode: AutoresetMode, step_limit: float) -> None:
    """Also with the step limit, whose memory of the last command restarts with every episode."""
    n, seed = 3, 5
    interface = AgentInterface(SHORT, accel_step_limit=step_limit)
    venv = VectorAgentInterface(TetherLibrationVectorEnv(n, params=SHORT, autoreset_mode=mode), interface)
    singles = [AgentInterfaceWrapper(TetherLibrationEnv(params=SHORT), interface) for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    single_obs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    assert venv.single_observation_space.shape == (13,)
    rng = np.random.default_rng(1)
    finished = 0
    pending = np.zeros(n, dtype=bool)
    for _ in range(80):
        u = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        obs, rewards, _, _, info = venv.step(u)
        for i, single in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step was the reset
                single_obs[i], _ = single.reset()
                pending[i] = False
            else:
                o, r, t, tr, _ = single.step(u[i])
                assert rewards[i] == r
                if t or tr:
                    finished += 1
                    if mode is AutoresetMode.SAME_STEP:
                        assert np.array_equal(info["final_obs"][i], o)
                        o, _ = single.reset()
                    else:
                        pending[i] = True
                single_obs[i] = o
            assert np.array_equal(obs[i], single_obs[i])
    assert finished >= n


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_step_limit_bounds_each_change_of_the_applied_acceleration(mode: AutoresetMode) -> None:
    n, limit = 4, 2e-4
    interface = AgentInterface(SHORT, accel_step_limit=limit)
    venv = VectorAgentInterface(TetherLibrationVectorEnv(n, params=SHORT, autoreset_mode=mode), interface)
    venv.reset(seed=2)
    rng = np.random.default_rng(3)
    previous = np.zeros(n)
    resetting = np.zeros(n, dtype=bool)
    jumps = []
    for _ in range(120):
        _, _, terminated, truncated, info = venv.step(rng.choice([-1.0, 1.0], size=(n, 1)).astype(np.float32))
        ended = terminated | truncated
        applied = np.where(resetting, 0.0, info["length_accel"])
        # SAME_STEP: an ended sub-env's info is its next episode's reset (the last step is in final_info)
        live = ~resetting & ~(ended & (mode is AutoresetMode.SAME_STEP))
        jumps.append(np.abs(applied - previous)[live])
        previous = np.where(ended, 0.0, applied)
        resetting = ended if mode is AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
    jumps_all = np.concatenate(jumps)
    # A deployment command is a share of c omega^2 L, and L moves within the step (at most ~1 m of 1 km here):
    # the limit is exact at the step's start length.
    assert jumps_all.max() <= limit * 1.01
    assert jumps_all.max() >= 0.9 * limit  # bang-bang asks far more: the limit is what binds
