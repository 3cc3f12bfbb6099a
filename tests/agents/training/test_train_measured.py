"""Training on measured angles: the estimator below the agent's stack, the model's record, loading it back."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from agents.learning.config import TrainConfig
from agents.learning.training.envs import make_training_env
from agents.learning.training.train import train
from tether_env import SensorParams
from tether_env.sensing.estimated_state import VectorEstimatedState

MEASURED = TrainConfig(
    total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, eval_every=512, eval_episodes=2,
    checkpoint_every=0, env={"horizon_orbits": 0.3}, kickstart_steps=128, kickstart_epochs=2,
    observation_mode="measured", sensor={"angle_noise_std": 1e-3}, estimator="kalman",
)  # fmt: skip


def test_the_estimator_sits_right_on_the_measured_env() -> None:
    venv = make_training_env(MEASURED).venv  # VecNormalize -> SB3 adapter
    stack = []
    inner: Any = venv
    while inner is not None:
        stack.append(type(inner).__name__)
        inner = getattr(inner, "env", None) or getattr(inner, "venv", None)
    assert stack == ["SB3VecEnvAdapter", "VectorAgentInterface", "HandoverObjective", "VectorEstimatedState",
                     "TetherLibrationVectorEnv"]  # fmt: skip
    estimated = next(e for e in _chain(venv) if isinstance(e, VectorEstimatedState))
    assert estimated.unwrapped.sensor == SensorParams(angle_noise_std=1e-3)
    assert estimated.single_observation_space.shape == (6,)


def _chain(env: Any) -> list[Any]:
    out = []
    while env is not None:
        out.append(env)
        env = getattr(env, "env", None) or getattr(env, "venv", None)
    return out


def test_a_smoke_run_on_measured_angles_records_them_and_refuses_the_exact_state(
    tmp_path: Path, cli: Any, one_line_error: Any
) -> None:
    result = train(MEASURED, tmp_path / "run", progress=False)
    assert result.timesteps == 1024 and not result.interrupted
    meta = json.loads((tmp_path / "run" / "model" / "model.json").read_text())
    assert meta["observation_mode"] == "measured" and meta["estimator"] == "kalman"
    assert meta["sensor"]["angle_noise_std"] == 1e-3
    rows = [json.loads(line) for line in (tmp_path / "run" / "evaluations.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in rows] == [0, 512, 1024]  # validated on measured angles: kickstarted, then PPO
    kick = json.loads((tmp_path / "run" / "run.json").read_text())["kickstart"]  # the pump law on the estimates
    assert kick["teacher"] == "pump" and kick["samples"] == 2 * 128 * 4
    model = tmp_path / "run" / "model"
    refused = cli("evaluate", "--policy", model, "--episodes", "1", "--env", "horizon_orbits=0.3", "--no-progress")
    one_line_error(refused, "trained on measured angles", "--observation measured")
    ok = cli("evaluate", "--policy", model, "--episodes", "1", "--env", "horizon_orbits=0.3", "--no-progress",
             "--observation", "measured", "--angle-noise", "3e-3")  # fmt: skip
    assert ok.code == 0, ok.err
    assert "note: run/model was trained with sensor angle_noise_std=0.001 (this run: 0.003)" in ok.err
