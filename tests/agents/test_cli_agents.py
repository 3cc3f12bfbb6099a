"""`tether-rl evaluate` and `benchmark` through the command line, and every user error as one line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from agents import benchmark as benchmark_module
from agents import policies
from agents.evaluation import PartialEvaluation

H = "horizon_orbits=0.5"  # the smoke model's horizon


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


def test_evaluate_a_trained_model(cli: Any, smoke_model: Path, tmp_path: Path) -> None:
    out_json, out_png = tmp_path / "eval.json", tmp_path / "episode.png"
    result = cli("evaluate", "--policy", smoke_model, "--episodes", "3", "--seed", "5", "--env", H,
                 "--json", out_json, "--plot", out_png, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "success rate" in result.out and "capture time median (orbits)" in result.out
    data = _read(out_json)
    assert data["n_episodes"] == 3 and data["seed"] == 5 and data["partial"] is False
    assert len(data["episodes"]) == 3 and "initial_state" in data["episodes"][0]
    assert data["policy_spec"] == str(smoke_model)
    assert out_png.stat().st_size > 10_000


def test_evaluate_yoyo_with_progress_bar(cli: Any) -> None:
    result = cli("evaluate", "--policy", "yoyo", "--episodes", "2", "--env", "horizon_orbits=0.2")
    assert result.code == 0, result.err
    assert "yoyo" in result.out
    assert "Traceback" not in result.err


def test_evaluate_notes_an_allowed_difference(cli: Any, smoke_model: Path) -> None:
    result = cli("evaluate", "--policy", smoke_model, "--episodes", "1", "--env", "horizon_orbits=0.2",
                 "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "note:" in result.err and "horizon_orbits=0.5 (this env: 0.2)" in result.err


def test_benchmark_with_a_smoke_model(cli: Any, smoke_model: Path, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", f"yoyo,zero,{smoke_model}", "--episodes", "3", "--env", H,
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert {p.name for p in out.iterdir()} == {
        "results.json", "summary.md", "capture_times.png", "success_vs_amplitude.png", "example_trajectory.png"
    }  # fmt: skip
    data = _read(out / "results.json")
    label = "smoke/model"
    assert list(data["policies"]) == ["yoyo", "zero", label]
    assert data["benchmark"]["episodes"] == 3 and data["benchmark"]["partial"] is False
    assert data["benchmark"]["command"].startswith("tether-rl benchmark --policies")
    keys = {"success_rate", "capture_time_orbits", "tension_violations", "min_tension", "final_roll_amplitude",
            "final_pitch_amplitude", "final_length_error", "tether_travel_m", "episodes"}  # fmt: skip
    initial = None
    for entry in data["policies"].values():
        assert keys <= set(entry)
        assert set(entry["capture_time_orbits"]) == {"median", "p90", "mean"}
        states = [e["initial_state"] for e in entry["episodes"]]
        assert len(states) == 3
        initial = initial or states
        assert states == initial  # every policy gets the same initial conditions
    assert data["policies"][label]["model"]["timesteps"] == 4096
    assert set(data["comparison_vs_yoyo"]) == {"yoyo", "zero", label}
    summary = (out / "summary.md").read_text()
    assert "| policy | success |" in summary and "median vs yo-yo" in summary
    assert f"**{label}** against the yo-yo law" in summary
    assert "Traceback" not in result.err
    for png in out.glob("*.png"):
        assert png.stat().st_size > 10_000


def test_benchmark_default_needs_the_shipped_model(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                   one_line_error: Any) -> None:  # fmt: skip
    monkeypatch.setattr(policies, "SHIPPED_MODEL_DIR", tmp_path / "missing")
    result = cli("benchmark", "--episodes", "2", "--out", tmp_path / "b", "--no-progress")
    one_line_error(result, "shipped PPO model is missing", "tether-rl train", "--policies yoyo,zero")
    assert not (tmp_path / "b").exists()  # nothing ran


def test_benchmark_ctrl_c_writes_partial_results(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = benchmark_module.evaluate_policy

    def interrupted_second(policy: Any, **kwargs: Any) -> Any:
        if kwargs["policy_name"] == "zero":
            done = real(policy, **{**kwargs, "n_episodes": 1})
            raise PartialEvaluation(done)
        return real(policy, **kwargs)

    monkeypatch.setattr(benchmark_module, "evaluate_policy", interrupted_second)
    out = tmp_path / "b"
    result = cli("benchmark", "--policies", "yoyo,zero", "--episodes", "2", "--env", "horizon_orbits=0.2",
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 130
    assert "Traceback" not in result.err and "partial results" in result.err
    data = _read(out / "results.json")
    assert data["benchmark"]["partial"] is True
    assert data["policies"]["yoyo"]["n_episodes"] == 2 and data["policies"]["zero"]["n_episodes"] == 1
    assert "Partial results" in (out / "summary.md").read_text()


# -- user errors: one clear line, exit status 2, no traceback ----------------------------------------


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["evaluate", "--policy", "yoyoo"], ["unknown policy 'yoyoo'"]),
        (["evaluate", "--policy", "/no/such/model.zip"], ["model not found: /no/such/model.zip"]),
        (["evaluate", "--episodes", "0"], ["--episodes", "must be a positive integer, got '0'"]),
        (["evaluate", "--episodes", "-3"], ["--episodes", "must be a positive integer"]),
        (["evaluate", "--episodes", "nan"], ["--episodes", "must be a finite number, got 'nan'"]),
        (["evaluate", "--episodes", "2.5"], ["--episodes", "must be a positive integer"]),
        (["evaluate", "--episodes", "lots"], ["--episodes", "not a number: 'lots'"]),
        (["evaluate", "--seed", "-1"], ["--seed", "must be a non-negative integer"]),
        (["evaluate", "--scenario", "moon"], ["--scenario", "invalid choice: 'moon'"]),
        (["evaluate", "--env", "bogus=1"], ["unknown env parameter 'bogus'"]),
        (["evaluate", "--env", "control_interval"], ["expected NAME=VALUE"]),
        (["evaluate", "--env", "control_interval=-1"], ["--env", "control_interval must be > 0"]),
        (["evaluate", "--env", "control_interval=inf"], ["must be a finite number"]),
        (["benchmark", "--policies", "yoyo,foo"], ["unknown policy 'foo'"]),
        (["benchmark", "--policies", "yoyo,,zero"], ["comma-separated list"]),
        (["benchmark", "--episodes", "0"], ["--episodes", "must be a positive integer"]),
        (["train", "--timesteps", "0"], ["--timesteps", "must be a positive integer"]),
        (["train", "--n-envs", "-2"], ["--n-envs", "must be a positive integer"]),
        (["train", "--config", "/no/such.yaml"], ["config file not found: /no/such.yaml"]),
        (["train", "--resume", "/no/such/checkpoint"], ["model not found"]),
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
        fragments = ["not a readable Stable-Baselines3 PPO model"]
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


def test_shipped_config_smoke_trains_and_evaluates_through_the_cli(cli: Any, tmp_path: Path) -> None:
    """The shipped config (the yoyo_finish hybrid) for a few thousand steps, then evaluate."""
    config = tmp_path / "short.yaml"
    config.write_text(f"total_timesteps: 2048\nn_envs: 4\nn_steps: 256\nbatch_size: 512\neval_every: 0\n"
                      f"checkpoint_every: 0\nenv: {{{H.replace('=', ': ')}}}\n")  # fmt: skip
    run_dir = tmp_path / "run"
    result = cli("train", "--config", config, "--out", run_dir, "--no-progress")
    assert result.code == 0, result.err
    meta = _read(run_dir / "model" / "model.json")
    assert meta["base_policy"] == "yoyo_finish" and meta["action_map"] == "target_length"
    assert _read(run_dir / "run.json")["config"]["roll_cost"] == 3.0
    out_json = tmp_path / "eval.json"
    result = cli("evaluate", "--policy", run_dir / "model", "--episodes", "2", "--env", H, "--json", out_json,
                 "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert len(_read(out_json)["episodes"]) == 2
