"""PPO training on the batched env: the env stack, the run record, the callbacks, the loop."""

from __future__ import annotations

from agents.learning.training.envs import make_model, make_training_env, wrap_normalization
from agents.learning.training.train import TrainResult, check_run, default_run_dir_for, resume_config, train

__all__ = [
    "TrainResult",
    "check_run",
    "default_run_dir_for",
    "make_model",
    "make_training_env",
    "resume_config",
    "train",
    "wrap_normalization",
]
