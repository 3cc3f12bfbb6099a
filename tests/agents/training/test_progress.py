"""Progress of a training run: the bar ends at the timesteps the run reaches, a resume starts at its count,
and the kickstart and each validation show their own bars; nothing is drawn off a terminal."""

from __future__ import annotations

import io
import re
import sys
from pathlib import Path

import pytest

import agents.progress
from agents.learning.config import TrainConfig
from agents.learning.training.kickstart import kickstart_work
from agents.learning.training.train import timesteps_trained, train
from agents.progress import progress_bar

# Rollouts of 4 * 128 = 512 timesteps: 1500 asked for is 1536 reached.
CONFIG = TrainConfig(
    total_timesteps=1500, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, eval_every=1024, eval_episodes=2,
    checkpoint_every=1024, kickstart="pump", kickstart_steps=16, kickstart_epochs=2, env={"horizon_orbits": 0.1},
)  # fmt: skip


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, so that the bars draw into it."""

    def isatty(self) -> bool:
        return True


def _bar_counts(text: str, desc: str) -> list[tuple[float, float]]:
    """Every ``done/total`` the bar called ``desc`` drew, in order."""
    return [(float(a), float(b)) for a, b in re.findall(rf"{desc}: [^|]*\|[^|]*\| *([\d.]+)/([\d.]+) ", text)]


def _train_on_terminal(monkeypatch: pytest.MonkeyPatch, *args: object, **kwargs: object) -> str:
    terminal = _Terminal()
    # Draw at every update: tqdm otherwise redraws at most every 0.1 s, and a fast validation (erased when
    # it closes) might show no count but its first.
    monkeypatch.setattr(agents.progress, "MIN_REDRAW_S", 0.0)
    monkeypatch.setattr(sys, "stderr", terminal)
    train(*args, **kwargs)  # type: ignore[arg-type]
    monkeypatch.undo()
    return terminal.getvalue()


def test_fresh_run_bar_ends_at_the_whole_rollout_target(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = _train_on_terminal(monkeypatch, CONFIG, tmp_path / "run")
    target = timesteps_trained(CONFIG)
    assert target == 1536
    counts = _bar_counts(text, "training")
    assert counts and {total for _, total in counts} == {target}
    assert counts[0][0] == 0 and counts[-1] == (target, target)
    work = kickstart_work(CONFIG.kickstart_steps, CONFIG.kickstart_epochs)
    assert _bar_counts(text, "kickstart")[-1] == (work, work)
    validation = _bar_counts(text, "validation")
    steps = CONFIG.eval_episodes * CONFIG.params().max_episode_steps
    assert validation and {total for _, total in validation} == {steps}
    assert max(done for done, _ in validation) > 0


def test_resumed_run_bar_starts_at_the_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = train(CONFIG.replace(total_timesteps=1024), tmp_path / "run", progress=False)
    later = CONFIG.replace(total_timesteps=2500)
    text = _train_on_terminal(monkeypatch, later, tmp_path / "more", resume=first.model_dir)
    target = timesteps_trained(later, 1024)
    assert target == 1024 + 3 * 512
    counts = _bar_counts(text, "training")
    assert counts[0] == (1024, target) and counts[-1] == (target, target)
    assert "kickstart" not in text  # a resume keeps the trained weights


def test_no_bars_off_a_terminal_or_when_turned_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert progress_bar(True, 10, "x") == (None, None)
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert progress_bar(False, 10, "x") == (None, None)
    bar, update = progress_bar(True, 10, "x", initial=4)
    assert bar.total == 10 and bar.n == 4 and update is not None
    bar.close()
