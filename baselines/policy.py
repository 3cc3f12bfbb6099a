"""Shared plumbing of the scripted policies: parameters lookup, batch shapes, SB3's ``predict``."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env import params_of


def _batch_obs(obs: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], bool]:
    arr = np.asarray(obs, dtype=np.float32)
    if arr.ndim == 1 and arr.shape == (6,):
        return arr.reshape(1, 6), True
    if arr.ndim == 2 and arr.shape[1] == 6:
        return arr, False
    raise ValueError(f"observation must have shape (6,) or (N, 6), got {arr.shape}")


class BatchedPolicy:
    """Shared plumbing: params lookup, batch shape, SB3 ``predict``."""

    def __init__(self, env: Any) -> None:
        self.env_params = params_of(env)
        self.num_envs = 0
        self._out = np.zeros(0, dtype=np.float32)

    def _ensure(self, n: int) -> None:
        if n != self.num_envs:
            self.num_envs = n
            self._out = np.zeros(n, dtype=np.float32)
            self._allocate(n)

    def _allocate(self, n: int) -> None:
        pass

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        """Forget the mode of every env (``mask=None``) or of those where ``mask`` is True."""

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        raise NotImplementedError

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """SB3-style prediction: ``(6,)`` -> actions ``(1,)``; ``(N, 6)`` -> ``(N, 1)``.

        ``episode_start`` (bool, shape ``(N,)``) resets the mode of those envs before acting.
        ``state`` is passed through (the policy keeps its own memory); ``deterministic`` is ignored.
        """
        obs, single = _batch_obs(observation)
        n = obs.shape[0]
        self._ensure(n)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=np.bool_).reshape(-1)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must have {n} entries, got shape {np.shape(episode_start)}")
            if starts.any():
                self.reset(starts)
        self._act(obs)
        actions = self._out.reshape(n, 1).copy()
        return (actions[0] if single else actions), state

    __call__ = predict
