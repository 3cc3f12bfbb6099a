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


def _reference_run(directory: Path, params: TetherParams, n: int = 2) -> list[np.ndarray]:
    """A stand-in for a `tether-rl optimal` run: the yo-yo law's own actions on paper states, as its solutions."""
    from baselines import YoYoPolicy
    from baselines.optimal import rollout
    from tether_env import TetherLibrationEnv
    from tether_env.physics.rigid import STATE_FIELDS

    env = TetherLibrationEnv(params=params)
    (directory / "actions").mkdir(parents=True)
    episodes, all_actions = [], []
    for i in range(n):
        env.reset(seed=500_000 + i)
        state = np.asarray(env.state, dtype=np.float64)
        run = rollout(state, params, policy=YoYoPolicy(params))
        assert run.capture_time_orbits is not None
        np.save(directory / "actions" / f"episode_{i:04d}.npy", run.actions)
        all_actions.append(run.actions)
        episodes.append({
            "index": i, "success": True, "actions_file": f"actions/episode_{i:04d}.npy",
            "initial_state": dict(zip(STATE_FIELDS, map(float, state), strict=True)),
            "float32_capture_time_orbits": run.capture_time_orbits,
        })  # fmt: skip
    episodes.append({"index": n, "success": False, "actions_file": "", "initial_state": {},
                     "float32_capture_time_orbits": None})  # fmt: skip
    (directory / "results.json").write_text(json.dumps({"episodes": episodes}))
    return all_actions


def test_reference_samples_are_the_trajectories_through_one_hold(tmp_path: Path) -> None:
    from dataclasses import replace

    from agents.learning.training.kickstart import reference_samples

    actions = _reference_run(tmp_path / "ref", TetherParams())
    params = TetherParams(capture_hold_orbits=0.25)  # the env of the run ends an episode after a held capture
    interface = replace(capture_interface(params), kind="reel_command")
    x, y = reference_samples(tmp_path / "ref", interface)
    records = json.loads((tmp_path / "ref" / "results.json").read_text())["episodes"]
    captures = [round(e["float32_capture_time_orbits"] * params.orbit_period / params.control_interval)
                for e in records[:2]]  # fmt: skip
    # Each solved episode to its capture and through one hold (the env ends it there); the unsolved one not.
    hold = params.capture_hold_steps
    assert sum(captures) + 2 * (hold - 1) <= len(x) <= sum(captures) + 2 * hold and y.shape == (len(x), 1)
    np.testing.assert_array_equal(y[: captures[0], 0], actions[0][: captures[0]].astype(np.float32))
    env = TetherLibrationVectorEnv(1, params=params)
    obs, _ = env.reset(options={"initial_state": records[0]["initial_state"]})
    np.testing.assert_array_equal(x[0], interface.features(obs[0]))


def test_the_optimal_teacher_needs_its_run(tmp_path: Path) -> None:
    import pytest

    from agents.errors import UserError
    from agents.learning.training import check_run

    config = CONFIG.replace(kickstart="optimal", interface_kind="reel_command", kickstart_reference=str(tmp_path))
    with pytest.raises(UserError, match=r"results\.json does not exist"):
        check_run(config, tmp_path / "run", None)


def test_kickstart_from_an_optimal_run_fits_its_actions(tmp_path: Path) -> None:
    params = TetherParams(horizon_orbits=0.3, capture_hold_orbits=0.25)
    _reference_run(tmp_path / "ref", TetherParams())
    config = CONFIG.replace(kickstart="optimal", interface_kind="reel_command", cap_share=0.9,
                            kickstart_reference=str(tmp_path / "ref"), total_timesteps=1024, eval_every=0)  # fmt: skip
    result = train(config, tmp_path / "run", progress=False)
    record = json.loads((tmp_path / "run" / "run.json").read_text())["kickstart"]
    # Both solved episodes, cut at the training env's 0.3-orbit horizon.
    assert record["teacher"] == "optimal" and record["samples"] == 2 * params.max_episode_steps
    policy = load_policy(result.model_dir, params)
    assert policy.interface.kind == "reel_command" and policy.interface.cap_share == 0.9  # type: ignore[attr-defined]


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


def test_target_length_labels_ask_for_the_nominal_length_once_captured(tmp_path: Path) -> None:
    from agents.learning.training.kickstart import reference_samples

    _reference_run(tmp_path / "ref", TetherParams())
    params = TetherParams(capture_hold_orbits=0.25)
    interface = capture_interface(params)
    assert interface.kind == "target_length"
    _, y = reference_samples(tmp_path / "ref", interface)
    first = json.loads((tmp_path / "ref" / "results.json").read_text())["episodes"][0]
    capture = round(first["float32_capture_time_orbits"] * params.orbit_period / params.control_interval)
    hold = params.capture_hold_steps
    nominal = np.float32(interface.output_for(0.0))
    # Before the capture the labels follow the reference's strokes; after it, through the hold, the nominal.
    assert np.all(y[capture : capture + hold - 1, 0] == nominal)
    assert np.any(y[:capture, 0] != nominal)
