"""`tether-rl evaluate`: metrics, JSON, plot and video of one policy."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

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


def test_evaluate_records_an_allowed_difference(cli: Any, smoke_model: Path, tmp_path: Path) -> None:
    """A horizon other than the training one only changes how the run is scored: recorded, not printed."""
    out = tmp_path / "e.json"
    result = cli("evaluate", "--policy", smoke_model, "--episodes", "1", "--env", "horizon_orbits=0.2",
                 "--no-progress", "--json", out)  # fmt: skip
    assert result.code == 0, result.err
    assert "note:" not in result.err
    assert json.loads(out.read_text())["notes"] == ["horizon_orbits=0.5 (this env: 0.2)"]


def test_evaluate_records_a_video(cli: Any, tmp_path: Path) -> None:
    pytest.importorskip("moviepy")
    video = tmp_path / "episode.mp4"
    result = cli("evaluate", "--policy", "yoyo", "--episodes", "1", "--env", "horizon_orbits=0.05", "--video", video,
                 "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert video.stat().st_size > 1_000 and video.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    assert "wrote" in result.out and "episode 0" in result.out


def test_video_without_moviepy_names_the_extra(cli: Any, one_line_error: Any, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    import builtins

    real_import = builtins.__import__

    def no_moviepy(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("moviepy"):
            raise ImportError("No module named 'moviepy'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_moviepy)
    result = cli("evaluate", "--policy", "yoyo", "--episodes", "1", "--video", tmp_path / "v.mp4")
    one_line_error(result, "--video needs moviepy", "'video' extra")
