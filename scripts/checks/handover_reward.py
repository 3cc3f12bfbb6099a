"""Bit-identity check of the hybrid's learning objective: step HandoverObjective with seeded random actions, save
its float64 rewards, and compare two saves with ``np.array_equal``.

    PYTHONPATH=$PWD python scripts/checks/handover_reward.py save before.npz   # on the old tree
    PYTHONPATH=$PWD python scripts/checks/handover_reward.py save after.npz    # on the new tree
    python scripts/checks/handover_reward.py compare before.npz after.npz

Runs (8 sub-envs each): the training stack of TrainConfig() and of the elastic config with its step limit
(random agent outputs), raw env commands of +-1 (many terminations) with roll_cost 0 and 2, and a scripted
agent (the yo-yo law with 900/1,100 m strokes) that hands over, rigid and elastic.  A few minutes.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from agents.learning import hybrid
from agents.learning.config import TrainConfig
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from agents.learning.training.envs import make_training_env
from baselines import YoYoPolicy
from tether_env import RewardConfig, TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface

RECORD: list[np.ndarray] = []
_step = hybrid.HandoverObjective.step


def _recording_step(self: Any, actions: Any) -> Any:
    result = _step(self, actions)
    RECORD.append(np.asarray(result[1], dtype=np.float64).copy())
    return result


def _taken() -> np.ndarray:
    rewards = np.array(RECORD)
    RECORD.clear()
    return rewards


def random_actions(adapter: Any, steps: int, seed: int, scale: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    adapter.seed(seed)
    adapter.reset()
    for _ in range(steps):
        adapter.step(np.clip(rng.normal(scale=scale, size=(adapter.num_envs, 1)), -1, 1).astype(np.float32))
    return _taken()


def objective(params: TetherParams, roll_cost: float, penalty: float) -> hybrid.HandoverObjective:
    venv = TetherLibrationVectorEnv(8, params=params, autoreset_mode=AutoresetMode.SAME_STEP)
    capture_time = RewardConfig(objective="capture_time", roll_cost=roll_cost, termination_penalty=penalty)
    return hybrid.HandoverObjective(venv, AgentInterface(params), 0.999, capture_time)


def scripted(params: TetherParams, steps: int) -> np.ndarray:
    wrapped = objective(params, 3.0, 12.0)
    agent = YoYoPolicy(params, lower_length=900.0, upper_length=1100.0)
    obs, _ = wrapped.reset(seed=11)
    start = np.ones(8, dtype=bool)
    for _ in range(steps):
        action, _ = agent.predict(obs, episode_start=start)
        cap = AgentInterface(params).deployment_cap(obs).reshape(-1, 1)
        command = np.minimum(np.asarray(action, dtype=np.float64).reshape(-1, 1), cap).astype(np.float32)
        obs, _, terminated, truncated, _ = wrapped.step(command)
        start = terminated | truncated
    return _taken()


def save(path: str) -> None:
    hybrid.HandoverObjective.step = _recording_step  # type: ignore[method-assign]
    base = TrainConfig(normalize_reward=False, n_envs=8, batch_size=64)
    elastic = base.replace(env={"tether_model": "elastic"}, accel_step_limit=2.1e-4)
    out = {
        "default": random_actions(make_training_env(base), 1500, 5, 1.0),
        "elastic": random_actions(make_training_env(elastic), 600, 5, 1.0),
        "raw0": random_actions(SB3VecEnvAdapter(objective(TetherParams(), 0.0, 12.0)), 1500, 7, 3.0),
        "raw2": random_actions(SB3VecEnvAdapter(objective(TetherParams(), 2.0, 5.0)), 1500, 7, 3.0),
        "scripted_rigid": scripted(TetherParams(horizon_orbits=4.0), 2500),
        "scripted_elastic": scripted(TetherParams(tether_model="elastic"), 800),
    }
    np.savez(path, **out)  # type: ignore[arg-type]
    print({k: (v.shape, float(v.sum())) for k, v in out.items()})


def compare(before: str, after: str) -> bool:
    a, b = np.load(before), np.load(after)
    same = True
    for key in a.files:
        equal = np.array_equal(a[key], b[key])
        same &= equal
        print(key, a[key].shape, "identical" if equal else f"{np.sum(a[key] != b[key])} differ")
    return same


if __name__ == "__main__":
    if sys.argv[1] == "save":
        save(sys.argv[2])
    else:
        sys.exit(0 if compare(sys.argv[2], sys.argv[3]) else 1)
