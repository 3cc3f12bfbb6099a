"""`tether-rl robustness` and `tether-rl benchmark --observation measured`: sensing on the command line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from agents.app.robustness import run as robustness_module
from agents.evaluation import PartialEvaluation

H = "horizon_orbits=0.2"  # 129 steps: the runs only have to go through the machinery


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


def test_benchmark_on_measured_angles_records_the_sensor(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", "yoyo,zero", "--episodes", "2", "--env", H, "--observation", "measured",
                 "--angle-noise", "1e-3", "--length-noise", "0.1", "--estimator", "difference", "--out", out,
                 "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    sensing = _read(out / "results.json")["benchmark"]["sensing"]
    assert sensing["observation_mode"] == "measured" and sensing["estimator"] == "difference"
    assert sensing["sensor"]["angle_noise_std"] == 1e-3 and sensing["sensor"]["length_noise_std"] == 0.1
    assert "Observation: difference, angle noise 0.001 rad, length_noise_std 0.1" in (out / "summary.md").read_text()
    exact = tmp_path / "exact"
    assert cli("benchmark", "--policies", "yoyo", "--episodes", "2", "--env", H, "--out", exact,
               "--no-progress").code == 0  # fmt: skip
    assert _read(exact / "results.json")["benchmark"]["sensing"] == {
        "observation_mode": "state", "estimator": None, "sensor": None,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("--angle-noise", "1e-3"), ("--angle-noise needs --observation measured",)),
        (("--estimator", "kalman", "--angle-bias", "0.1"), ("--estimator, --angle-bias need --observation measured",)),
        (("--observation", "measured", "--angle-noise=-1e-3"), ("--angle-noise", "must be >= 0")),
        (("--observation", "measured", "--reel-rate-noise", "nan"), ("--reel-rate-noise", "must be finite")),
        (("--observation", "sometimes"), ("--observation", "invalid choice")),
        (("--observation", "measured", "--env", "tether_model=elastic"), ("model the rigid tether only",)),
    ],
)
def test_bad_sensing_options_get_one_line_before_any_episode(
    cli: Any, one_line_error: Any, tmp_path: Path, args: tuple[str, ...], fragments: tuple[str, ...]
) -> None:
    result = cli("benchmark", "--policies", "yoyo", "--episodes", "2", "--out", tmp_path / "b", *args)
    one_line_error(result, *fragments)
    assert not (tmp_path / "b").exists()


def test_robustness_sweep_writes_results_table_and_plot(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "rb"
    result = cli("robustness", "--policies", "yoyo,zero", "--noise", "0,1e-3", "--episodes", "2", "--env", H,
                 "--angle-quantization", "1e-4", "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert {p.name for p in out.iterdir()} == {"results.json", "robustness.md", "robustness.png"}
    data = _read(out / "results.json")
    runs = data["runs"]
    # per policy: the exact state, then each estimator at each noise level
    assert [(r["policy"], r["estimator"], r["angle_noise_std"]) for r in runs[:5]] == [
        ("yoyo", "exact", None), ("yoyo", "kalman", 0.0), ("yoyo", "kalman", 1e-3),
        ("yoyo", "difference", 0.0), ("yoyo", "difference", 1e-3),
    ]  # fmt: skip
    assert len(runs) == 10 and data["robustness"]["sensor"]["angle_quantization"] == 1e-4
    assert set(data["break_points"]) == {"yoyo", "zero"}
    table = (out / "robustness.md").read_text()
    assert "| yoyo | kalman |" in table and "| 0.001 rad |" in table and "angle_quantization" in table
    assert (out / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_break_points_name_the_first_level_below_90_percent() -> None:
    runs = [{"policy": "p", "estimator": "kalman", "angle_noise_std": n, "success_rate": s}
            for n, s in ((0.0, 1.0), (1e-3, 0.95), (3e-3, 0.85), (1e-2, 0.92))]  # fmt: skip
    assert robustness_module.break_points(runs) == {"p": {"kalman": {"below_90": 3e-3, "last_at_or_above_90": 1e-3}}}


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("--noise=0,-1e-3",), ("--noise", "must be >= 0")),
        (("--noise", "0,nan"), ("--noise", "must be finite")),
        (("--estimators", "kalman,psychic"), ("--estimators", "unknown estimators")),
        (("--policies", "yoyo,nonesuch"), ("unknown policy 'nonesuch'",)),
        (("--angle-bias-std=-1",), ("--angle-bias-std", "must be >= 0")),
        (("--env", "tether_model=elastic"), ("model the rigid tether only", "tether_model=elastic")),
    ],
)
def test_robustness_bad_input_gets_one_line_before_any_episode(
    cli: Any, one_line_error: Any, tmp_path: Path, args: tuple[str, ...], fragments: tuple[str, ...]
) -> None:
    result = cli("robustness", "--episodes", "2", "--out", tmp_path / "rb", *args)
    one_line_error(result, *fragments)
    assert not (tmp_path / "rb").exists()


def test_ctrl_c_writes_the_finished_runs(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = robustness_module.evaluate_policy
    calls = {"n": 0}

    def interrupted_second(*args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == 2:
            result = real(*args, **kwargs)
            raise PartialEvaluation(result)
        return real(*args, **kwargs)

    monkeypatch.setattr(robustness_module, "evaluate_policy", interrupted_second)
    out = tmp_path / "rb"
    result = cli("robustness", "--policies", "zero", "--noise", "0,1e-3", "--episodes", "2", "--env", H,
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 130 and "1 finished runs written" in result.err
    data = _read(out / "results.json")
    assert data["robustness"]["partial"] is True and len(data["runs"]) == 1
    assert "Partial results" in (out / "robustness.md").read_text()
