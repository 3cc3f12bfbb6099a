"""`tether-rl train` through the command line: the shipped config smoke-trained and evaluated."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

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


def test_algo_flag_lays_the_file_over_that_algorithms_shipped_config(cli: Any, tmp_path: Path) -> None:
    """--algo: the file is laid over the algorithm's shipped config (here SAC's, end to end, from scratch), the
    flags over both; the first line names the algorithm and its rounding."""
    config = tmp_path / "quick.yaml"
    config.write_text("eval_every: 0\ncheckpoint_every: 0\n")
    result = cli("train", "--algo", "SAC", "--config", config, "--timesteps", "10", "--n-envs", "4",
                 "--out", tmp_path / "r", "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "training SAC to 12 timesteps (asked 10; rounded up to whole rollouts of train_freq x n_envs = 4)" in (
        result.err.splitlines()[0]
    )
    config = _read(tmp_path / "r" / "run.json")["config"]
    assert config["algo"] == "SAC" and config["env_id"] == "TetherLibrationCapture-v0"
    assert config["kickstart"] == "none" and config["ent_coef"] == "auto" and config["buffer_size"] == 1_000_000


@pytest.mark.parametrize(
    ("config_text", "args", "fragments"),
    [
        ("", ["--algo", "ddpg"], ["argument --algo", "unknown algo 'ddpg'", "SAC"]),
        ("algo: DQN\n", [], ["unknown algo 'DQN'"]),
        ("algo: SAC\nn_steps: 64\n", [], ["n_steps is an option of PPO, RecurrentPPO; algo SAC does not use it"]),
        ("n_steps: 64\n", ["--algo", "TQC"], ["n_steps is an option of PPO, RecurrentPPO; algo TQC"]),
        ("buffer_size: 5000\n", [], ["buffer_size is an option of SAC, TQC, CrossQ; algo PPO"]),
        ("algo: CrossQ\ntau: 0.01\n", [], ["tau is an option of SAC, TQC; algo CrossQ"]),
        ("algo: SAC\ntop_quantiles_to_drop_per_net: 3\n", [], ["top_quantiles_to_drop_per_net is an option of TQC"]),
        ("lstm_hidden_size: 32\n", [], ["lstm_hidden_size is an option of RecurrentPPO; algo PPO"]),
        ("algo: SAC\nkickstart: pump\n", [], ["kickstart 'pump' fits the policy and value of PPO and RecurrentPPO",
                                              "set kickstart: none"]),
        ("ent_coef: auto\n", [], ["ent_coef 'auto'", "PPO takes a number >= 0"]),
        ("algo: SAC\nent_coef: auto_x\n", [], ["ent_coef must be a finite number or 'auto'"]),
        ("algo: SAC\nent_coef: 0\n", [], ["ent_coef must be 'auto', 'auto_<initial value>' or a number > 0 for SAC"]),
        ("algo: SAC\nbuffer_size: 1e9\n", [], ["buffer_size must be in [n_envs, 10,000,000]"]),
        ("algo: SAC\nbatch_size: 5000\nbuffer_size: 4000\n", [], ["batch_size must be in [1, buffer_size = 4,000]"]),
        ("algo: SAC\ngradient_steps: 0\n", [], ["gradient_steps must be >= 1, or -1"]),
        ("algo: SAC\ntarget_entropy: high\n", [], ["target_entropy must be a finite number or 'auto', got 'high'"]),
        ("algo: TQC\ntop_quantiles_to_drop_per_net: 25\n", [], ["top_quantiles_to_drop_per_net must be in [0, 24]"]),
        ("algo: RecurrentPPO\nlstm_hidden_size: 0\n", [], ["lstm_hidden_size must be in [1, 4096]"]),
    ],
)
def test_bad_algorithm_settings_get_one_line(cli: Any, tmp_path: Path, one_line_error: Any, config_text: str,
                                             args: list[str], fragments: list[str]) -> None:  # fmt: skip
    config = tmp_path / "c.yaml"
    config.write_text(config_text)
    one_line_error(cli("train", "--config", config, *args, "--out", tmp_path / "r"), *fragments)
    assert not (tmp_path / "r").exists()


def test_algo_cannot_change_on_resume(cli: Any, smoke_run: Path, one_line_error: Any) -> None:
    one_line_error(cli("train", "--resume", smoke_run, "--algo", "SAC"), "--algo cannot be combined with --resume")
