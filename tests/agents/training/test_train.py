"""Training: the run directory, resume, reproducibility and Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from agents.errors import UserError
from agents.learning.config import TrainConfig
from agents.learning.training.train import policy_params_snapshot, train

TINY = TrainConfig(
    total_timesteps=2048, n_envs=4, n_steps=128, batch_size=256, n_epochs=2,
    eval_every=1024, eval_episodes=2, checkpoint_every=1024, env={"horizon_orbits": 0.3},
)  # fmt: skip


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


def test_smoke_run_directory(smoke_run: Path) -> None:
    names = {p.name for p in smoke_run.iterdir()}
    assert {"run.json", "config.yaml", "evaluations.jsonl", "evaluations.csv", "tensorboard", "checkpoints",
            "best_model", "model", "training_curve.png"} <= names  # fmt: skip
    assert (smoke_run / "training_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    run = _read(smoke_run / "run.json")
    assert run["status"] == "completed"
    assert run["seed"] == 3 and run["config"]["seed"] == 3
    assert run["timesteps_done"] == run["total_timesteps"] == 4096
    assert run["wall_time_s"] > 0
    assert run["package_version"] and run["git_commit"]
    assert run["command"].startswith("tether-rl train --config")
    assert run["libraries"]["stable-baselines3"]
    assert run["best_eval"] is not None and run["last_eval"]["timesteps"] == 4096
    rows = [json.loads(line) for line in (smoke_run / "evaluations.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in rows] == [0, 2048, 4096]  # the untrained policy, then every eval_every
    assert {"success_rate", "capture_time_median_orbits", "mean_return"} <= set(rows[0])
    assert (smoke_run / "evaluations.csv").read_text().count("\n") == 4  # header + 3 rows
    assert sorted(p.name for p in (smoke_run / "checkpoints").iterdir()) == ["step_0000002048", "step_0000004096"]
    events = list((smoke_run / "tensorboard").rglob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
    from agents.learning.config import load_config

    assert load_config(smoke_run / "config.yaml").seed == 3  # the recorded config reloads


def test_tensorboard_has_eval_scalars(smoke_run: Path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    event_dir = next((smoke_run / "tensorboard").iterdir())
    acc = EventAccumulator(str(event_dir))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"eval/success_rate", "eval/mean_return", "train/loss"} <= tags


def test_same_seed_gives_identical_results(tmp_path: Path) -> None:
    a = train(TINY, tmp_path / "a", progress=False)
    b = train(TINY, tmp_path / "b", progress=False)
    wa, wb = policy_params_snapshot(a.model), policy_params_snapshot(b.model)
    assert all(np.array_equal(wa[k], wb[k]) for k in wa)

    def rows(run: Path) -> list[dict[str, Any]]:
        out = [json.loads(line) for line in (run / "evaluations.jsonl").read_text().splitlines()]
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in out]

    assert rows(tmp_path / "a") == rows(tmp_path / "b")
    c = train(TINY.replace(seed=1), tmp_path / "c", progress=False)
    wc = policy_params_snapshot(c.model)
    assert not all(np.array_equal(wa[k], wc[k]) for k in wa)


class _InterruptAt(BaseCallback):
    def __init__(self, timesteps: int) -> None:
        super().__init__()
        self.at = timesteps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


def test_ctrl_c_saves_a_checkpoint_and_resume_continues(tmp_path: Path) -> None:
    config = TINY.replace(checkpoint_every=0)
    result = train(config, tmp_path / "run", progress=False, callbacks=[_InterruptAt(600)])
    assert result.interrupted and result.model_dir is None
    assert result.timesteps == 600  # the first multiple of n_envs = 4 at or past 600
    ckpt = result.checkpoint_dir
    assert ckpt is not None and ckpt.name == f"step_{result.timesteps:010d}"
    meta = _read(ckpt / "model.json")
    assert meta["training"]["kind"] == "interrupted" and meta["training"]["timesteps"] == result.timesteps
    run = _read(tmp_path / "run" / "run.json")
    assert run["status"] == "interrupted" and run["timesteps_done"] == result.timesteps

    resumed = train(config, tmp_path / "run", resume=ckpt, progress=False)
    # SB3 collects whole rollouts (n_steps * n_envs = 512 steps), so it may pass the target a little.
    done = resumed.timesteps
    assert not resumed.interrupted and config.total_timesteps <= done < config.total_timesteps + 512
    run = _read(tmp_path / "run" / "run.json")
    assert run["status"] == "completed" and run["timesteps_done"] == done
    assert [(s["timesteps_start"], s["timesteps_end"], s["status"]) for s in run["segments"]] == [
        (0, result.timesteps, "interrupted"),
        (result.timesteps, done, "completed"),
    ]
    assert _read(tmp_path / "run" / "model" / "model.json")["training"]["timesteps"] == done


def test_resume_through_the_cli_continues_the_count(cli: Any, smoke_run: Path, tmp_path: Path) -> None:
    ckpt = smoke_run / "checkpoints" / "step_0000002048"
    out = tmp_path / "continued"
    result = cli("train", "--resume", ckpt, "--timesteps", "6144", "--out", out, "--no-progress")
    assert result.code == 0, result.err
    meta = _read(out / "model" / "model.json")
    assert meta["training"]["timesteps"] == 6144
    run = _read(out / "run.json")
    assert run["segments"][0]["timesteps_start"] == 2048 and run["segments"][0]["resumed_from"] == str(ckpt)
    assert [json.loads(x)["timesteps"] for x in (out / "evaluations.jsonl").read_text().splitlines()] == [4096, 6144]
    from stable_baselines3 import PPO

    assert PPO.load(out / "model" / "model.zip", device="cpu").num_timesteps == 6144


def test_resume_refuses_config_changes(tmp_path: Path, smoke_run: Path) -> None:
    from agents.learning.config import load_config

    config = load_config(smoke_run / "config.yaml").replace(learning_rate=1e-3, total_timesteps=8192)
    with pytest.raises(UserError, match=r"cannot change \['learning_rate'\]"):
        train(config, tmp_path / "x", resume=smoke_run / "model", progress=False)


def test_existing_run_directory_is_not_overwritten(smoke_run: Path) -> None:
    with pytest.raises(UserError, match="already holds a run"):
        train(TINY, smoke_run, progress=False)


def test_sigint_through_the_command_line(tmp_path: Path, smoke_config_file: Path) -> None:
    """A real Ctrl-C (SIGINT) to `tether-rl train`: checkpoint, partial record, exit 130, no traceback."""
    config = tmp_path / "long.yaml"
    config.write_text(smoke_config_file.read_text().replace("total_timesteps: 4096", "total_timesteps: 10000000"))
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "agents.app.cli", "train", "--config", str(config), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 600  # only a hung run reaches it (the kickstart alone can take a minute)
        evaluations = out / "evaluations.jsonl"
        while time.monotonic() < deadline:  # wait until PPO is under way: past the step-0 validation row
            if evaluations.exists() and len(evaluations.read_text().splitlines()) >= 2:
                break
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=600)  # a hang guard only: a loaded machine may take minutes
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout
    assert "interrupted at" in stderr and "--resume" in stderr
    run = _read(out / "run.json")
    assert run["status"] == "interrupted" and run["timesteps_done"] > 0
    ckpt = out / "checkpoints" / f"step_{run['timesteps_done']:010d}"
    assert (ckpt / "model.json").is_file() and (ckpt / "model.zip").is_file()


def _agent_interface(env: Any) -> Any:
    """The interface the training env steps with: its VectorAgentInterface, found through the wrappers."""
    from tether_env.envs.wrappers import VectorAgentInterface

    while not isinstance(env, VectorAgentInterface):
        env = getattr(env, "venv", None) or env.env
    return env.interface


def test_the_step_limit_reaches_the_training_env_and_the_model_interface() -> None:
    from agents.learning.training.envs import make_interface, make_training_env

    config = TrainConfig.from_dict(
        {"base_policy": "none", "n_envs": 4, "accel_step_limit": 2e-4, "env": {"tether_model": "elastic"}}
    )
    assert _agent_interface(make_training_env(config)).accel_step_limit == 2e-4  # what training steps with
    assert make_interface(config).accel_step_limit == 2e-4  # what the model records and acts with
    # The capture env's interface has no step limit: refused, not silently dropped.
    with pytest.raises(ValueError, match="TetherLibrationCapture-v0 has none"):
        TrainConfig.from_dict({"env_id": "TetherLibrationCapture-v0", "base_policy": "none", "accel_step_limit": 2e-4})


def test_the_capture_training_env_flies_the_configs_interface() -> None:
    """The training env commands the tether through the config's interface (the one the kickstart, validation
    and model.json use), not the capture env's default."""
    from agents.learning.training.envs import make_interface, make_training_env

    config = TrainConfig(env_id="TetherLibrationCapture-v0", base_policy="none", reward=None, kickstart="none",
                         n_envs=2, batch_size=256, target_range=500.0, cap_share=0.9)  # fmt: skip
    interface = _agent_interface(make_training_env(config))
    assert interface == make_interface(config) and interface.target_range == 500.0
