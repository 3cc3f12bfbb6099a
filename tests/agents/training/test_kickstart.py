"""Kickstarting: the policy's mean starts at the teacher's, the value at its returns, and PPO takes over."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.learning.config import TrainConfig
from agents.learning.policies import load_policy
from agents.learning.training import train
from baselines import PumpPolicy
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.envs.capture import capture_interface

CONFIG = TrainConfig(
    env_id="TetherLibrationCapture-v0", base_policy="none", kickstart="pump", kickstart_steps=512, kickstart_epochs=200,
    total_timesteps=2048, n_envs=8, n_steps=128, batch_size=512, n_epochs=1, eval_every=1024, eval_episodes=2,
    checkpoint_every=0, env={"horizon_orbits": 0.3}, reward={},
)  # fmt: skip


def test_kickstarted_policy_acts_like_its_teacher(tmp_path: Path) -> None:
    result = train(CONFIG.replace(total_timesteps=1024, eval_every=0), tmp_path / "run", progress=False)
    record = json.loads((tmp_path / "run" / "run.json").read_text())["kickstart"]
    assert record["teacher"] == "pump" and record["samples"] == 2 * 512 * 8
    params = TetherParams(horizon_orbits=0.3, capture_hold_orbits=0.25)
    obs, _ = TetherLibrationVectorEnv(256, params=params).reset(seed=123)
    interface = capture_interface(params)
    teacher = PumpPolicy(params, interface=interface).output(obs)
    features = torch.as_tensor(interface.features(obs))
    with torch.no_grad():
        student = result.model.policy.get_distribution(features).distribution.mean.numpy()
    # The fit explains most of the teacher's action (one PPO rollout has run since).
    assert np.mean((student - teacher) ** 2) < 0.2 * np.var(teacher)
    assert load_policy(result.model_dir, params).meta["env_id"] == "TetherLibrationCapture-v0"  # type: ignore[arg-type]


def test_validation_runs_right_after_the_kickstart(tmp_path: Path) -> None:
    train(CONFIG, tmp_path / "run", progress=False)
    rows = [json.loads(x) for x in (tmp_path / "run" / "evaluations.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in rows] == [0, 1024, 2048]
    assert rows[0]["wall_time_s"] > 0


def test_kickstarted_recurrent_policy_acts_like_its_teacher(tmp_path: Path) -> None:
    """RecurrentPPO: the policy mean behind the LSTM, fitted on sequences, follows the teacher along the teacher's
    own episodes, its LSTM state carried from step to step."""
    from agents.learning.training.envs import make_interface, make_training_env

    config = CONFIG.replace(algo="RecurrentPPO", total_timesteps=1024, eval_every=0, kickstart_steps=256,
                            kickstart_epochs=150, lstm_hidden_size=32, net_arch=(32,))  # fmt: skip
    result = train(config, tmp_path / "run", progress=False)
    record = json.loads((tmp_path / "run" / "run.json").read_text())["kickstart"]
    assert record["teacher"] == "pump" and record["samples"] == 2 * 256 * 8
    env = make_training_env(config)
    teacher = PumpPolicy(config.params(), interface=make_interface(config))
    network: Any = result.model.policy
    layers, _, units = network.lstm_hidden_state_shape
    state = (torch.zeros(layers, 8, units), torch.zeros(layers, 8, units))
    obs, starts = env.reset(), torch.ones(8)
    errors, labels = [], []
    for _ in range(200):
        label = teacher.output(obs[:, :6])
        with torch.no_grad():
            distribution, state = network.get_distribution(torch.as_tensor(obs), state, starts)
        errors.append((distribution.distribution.mean.numpy() - label) ** 2)
        labels.append(label)
        obs, _, done, _ = env.step(label.astype(np.float32))
        starts = torch.as_tensor(done, dtype=torch.float32)
    # The fit explains most of the teacher's action (one RecurrentPPO rollout has run since).
    assert np.mean(errors) < 0.2 * np.var(labels)
    assert load_policy(result.model_dir, config.params()).recurrent  # type: ignore[arg-type, attr-defined]
