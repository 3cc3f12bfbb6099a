"""`tether-rl train` through the command line: the shipped config smoke-trained and evaluated."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

H = "horizon_orbits=0.5"  # the smoke model's horizon


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


def test_shipped_config_smoke_trains_and_evaluates_through_the_cli(cli: Any, tmp_path: Path) -> None:
    """The shipped config (the yoyo_finish hybrid) for a few thousand steps, then evaluate."""
    config = tmp_path / "short.yaml"
    config.write_text(f"total_timesteps: 2048\nn_envs: 4\nn_steps: 256\nbatch_size: 512\neval_every: 0\n"
                      f"checkpoint_every: 0\nenv: {{{H.replace('=', ': ')}}}\n")  # fmt: skip
    run_dir = tmp_path / "run"
    result = cli("train", "--config", config, "--out", run_dir, "--no-progress")
    assert result.code == 0, result.err
    meta = _read(run_dir / "model" / "model.json")
    assert meta["base_policy"] == "yoyo_finish" and meta["interface"]["kind"] == "target_length"
    assert _read(run_dir / "run.json")["config"]["roll_cost"] == 3.0
    out_json = tmp_path / "eval.json"
    result = cli("evaluate", "--policy", run_dir / "model", "--episodes", "2", "--env", H, "--json", out_json,
                 "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert len(_read(out_json)["episodes"]) == 2


def test_first_line_says_how_the_timesteps_are_rounded(cli: Any, tmp_path: Path, smoke_config_file: Path) -> None:
    result = cli(
        "train", "--config", smoke_config_file, "--timesteps", "1000", "--out", tmp_path / "r", "--no-progress"
    )
    assert result.code == 0, result.err
    first = result.err.splitlines()[0]
    assert (
        "training PPO to 1,024 timesteps (asked 1,000; rounded up to whole rollouts of n_steps x n_envs = 512)" in first
    )
    assert _read(tmp_path / "r" / "run.json")["timesteps_done"] == 1024


def test_help_says_timesteps_are_rounded(cli: Any) -> None:
    result = cli("train", "--help")
    assert result.code == 0 and "rounded up to whole rollouts" in " ".join(result.out.split())


def test_force_writes_into_a_non_empty_folder(cli: Any, tmp_path: Path, smoke_config_file: Path,
                                              one_line_error: Any) -> None:  # fmt: skip
    out = tmp_path / "full"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    one_line_error(
        cli("train", "--config", smoke_config_file, "--out", out), "is not empty and holds no run", "--force"
    )
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    result = cli("train", "--config", smoke_config_file, "--timesteps", "512", "--out", out, "--force", "--no-progress")
    assert result.code == 0, result.err
    assert (out / "notes.txt").read_text() == "mine" and (out / "run.json").is_file()
