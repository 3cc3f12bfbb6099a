"""Hand-designed baselines: the note's yo-yo law, a smooth pump law and zero control.

``from baselines import YoYoPolicy, PumpPolicy, ZeroPolicy``; each takes a ``TetherLibration-v0``
env (or its vector env) and offer SB3's ``predict(obs, state, episode_start, deterministic)``.
"""

from __future__ import annotations

from baselines.law_params import LawParams, YoYoParams
from baselines.pump import PumpParams, PumpPolicy
from baselines.yoyo import LengthStrokePolicy, YoYoPolicy
from baselines.yoyo_kernel import FLOAT_MEMORY, INT_MEMORY, new_memory, record_commands, yoyo_batch
from baselines.zero import ZeroPolicy

__all__ = [
    "FLOAT_MEMORY",
    "INT_MEMORY",
    "LawParams",
    "LengthStrokePolicy",
    "PumpParams",
    "PumpPolicy",
    "YoYoParams",
    "YoYoPolicy",
    "ZeroPolicy",
    "new_memory",
    "record_commands",
    "yoyo_batch",
]
