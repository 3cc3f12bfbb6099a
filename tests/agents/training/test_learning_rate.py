"""The learning-rate half-life: the rate halves every half-life of timesteps, in a run and across a resume."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agents.learning.config import TrainConfig, default_config
from agents.learning.training.envs import learning_rate_at, learning_rate_schedule
from agents.learning.training.train import train

TINY = TrainConfig(
    total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, kickstart="none",
    eval_every=0, checkpoint_every=512, env={"horizon_orbits": 0.3}, learning_rate=1e-3,
    learning_rate_half_life=512,
)  # fmt: skip


def test_the_rate_halves_every_half_life() -> None:
    assert learning_rate_at(TINY, 0) == 1e-3
    assert learning_rate_at(TINY, 512) == pytest.approx(5e-4)
    assert learning_rate_at(TINY, 1536) == pytest.approx(1.25e-4)
    # The updates of a run of any length sum to at most learning_rate * half_life / ln 2.
    total = sum(learning_rate_at(TINY, t) for t in range(0, 100_000, 64)) * 64
    assert total <= 1e-3 * 512 / math.log(2) + 1e-3 * 64


def test_no_half_life_keeps_the_rate_constant_and_is_the_default() -> None:
    config = TINY.replace(learning_rate_half_life=0)
    assert learning_rate_schedule(config) == 1e-3 and learning_rate_at(config, 10**9) == 1e-3
    assert TrainConfig().learning_rate_half_life == 0 and default_config().learning_rate_half_life == 0


@pytest.mark.parametrize("value", [-1, 1.5, "long"])
def test_a_bad_half_life_is_refused_in_one_line(value: object) -> None:
    with pytest.raises(ValueError, match="learning_rate_half_life") as err:
        TINY.replace(learning_rate_half_life=value)
    assert "\n" not in str(err.value)


def test_sb3_schedule_gives_the_rate_of_the_models_timesteps() -> None:
    schedule = learning_rate_schedule(TINY)
    assert callable(schedule)
    # SB3's remaining-progress share 1 - t / total, past the end too (a run ends on a whole rollout).
    for t in (0, 256, 1024, 1536):
        assert schedule(1.0 - t / TINY.total_timesteps) == pytest.approx(learning_rate_at(TINY, t))


def test_the_optimizer_follows_the_decay_in_a_run_and_after_a_resume(tmp_path: Path) -> None:
    first = train(TINY, tmp_path / "run", progress=False)
    # SB3 sets the rate before each update from the timesteps collected so far: the last one at the end.
    assert first.model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(learning_rate_at(TINY, first.timesteps))
    longer = TINY.replace(total_timesteps=2048)
    resumed = train(longer, tmp_path / "run", resume=first.checkpoint_dir, progress=False)
    assert resumed.timesteps >= 2048
    lr = resumed.model.policy.optimizer.param_groups[0]["lr"]
    assert lr == pytest.approx(learning_rate_at(TINY, resumed.timesteps)) and lr < 1e-3 / 8
