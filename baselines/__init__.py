"""Hand-designed baselines: the note's yo-yo law and zero control.

``from baselines import YoYoPolicy, ZeroPolicy``; both take a ``TetherLibration-v0``
env (or its vector env) and offer SB3's ``predict(obs, state, episode_start, deterministic)``.
"""

from __future__ import annotations

from baselines.yoyo import LengthStrokePolicy, YoYoParams, YoYoPolicy, env_params
from baselines.zero import ZeroPolicy

__all__ = ["LengthStrokePolicy", "YoYoParams", "YoYoPolicy", "ZeroPolicy", "env_params"]
