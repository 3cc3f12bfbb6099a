"""Plot axes fitted to what matters: success rates near 1, the near-zero minimum tension, coinciding lines."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents import plots
from agents.evaluation import evaluate_policy
from agents.learning.policies import load_policy
from tether_env import TetherParams


def test_success_axis_is_fitted_to_high_rates() -> None:
    low, high = plots.success_axis_range([np.array([1.0, 0.96, np.nan]), np.array([1.0, 0.94])])
    assert 0.5 < low < 0.94 and high > 1.0
    assert high - low < 0.2  # the band between 0.94 and 1 fills most of the axis


def test_success_axis_ignores_a_policy_that_always_fails() -> None:
    low, high = plots.success_axis_range([np.array([0.0, 0.0]), np.array([0.95, 1.0])])
    assert 0.5 < low < 0.95 and high > 1.0
    low, high = plots.success_axis_range([np.array([0.0, 0.2, 0.4])])  # all low: the axis reaches 0
    assert low <= 0.0 and high >= 0.4


def test_tension_axis_clips_spikes_and_keeps_the_minimum() -> None:
    rng = np.random.default_rng(0)
    tension = 0.003 + 0.0005 * rng.standard_normal(1000)
    tension[[100, 500]] = 0.07  # the brake's short spikes
    tension[700] = 2e-5  # the near-slack minimum
    low, high = plots.tension_axis_range([tension])
    assert high < 0.02 and low < 2e-5 <= high
    assert high > np.percentile(tension, 99)  # ordinary tension stays in view


def test_tension_axis_without_spikes_shows_everything() -> None:
    tension = np.linspace(0.001, 0.004, 50)
    low, high = plots.tension_axis_range([tension])
    assert low <= 0.0 and high >= 0.004


def _lines_of_saved_figure(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    saved: list[Any] = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: saved.append(fig) or Path(path))
    return saved


def test_coinciding_success_lines_stay_distinct(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    params = TetherParams(horizon_orbits=0.2)
    result = evaluate_policy(load_policy("zero", params), n_episodes=4, seed=1, params=params)
    saved = _lines_of_saved_figure(monkeypatch)
    plots.plot_success_vs_amplitude({"a": result, "b": result}, tmp_path / "s.png", bins=2)
    a, b = saved[0].axes[0].get_lines()[:2]
    assert np.array_equal(a.get_ydata(), b.get_ydata(), equal_nan=True)  # the same rates...
    assert not np.array_equal(a.get_xdata(), b.get_xdata())  # ...drawn side by side
    assert a.get_marker() != b.get_marker() and a.get_linestyle() != b.get_linestyle()


def test_trajectory_plot_marks_the_lowest_tension(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    params = TetherParams(horizon_orbits=0.3)
    result = evaluate_policy(load_policy("yoyo", params), n_episodes=1, seed=3, params=params)
    saved = _lines_of_saved_figure(monkeypatch)
    plots.plot_trajectories({"yoyo": result}, tmp_path / "t.png")
    ax = saved[0].axes[3]
    lowest = float(np.min(result.trace["tension"]))
    marked = [line for line in ax.get_lines() if line.get_marker() == "v"]
    assert len(marked) == 1 and marked[0].get_ydata()[0] == pytest.approx(lowest)
    bottom, top = ax.get_ylim()
    assert bottom < lowest < top
