"""Every bad input a new user can give: one clear line on stderr, exit status 2, before any work."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

H = "horizon_orbits=0.5"  # the smoke model's horizon


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["evaluate", "--policy", "yoyoo"], ["unknown policy 'yoyoo'"]),
        (["evaluate", "--policy", "/no/such/model.zip"], ["model not found: /no/such/model.zip"]),
        (["evaluate", "--episodes", "0"], ["--episodes", "must be a positive integer, got '0'"]),
        (["evaluate", "--episodes", "-3"], ["--episodes", "must be a positive integer"]),
        (["evaluate", "--episodes", "nan"], ["--episodes", "must be finite, got 'nan'"]),
        (["evaluate", "--episodes", "2.5"], ["--episodes", "must be a positive integer"]),
        (["evaluate", "--episodes", "lots"], ["--episodes", "must be a number, got 'lots'"]),
        (["evaluate", "--seed", "-1"], ["--seed", "must be a non-negative integer"]),
        (["evaluate", "--scenario", "moon"], ["--scenario", "invalid choice: 'moon'"]),
        (["evaluate", "--env", "bogus=1"], ["unknown env parameter 'bogus'"]),
        (["evaluate", "--env", "control_interval"], ["expected NAME=VALUE"]),
        (["evaluate", "--env", "control_interval=-1"], ["--env", "control_interval must be > 0"]),
        (["evaluate", "--env", "control_interval=inf"], ["control_interval must be finite"]),
        (["simulate", "--roll", "nan"], ["--roll", "must be finite, got 'nan'"]),
        (["simulate", "--roll", "1.2"], ["initial angles must be inside the angle limit"]),
        (["reproduce", "--phases", "0"], ["--phases", "must be a positive integer"]),
        (["benchmark", "--policies", "yoyo,foo"], ["unknown policy 'foo'"]),
        (["benchmark", "--policies", "yoyo,,zero"], ["comma-separated list"]),
        (["benchmark", "--episodes", "0"], ["--episodes", "must be a positive integer"]),
        (["train", "--timesteps", "0"], ["--timesteps", "must be a positive integer"]),
        (["train", "--n-envs", "-2"], ["--n-envs", "must be a positive integer"]),
        (["train", "--config", "/no/such.yaml"], ["config file not found: /no/such.yaml"]),
        (["train", "--resume", "/no/such/checkpoint"], ["model not found"]),
        (["train", "--seeds", "4-1", "--out", "/tmp/sweep"], ["--seeds: seed range '4-1' runs backwards"]),
        (["train", "--seeds", "0-1"], ["--seeds needs --out DIR"]),
        (["train", "--seeds", "0-1", "--seed", "3", "--out", "/tmp/sweep"], ["--seeds cannot be combined with --seed"]),
        (["bogus-command"], ["invalid choice: 'bogus-command'"]),
    ],
)
def test_user_errors(cli: Any, one_line_error: Any, args: list[str], fragments: list[str]) -> None:
    one_line_error(cli(*args), *fragments)


def test_error_bad_config_key(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text("learning_rat: 0.1\n")
    one_line_error(cli("train", "--config", path), "unknown config key(s) ['learning_rat']")


def test_error_resume_with_new_seed(cli: Any, one_line_error: Any, smoke_run: Path) -> None:
    result = cli("train", "--resume", smoke_run / "model", "--seed", "4")
    one_line_error(result, "--seed cannot be combined with --resume")


def test_error_resume_without_more_timesteps(cli: Any, one_line_error: Any, smoke_run: Path, tmp_path: Path) -> None:
    result = cli("train", "--resume", smoke_run / "model", "--out", tmp_path / "r")
    one_line_error(result, "already has 4096 timesteps")


def test_error_existing_run(cli: Any, one_line_error: Any, smoke_run: Path) -> None:
    one_line_error(cli("train", "--out", smoke_run, "--timesteps", "100"), "already holds a run")


def test_error_model_for_another_env(cli: Any, one_line_error: Any, smoke_model: Path) -> None:
    result = cli("evaluate", "--policy", smoke_model, "--env", H, "--env", "control_interval=5")
    one_line_error(result, "trained with other env parameters", "control_interval=10.0 (this env: 5.0)")


@pytest.mark.parametrize("damage", ["corrupt_zip", "no_json", "obs_shape"])
def test_error_damaged_model(cli: Any, one_line_error: Any, smoke_model: Path, tmp_path: Path, damage: str) -> None:
    model = tmp_path / "m"
    shutil.copytree(smoke_model, model)
    if damage == "corrupt_zip":
        (model / "model.zip").write_bytes(b"PK\x03\x04 truncated")
        fragments = ["policy.pth is not a plain weights file"]
    elif damage == "no_json":
        (model / "model.json").unlink()
        fragments = ["model.json is missing"]
    else:
        meta = _read(model / "model.json")
        meta["observation_space"]["shape"] = [8]
        (model / "model.json").write_text(json.dumps(meta))
        fragments = ["trained for observations of shape (8,)", "gives (6,)"]
    one_line_error(cli("evaluate", "--policy", model, "--env", H), *fragments)
    one_line_error(cli("benchmark", "--policies", f"yoyo,{model}", "--env", H, "--out", tmp_path / "b"), *fragments)
    assert not (tmp_path / "b").exists()  # checked before anything ran


@pytest.mark.parametrize("out", ["/proc/x", "/sys/x", "FILE/sub"])
def test_train_out_that_cannot_be_written(cli: Any, one_line_error: Any, tmp_path: Path, out: str) -> None:
    if out.startswith("FILE"):
        (tmp_path / "FILE").write_text("a file")
        out = str(tmp_path / out)
    one_line_error(cli("train", "--timesteps", "512", "--out", out), "--out", out)


def test_benchmark_out_that_cannot_be_written_fails_before_any_episode(
    cli: Any, one_line_error: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from agents.app.benchmark import run as benchmark
    monkeypatch.setattr(benchmark, "evaluate_policy", lambda *a, **k: pytest.fail("an episode ran"))
    one_line_error(cli("benchmark", "--out", "/proc/x"), "--out /proc/x")


def test_simulate_plot_that_cannot_be_written(cli: Any, one_line_error: Any) -> None:
    one_line_error(cli("simulate", "--plot", "/proc/x/a.png"), "--plot /proc/x/a.png")


def test_simulate_writes_no_plot_unasked(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = cli("simulate", "--orbits", "0.1")
    assert result.code == 0 and json.loads(result.out)["max_roll_rad"] > 0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag", ["--json", "--plot"])
def test_evaluate_outputs_are_checked_before_the_episodes(
    cli: Any, one_line_error: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, flag: str
) -> None:
    from agents import evaluation

    monkeypatch.setattr(evaluation, "evaluate_policy", lambda *a, **k: pytest.fail("an episode ran"))
    (tmp_path / "file").write_text("a file")
    one_line_error(
        cli("evaluate", "--policy", "yoyo", flag, tmp_path / "file" / "out"), flag, "is a file, not a directory"
    )
    one_line_error(cli("evaluate", "--policy", "yoyo", flag, "/proc/x/out"), flag, "cannot write in")


def test_resume_from_a_corrupt_checkpoint_leaves_nothing_behind(
    cli: Any, one_line_error: Any, smoke_run: Path, tmp_path: Path
) -> None:
    ckpt = tmp_path / "ckpt"
    shutil.copytree(smoke_run / "checkpoints" / "step_0000002048", ckpt)
    (ckpt / "model.zip").write_bytes(b"not a zip")
    out = tmp_path / "continued"
    one_line_error(cli("train", "--resume", ckpt, "--timesteps", "8192", "--out", out), "not a plain weights file")
    assert not out.exists()


def test_broken_pipe_ends_quietly(smoke_model: Path) -> None:
    import subprocess
    import sys

    command = f"{sys.executable} -m agents.app.cli evaluate --policy yoyo --episodes 1 --env horizon_orbits=0.05"
    proc = subprocess.run(f"{command} --no-progress | head -1", shell=True, capture_output=True, text=True, check=False)
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr
    assert proc.stdout.startswith("policy")
