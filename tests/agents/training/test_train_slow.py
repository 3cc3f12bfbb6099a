"""Long training check (minutes): run with `python -m pytest -m slow`; CI skips it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.config import default_config
from agents.evaluation import evaluate_policy
from agents.hybrid import YoYoFinisher
from agents.policies import load_policy
from agents.training import train
from tether_env import TetherParams
from tether_env.interface import AgentInterface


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
    """8M steps of the shipped config: the agent pumps roll down to the law's barrier in
    nearly every validation episode, without a slack tether; idle, it would in almost none."""
    config = default_config().replace(total_timesteps=8_000_000, eval_every=0, checkpoint_every=0)
    result = train(config, tmp_path / "run", progress=False)
    assert not result.interrupted and result.model_dir is not None
    params = TetherParams()
    learned = evaluate_policy(load_policy(result.model_dir, params), n_episodes=100, seed=900_000).summary()
    idle = evaluate_policy(_IdleAgentHybrid(params), n_episodes=100, seed=900_000).summary()
    assert learned["tension_violations"] == 0
    assert learned["success_rate"] >= 0.9
    assert idle["success_rate"] <= 0.1
