"""Shared plumbing of every policy: Stable-Baselines3's ``predict`` written once, and the scripted policies'
parameters lookup and batch buffers.

:class:`SB3Policy` holds SB3's ``predict(observation, state=None, episode_start=None, deterministic=True)``
preamble (observation check and batching, ``episode_start`` check, the float32 ``(N, 1)`` / ``(1,)`` return
shape) around one method a policy writes, :meth:`SB3Policy.act`, on a batch.  The scripted laws
(:class:`BatchedPolicy`), the MPC policy (``baselines.optimal.MPCPolicy``) and the learned policies
(``agents.learning.policies``) all use it: this is the lowest layer they all import.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env import params_of

Observations = npt.NDArray[Any]
"""A batch (N, 6) of observations, as :meth:`SB3Policy.act` gets them."""
Starts = npt.NDArray[np.bool_] | None
"""Which of the N envs start an episode with this observation (None: none said)."""
Acted = tuple[npt.ArrayLike, Any]
"""What :meth:`SB3Policy.act` returns: the env actions, (N,) or (N, 1), and SB3's ``state``."""


def batch_observation(
    observation: npt.ArrayLike, dtype: type[np.floating[Any]] = np.float32
) -> tuple[npt.NDArray[Any], bool]:
    """An observation (6,) or a batch (N, 6) as a batch of ``dtype``, and whether it was a single one
    (ValueError for any other shape)."""
    arr = np.asarray(observation, dtype=dtype)
    if arr.ndim == 1 and arr.shape == (6,):
        return arr.reshape(1, 6), True
    if arr.ndim == 2 and arr.shape[1] == 6:
        return arr, False
    raise ValueError(f"observation must have shape (6,) or (N, 6), got {arr.shape}")


def episode_starts(episode_start: npt.ArrayLike | None, n: int) -> npt.NDArray[np.bool_] | None:
    """SB3's ``episode_start`` as bools of shape (n,), or None (ValueError for another count)."""
    if episode_start is None:
        return None
    starts = np.asarray(episode_start, dtype=np.bool_).reshape(-1)
    if starts.shape != (n,):
        raise ValueError(f"episode_start must have {n} entries, got shape {np.shape(episode_start)}")
    return starts


class SB3Policy:
    """Stable-Baselines3's ``predict`` around :meth:`act` (see the module docs)."""

    observation_dtype: type[np.floating[Any]] = np.float32
    """What the observation is read as before :meth:`act` sees it."""

    def act(self, observation: Observations, state: Any, episode_start: Starts, deterministic: bool) -> Acted:
        """The env actions of a batch (N, 6) of observations, shape (N,) or (N, 1), and the new ``state``;
        ``episode_start``: None, or which of the N envs start an episode with this observation."""
        raise NotImplementedError

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """SB3-style prediction: ``(6,)`` -> actions ``(1,)``; ``(N, 6)`` -> ``(N, 1)``, float32."""
        obs, single = batch_observation(observation, self.observation_dtype)
        n = obs.shape[0]
        actions, state = self.act(obs, state, episode_starts(episode_start, n), deterministic)
        out = np.asarray(actions, dtype=np.float32).reshape(n, 1)
        return (out[0] if single else out), state

    __call__ = predict


class BatchedPolicy(SB3Policy):
    """A scripted law over a batch: params lookup, per-env buffers, ``episode_start`` resets.

    ``episode_start`` resets the mode of those envs before acting; ``state`` is passed through (the policy
    keeps its own memory); ``deterministic`` is ignored.
    """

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

    def act(self, observation: Observations, state: Any, episode_start: Starts, deterministic: bool) -> Acted:
        self._ensure(observation.shape[0])
        if episode_start is not None and episode_start.any():
            self.reset(episode_start)
        self._act(observation)
        return self._out.copy(), state
