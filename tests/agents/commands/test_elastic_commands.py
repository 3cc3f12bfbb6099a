"""The commands on the elastic tether: ``--env tether_model=elastic`` (benchmark, evaluate), and training on it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

H = "horizon_orbits=0.5"


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    ("env", "fragments"),
    [
        ("tether_model=springy", ["--env", "tether_model must be one of ('rigid', 'elastic'), got 'springy'"]),
        ("reel_jerk_limit=1e-3", ["--env", "reel_jerk_limit applies to the elastic tether only"]),
        ("axial_stiffness=lots", ["axial_stiffness must be a number, got 'lots'"]),
    ],
)
def test_bad_tether_overrides_are_one_line_errors(cli: Any, one_line_error: Any, tmp_path: Path, env: str,
                                                  fragments: list[str]) -> None:  # fmt: skip
    one_line_error(cli("benchmark", "--policies", "yoyo", "--env", env, "--out", tmp_path / "b"), *fragments)
    assert not (tmp_path / "b").exists()


def test_benchmark_on_the_elastic_tether(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--env", "tether_model=elastic", "--env", "horizon_orbits=2", "--policies",
                 "yoyo,yoyo_unlimited,ppo", "--episodes", "3", "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "note: ppo was trained with tether_model='rigid' (this env: 'elastic')" in result.err
    data = _read(out / "results.json")
    assert data["benchmark"]["env_params"]["tether_model"] == "elastic"
    policies = data["policies"]
    # The note's law loses tension at its first stroke; with the stretch limits it stays taut.
    assert policies["yoyo_unlimited"]["tension_violations"] == 3
    assert policies["yoyo"]["tension_violations"] == 0 and policies["yoyo"]["min_tension"] > 0
    assert set(policies["yoyo"]["episodes"][0]["initial_state"]) >= {"reel_length", "reel_rate"}
    assert "Tether: elastic" in (out / "summary.md").read_text()


def test_train_on_the_elastic_tether_and_evaluate_on_both(cli: Any, tmp_path: Path) -> None:
    config = tmp_path / "elastic.yaml"
    config.write_text("total_timesteps: 1024\nn_envs: 4\nn_steps: 256\nbatch_size: 512\neval_every: 0\n"
                      f"checkpoint_every: 0\nenv: {{tether_model: elastic, {H.replace('=', ': ')}}}\n")  # fmt: skip
    run_dir = tmp_path / "run"
    result = cli("train", "--config", config, "--out", run_dir, "--no-progress")
    assert result.code == 0, result.err
    meta = _read(run_dir / "model" / "model.json")
    assert meta["env_params"]["tether_model"] == "elastic" and meta["base_policy"] == "yoyo_finish"
    for env, note in (("tether_model=elastic", False), ("tether_model=rigid", True)):
        out_json = tmp_path / f"{env}.json"
        result = cli("evaluate", "--policy", run_dir / "model", "--episodes", "2", "--env", H, "--env", env,
                     "--json", out_json, "--no-progress")  # fmt: skip
        assert result.code == 0, result.err
        assert ("tether_model='elastic' (this env: 'rigid')" in result.err) == note
        assert len(_read(out_json)["episodes"]) == 2
