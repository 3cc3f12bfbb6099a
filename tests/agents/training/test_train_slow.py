"""Long training check (minutes): run with `python -m pytest -m slow`; CI skips it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.evaluation import evaluate_policy
from agents.learning.config import default_config, load_config
from agents.learning.hybrid import YoYoFinisher
from agents.learning.policies import load_policy
from agents.learning.training import train
from tether_env import TetherParams
from tether_env.envs.interface import AgentInterface


class _IdleAgentHybrid:
    """The hybrid with an agent that never commands anything: the yo-yo law only finishes
    the episodes that start at or below its roll barrier."""

    def __init__(self, params: TetherParams) -> None:
        self.finisher = YoYoFinisher(AgentInterface(params))

    def predict(
        self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        idle = np.zeros((np.asarray(obs).reshape(-1, 6).shape[0], 1))
        return self.finisher.combine(obs, idle, episode_start).astype(np.float32), state


@pytest.mark.slow
def test_shipped_config_learns_the_roll_pump_down(tmp_path: Path) -> None:
    """The shipped config (2M steps): the agent pumps roll down to the law's barrier in nearly every
    validation episode, without a slack tether; idle, it would in almost none."""
    result = train(default_config(), tmp_path / "run", progress=False)
    assert not result.interrupted and result.model_dir is not None
    params = TetherParams()
    learned = evaluate_policy(load_policy(result.model_dir, params), n_episodes=100, seed=900_000).summary()
    idle = evaluate_policy(_IdleAgentHybrid(params), n_episodes=100, seed=900_000).summary()
    assert learned["tension_violations"] == 0
    assert learned["success_rate"] >= 0.9
    assert idle["success_rate"] <= 0.1


@pytest.mark.slow
def test_e2e_config_meets_the_goal_on_validation(tmp_path: Path) -> None:
    """`agents/configs/ppo_e2e.yaml` (2M steps): its validation-best model captures at least as many
    validation episodes as the yo-yo law, in at most 0.7x the law's median, with no slack tether."""
    config = load_config(Path(__file__).parents[3] / "agents" / "configs" / "ppo_e2e.yaml")
    result = train(config, tmp_path / "run", progress=False)
    assert not result.interrupted
    params = TetherParams()
    best = evaluate_policy(load_policy(tmp_path / "run" / "best_model", params), n_episodes=100, seed=900_000)
    law = evaluate_policy(load_policy("yoyo", params), n_episodes=100, seed=900_000).summary()
    summary = best.summary()
    assert summary["tension_violations"] == 0
    assert summary["success_rate"] >= law["success_rate"]
    assert summary["capture_time_orbits"]["median"] <= 0.7 * law["capture_time_orbits"]["median"]
