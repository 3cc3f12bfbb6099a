"""The zero-control reference: the tether is never reeled (action 0, Lddot = 0)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.policy import BatchedPolicy


class ZeroPolicy(BatchedPolicy):
    """No reeling: always the action 0 (Lddot = 0).  Same ``predict`` interface as :class:`YoYoPolicy`.

    ``ZeroPolicy(env)`` accepts the same envs (or a :class:`~tether_env.TetherParams`).
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        """Nothing to forget."""

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        self._out[:] = 0.0
