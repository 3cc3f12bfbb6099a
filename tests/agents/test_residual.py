"""Residual policies on top of the yo-yo law (base_policy="yoyo")."""

from __future__ import annotations

import numpy as np
import pytest

from agents.sb3_vec_env import TetherSB3VecEnv, combine_residual, map_action
from baselines import YoYoPolicy
from tether_env import TetherLibrationVectorEnv, TetherParams

PARAMS = TetherParams()


def test_zero_residual_is_the_yoyo_law() -> None:
    n, steps = 4, 400
    adapter = TetherSB3VecEnv(n, action_map="direct", base_policy="yoyo")
    adapter.seed(21)
    obs_a = adapter.reset()
    assert obs_a.shape == (n, 7)
    native = TetherLibrationVectorEnv(num_envs=n)
    obs_n, _ = native.reset(seed=21)
    law = YoYoPolicy(native)
    start = np.ones(n, dtype=np.bool_)
    for _ in range(steps):
        action, _ = law.predict(obs_n, episode_start=start)
        start = np.zeros(n, dtype=np.bool_)
        # The agent sees the yo-yo's action as its last observation column.
        assert np.allclose(obs_a[:, 6], np.asarray(action).reshape(-1))
        obs_n, _, _, _, _ = native.step(action)
        obs_a, _, _, _ = adapter.step(np.zeros((n, 1)))
        assert np.array_equal(obs_a[:, :6], obs_n)


def test_combine_residual_clips_and_caps() -> None:
    base = np.array([[1.0], [0.0], [-0.5]])
    u = np.array([[1.0], [-1.0], [0.5]])
    out = combine_residual(base, u, 0.2, "direct", PARAMS, np.zeros((3, 6)))
    assert out[:, 0] == pytest.approx([1.0, -0.2, -0.4])
    # At rest the safe cap is 1: nothing changes.
    env = TetherLibrationVectorEnv(num_envs=3)
    obs, _ = env.reset(options={"initial_state": {"length": 1000.0}})
    safe = combine_residual(base, u, 0.2, "safe_symmetric", PARAMS, obs)
    assert safe[:, 0] == pytest.approx([1.0, -0.2, -0.4])


def test_bad_residual_arguments() -> None:
    with pytest.raises(ValueError, match="base_policy"):
        TetherSB3VecEnv(1, base_policy="pid")
    with pytest.raises(ValueError, match="residual_scale"):
        TetherSB3VecEnv(1, base_policy="yoyo", residual_scale=0.0)


def test_residual_model_saves_and_loads_with_its_base(tmp_path: pytest.TempPathFactory) -> None:
    from pathlib import Path

    from agents.config import TrainConfig
    from agents.evaluation import evaluate_policy
    from agents.policies import LearnedPolicy, load_policy
    from agents.train import train

    params = TetherParams(horizon_orbits=0.5)
    config = TrainConfig(
        total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, eval_every=0,
        checkpoint_every=0, env={"horizon_orbits": 0.5}, base_policy="yoyo", residual_scale=0.1,
        action_map="safe_symmetric",
    )  # fmt: skip
    result = train(config, Path(str(tmp_path)) / "run", progress=False)
    loaded = load_policy(result.model_dir, params)  # type: ignore[arg-type]
    assert isinstance(loaded, LearnedPolicy)
    assert loaded.base_policy == "yoyo" and loaded.residual_scale == 0.1
    in_memory = LearnedPolicy(
        result.model, params, "safe_symmetric", result.vecnormalize, base_policy="yoyo", residual_scale=0.1
    )
    a = evaluate_policy(in_memory, n_episodes=3, seed=4, params=params)
    b = evaluate_policy(loaded, n_episodes=3, seed=4, params=params)
    assert [e.to_dict() for e in a.episodes] == [e.to_dict() for e in b.episodes]
    # The residual stays within residual_scale of the yo-yo law's action at every step (or at the
    # safe map's deployment cap, which may lower it further).
    law = YoYoPolicy(params)
    env = TetherLibrationVectorEnv(num_envs=3, params=params)
    obs, _ = env.reset(seed=4)
    start = np.ones(3, dtype=np.bool_)
    for _ in range(50):
        base, _ = law.predict(obs, episode_start=start)
        act, _ = loaded.predict(obs, episode_start=start)
        start = np.zeros(3, dtype=np.bool_)
        cap = map_action(np.ones((3, 1)), "safe_symmetric", params, obs)
        act, base = np.asarray(act).reshape(3, 1), np.asarray(base).reshape(3, 1)
        assert np.all(act <= base + 0.1 + 1e-6)
        assert np.all((act >= base - 0.1 - 1e-6) | np.isclose(act, cap))
        obs, _, _, _, _ = env.step(act)
