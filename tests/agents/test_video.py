"""Video frames painted with numpy: the tether where its (magnified) angles put it, the label, the curves."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.app.video import (
    END_MASS_RGB,
    HEIGHT,
    WIDTH,
    FramePainter,
    Trajectory,
    check_angle_scale,
    run_episode,
)
from agents.learning.policies import load_policy
from tether_env import TetherParams

PERIOD = TetherParams().orbit_period


def _trajectory(pitch: float, roll: float, steps: int = 20) -> Trajectory:
    t = np.linspace(0.0, 0.1 * PERIOD, steps + 1)
    return Trajectory(t, np.full_like(t, roll), np.full_like(t, pitch), np.linspace(990.0, 1010.0, steps + 1), False)


def _end_mass_columns(frame: np.ndarray, panel: str) -> float:
    """Mean column of the end mass's red pixels in the left (pitch) or middle (roll) panel."""
    red = np.all(frame == END_MASS_RGB, axis=-1)
    left, right = (0, WIDTH // 4) if panel == "pitch" else (WIDTH // 4, WIDTH // 2)
    cols = np.nonzero(red[HEIGHT // 5 :, left:right])[1]  # below the "angles x K" label
    assert cols.size > 10
    return float(cols.mean()) + left


def test_frame_is_an_rgb_image_of_the_env_size() -> None:
    frame = FramePainter(_trajectory(0.0, 0.0), PERIOD).frame(0)
    assert frame.shape == (HEIGHT, WIDTH, 3) and frame.dtype == np.uint8


@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_end_mass_sits_where_the_scaled_pitch_puts_it(scale: float) -> None:
    upright = FramePainter(_trajectory(0.0, 0.0), PERIOD, scale).frame(5)
    tilted = FramePainter(_trajectory(0.03, 0.0), PERIOD, scale).frame(5)
    # The pitch panel spans 2.2 units of the unit tether over its pixel width; a positive pitch swings back.
    painter = FramePainter(_trajectory(0.0, 0.0), PERIOD, scale)
    x0, _ = painter._to_pixels["plane"]([0.0], [0.0])
    x1, _ = painter._to_pixels["plane"]([1.0], [0.0])
    expected = -math.sin(scale * 0.03) * float(x1[0] - x0[0])
    shift = _end_mass_columns(tilted, "pitch") - _end_mass_columns(upright, "pitch")
    assert shift == pytest.approx(expected, abs=1.0)
    # The roll panel is untouched by pitch alone.
    assert _end_mass_columns(tilted, "roll") == pytest.approx(_end_mass_columns(upright, "roll"), abs=0.5)


def test_magnified_angles_are_labelled() -> None:
    plain = FramePainter(_trajectory(0.01, 0.01), PERIOD).frame(0)
    scaled = FramePainter(_trajectory(0.01, 0.01), PERIOD, 5.0).frame(0)
    above_tether = (slice(0, HEIGHT // 10), slice(0, WIDTH // 2))
    assert np.array_equal(plain[above_tether], np.full_like(plain[above_tether], 255))  # white
    assert np.all(scaled[above_tether] == END_MASS_RGB, axis=-1).sum() > 20  # "angles x 5", in red


def test_curves_grow_with_the_frames() -> None:
    painter = FramePainter(_trajectory(0.02, -0.01), PERIOD)
    right = slice(WIDTH // 2, WIDTH)
    first = painter.frame(1)[:, right].copy()
    last = painter.frame(20)[:, right]
    assert np.count_nonzero(np.any(last != first, axis=-1)) > 100


@pytest.mark.parametrize("bad", [0.5, 101.0, math.nan, math.inf])
def test_angle_scale_out_of_range_is_refused(bad: float) -> None:
    with pytest.raises(ValueError, match="angle scale"):
        check_angle_scale(bad)


def test_recorded_trajectory_is_the_env_episode() -> None:
    params = TetherParams(horizon_orbits=0.05)
    trajectory = run_episode(load_policy("yoyo", params), params=params, scenario="paper", seed=3)
    assert trajectory.steps == params.max_episode_steps
    assert trajectory.time[0] == 0.0 and np.all(np.diff(trajectory.time) > 0)
    assert np.all(np.isfinite(trajectory.roll)) and np.all(trajectory.length > 0)


def test_the_episode_carries_the_policys_state() -> None:
    """SB3's ``state`` goes back to the policy each step, as in evaluation (an LSTM's memory, a step limit's)."""
    seen: list[Any] = []

    class Counting:
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            seen.append(state)
            return np.zeros((1, 1), dtype=np.float32), (0 if state is None else state + 1)

    params = TetherParams(horizon_orbits=0.02)
    trajectory = run_episode(Counting(), params=params, scenario="paper", seed=3)
    assert seen == [None, *range(trajectory.steps - 1)]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--video-angle-scale", "5"], "applies to --video"),
        (["--video-angle-scale", "500", "--video", "v.mp4"], "1 to 100"),
    ],
)
def test_cli_refuses_a_bad_angle_scale(cli: Any, one_line_error: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       extra: list[str], fragment: str) -> None:  # fmt: skip
    pytest.importorskip("moviepy")
    monkeypatch.chdir(tmp_path)
    result = cli("evaluate", "--policy", "yoyo", "--episodes", "1", *extra)
    one_line_error(result, fragment)
    assert not (tmp_path / "v.mp4").exists()
