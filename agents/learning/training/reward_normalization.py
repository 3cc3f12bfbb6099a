"""SB3's ``VecNormalize`` of the rewards with a leaner step: the same statistics and rewards, fewer calls.

:class:`RewardNormalize` is SB3's ``VecNormalize`` (same attributes, same statistics, same saving and loading),
whose ``step_wait``, when only rewards are normalized, does what SB3's does with less around it: the
running statistics of the discounted return are updated with numpy's own reductions as ``np.mean`` and
``np.var`` apply them (pairwise sums, the same divisions) without their generic wrappers, and only finished
sub-envs are visited for their terminal observations.  Observation normalization, or observations that are
not one array (a ``Box`` space), take SB3's own ``step_wait``.
``tests/agents/training/test_training_equivalence.py`` checks rewards and statistics against SB3's
``VecNormalize`` bit for bit.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn


def update_running_stats(stats: RunningMeanStd, batch: np.ndarray) -> None:
    """``stats.update(batch)`` for a 1-D float batch: ``np.mean`` and ``np.var`` over axis 0 as numpy computes
    them (``numpy._core._methods``: the sum by ``add.reduce``, the mean kept with its axis for the
    deviations), then SB3's parallel-moments update."""
    count = batch.shape[0]
    mean = np.add.reduce(batch, axis=0) / count
    deviation = batch - np.add.reduce(batch, axis=0, keepdims=True) / count
    np.multiply(deviation, deviation, out=deviation)
    var = np.add.reduce(deviation, axis=0) / count
    stats.update_from_moments(mean, var, count)


class RewardNormalize(VecNormalize):
    """SB3's ``VecNormalize`` with a leaner ``step_wait`` for reward normalization (see the module docs)."""

    def step_wait(self) -> VecEnvStepReturn:
        if self.norm_obs or not isinstance(self.observation_space, spaces.Box):
            return super().step_wait()
        obs, rewards, dones, infos = self.venv.step_wait()
        assert isinstance(obs, np.ndarray)  # a Box space's
        self.old_obs = obs
        self.old_reward = rewards
        obs = self.normalize_obs(obs)  # a copy (observations are not normalized)
        if self.training:
            self.returns = self.returns * self.gamma + rewards
            update_running_stats(self.ret_rms, self.returns)
        rewards = self.normalize_reward(rewards)
        for idx in np.flatnonzero(dones).tolist():
            if "terminal_observation" in infos[idx]:
                infos[idx]["terminal_observation"] = self.normalize_obs(infos[idx]["terminal_observation"])
        self.returns[dones] = 0
        return obs, rewards, dones, infos
