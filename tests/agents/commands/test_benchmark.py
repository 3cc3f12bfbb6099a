"""`tether-rl benchmark`: every policy on the same initial conditions, partial results on Ctrl-C."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from agents.app.benchmark import run as benchmark_module
from agents.evaluation import PartialEvaluation
from agents.learning import policies

H = "horizon_orbits=0.5"  # the smoke model's horizon


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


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
    monkeypatch.setattr(policies, "MODELS_DIR", tmp_path / "missing")
    result = cli("benchmark", "--episodes", "2", "--out", tmp_path / "b", "--no-progress")
    one_line_error(result, "shipped ppo model is missing", "tether-rl train", "--policies yoyo,zero")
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
