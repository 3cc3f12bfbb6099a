"""Long training check (minutes): run with `python -m pytest -m slow`; CI skips it."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.config import default_config
from agents.evaluation import evaluate_policy
from agents.policies import load_policy
from agents.train import train
from baselines import ZeroPolicy
from tether_env import TetherParams


@pytest.mark.slow
def test_shipped_config_learns_to_pump_roll_down(tmp_path: Path) -> None:
    """4M steps of the shipped config: the policy damps roll and holds the tether far better than no control."""
    config = default_config().replace(total_timesteps=4_000_000, eval_every=0, checkpoint_every=0)
    result = train(config, tmp_path / "run", progress=False)
    assert not result.interrupted and result.model_dir is not None
    params = TetherParams()
    learned = evaluate_policy(load_policy(result.model_dir, params), n_episodes=100, seed=900_000)
    zero = evaluate_policy(ZeroPolicy(params), n_episodes=100, seed=900_000)
    s, z = learned.summary(), zero.summary()
    assert s["tension_violations"] == 0
    # Zero control keeps the initial libration (median ~0.1 rad roll) and length error (~50 m).
    assert s["final_roll_amplitude"] < 0.5 * z["final_roll_amplitude"]
    assert s["final_length_error"] < 0.5 * z["final_length_error"]
    assert s["mean_return"] > z["mean_return"]
