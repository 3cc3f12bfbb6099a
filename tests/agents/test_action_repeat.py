"""Agent-side action repeat: one agent decision held for several env control steps."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from agents.config import TrainConfig
from agents.policies import LearnedPolicy
from agents.sb3_vec_env import TetherSB3VecEnv, map_action
from tether_env import TetherLibrationVectorEnv, TetherParams

PARAMS = TetherParams()


def test_repeat_holds_the_output_and_sums_the_rewards() -> None:
    n, k, seed = 3, 4, 8
    adapter = TetherSB3VecEnv(n, action_map="safe_symmetric", action_repeat=k)
    adapter.seed(seed)
    obs_a = adapter.reset()
    native = TetherLibrationVectorEnv(num_envs=n)
    obs_n, _ = native.reset(seed=seed)
    rng = np.random.default_rng(1)
    for _ in range(20):
        u = rng.uniform(-1.0, 1.0, size=(n, 1))
        total = np.zeros(n)
        for _ in range(k):
            # The map (with its tension cap) sees each env step's own observation.
            obs_n, reward, terminated, truncated, _ = native.step(map_action(u, "safe_symmetric", PARAMS, obs_n))
            assert not (terminated | truncated).any()
            total += reward
        obs_a, reward_a, dones, _ = adapter.step(u)
        assert not dones.any()
        assert np.array_equal(obs_a, obs_n)
        assert reward_a == pytest.approx(total, rel=1e-6)


def test_an_episode_ending_inside_a_block() -> None:
    k = 5
    params = TetherParams(horizon_orbits=12 * 10.0 / PARAMS.orbit_period)  # 12 control steps
    adapter = TetherSB3VecEnv(1, params=params, action_repeat=k)
    adapter.seed(0)
    adapter.reset()
    dones_at = []
    assert adapter.venv.max_episode_steps == 12
    for step in range(1, 6):
        _, _, dones, infos = adapter.step(np.zeros((1, 1)))
        if dones[0]:
            dones_at.append(step)
            assert infos[0]["TimeLimit.truncated"]
            assert "terminal_observation" in infos[0]
    # 12 env steps end the first episode in the third block (env steps 11-15); the new episode
    # coasts through that block's remaining 3 steps, so it ends in block 5 (its steps 9-13) and
    # its successor has coasted 1 step when block 5 returns.
    assert dones_at == [3, 5]
    assert list(adapter.venv.elapsed_steps) == [1]


class _CountingModel:
    """A stand-in for an SB3 model: the output is the number of calls so far."""

    policy = None

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, batch: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        self.calls += 1
        return np.full((batch.shape[0], 1), 0.01 * self.calls, dtype=np.float32), None


def test_learned_policy_holds_its_output_between_decisions() -> None:
    model = _CountingModel()
    policy = LearnedPolicy(model, PARAMS, "direct", action_repeat=3)  # type: ignore[arg-type]
    obs = np.zeros((2, 6), dtype=np.float32)
    outputs = []
    for step in range(7):
        start = np.array([step == 0, step in (0, 4)])
        action, _ = policy.predict(obs, episode_start=start)
        outputs.append(np.asarray(action, dtype=np.float64).reshape(-1).round(4).tolist())
    # Env 0 decides at steps 0, 3, 6; env 1 at 0, 3 and again at its new episode (step 4), then 7.
    assert [o[0] for o in outputs] == [0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.04]
    assert [o[1] for o in outputs] == [0.01, 0.01, 0.01, 0.02, 0.03, 0.03, 0.03]


def test_bad_action_repeat() -> None:
    with pytest.raises(ValueError, match="action_repeat"):
        TetherSB3VecEnv(1, action_repeat=0)
    with pytest.raises(ValueError, match="action_repeat"):
        TrainConfig(action_repeat=0)
    with pytest.raises(ValueError, match="action_repeat"):
        LearnedPolicy(_CountingModel(), PARAMS, "direct", action_repeat=0)  # type: ignore[arg-type]
