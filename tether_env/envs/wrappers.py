"""Gymnasium wrappers that put the :class:`~tether_env.envs.interface.AgentInterface` between an agent and the env.

:class:`AgentInterfaceWrapper` wraps one env, :class:`VectorAgentInterface` a vector env
(either Gymnasium autoreset mode; in ``SAME_STEP`` mode the ``final_obs`` of finished
episodes become features too).  The agent's action is the interface's output u; the
command is computed from the last observation the inner env returned, so a state
estimator wrapped inside them is what the interface sees.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.vector import VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from tether_env.envs.interface import FEATURE_COUNT, AgentInterface
from tether_env.envs.interface_kernels import commands_batch, features_batch, interface_kernel_params
from tether_env.jit import specialize
from tether_env.params import params_of
from tether_env.task.spaces import check_action


class AgentInterfaceWrapper(gym.Wrapper[npt.NDArray[np.float32], npt.NDArray[np.float32], Any, Any]):
    """One env seen through an :class:`AgentInterface`: features in, target-length output out.

    ``info["command"]`` holds the env command the output became.
    """

    def __init__(self, env: gym.Env[Any, Any], interface: AgentInterface | None = None) -> None:
        super().__init__(env)
        self.interface = interface if interface is not None else AgentInterface(params_of(env))
        self.observation_space = self.interface.feature_space  # type: ignore[assignment]
        self.action_space = self.interface.action_space  # type: ignore[assignment]
        self._last_obs: npt.NDArray[np.float32] | None = None
        self._previous = np.zeros((1, 1))
        """The last command, for the interface's step limit (0 at an episode's start)."""

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = np.asarray(obs, dtype=np.float32)
        self._previous = np.zeros((1, 1))
        return self.interface.features(obs), info

    def step(self, action: Any) -> tuple[npt.NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        output = check_action(action)
        limited = self.interface.limit_step(self.interface.command(output.reshape(1, 1), self._last_obs),
                                            self._previous, self._last_obs)  # fmt: skip
        self._previous = limited
        command = limited.reshape(1).astype(np.float32)
        obs, reward, terminated, truncated, info = self.env.step(command)
        self._last_obs = np.asarray(obs, dtype=np.float32)
        info = {**info, "command": float(command[0])}
        return self.interface.features(obs), reward, terminated, truncated, info


class VectorAgentInterface(VectorWrapper):
    """A vector env seen through an :class:`AgentInterface` (see :class:`AgentInterfaceWrapper`).

    ``info["command"]`` holds the env commands the outputs became.
    """

    def __init__(self, env: VectorEnv, interface: AgentInterface | None = None) -> None:
        super().__init__(env)
        self.interface = interface if interface is not None else AgentInterface(params_of(env))
        self.single_observation_space = self.interface.feature_space
        self.single_action_space = self.interface.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._last_obs: npt.NDArray[np.float32] | None = None
        self._previous = np.zeros((self.num_envs, 1))
        """The last command per sub-env, for the interface's step limit (0 at an episode's start)."""
        self._resetting = np.zeros(self.num_envs, dtype=np.bool_)
        """Sub-envs whose next step is a NEXT_STEP autoreset (its action ignored)."""
        self._next_step = str(getattr(env, "metadata", {}).get("autoreset_mode", "")).endswith("NEXT_STEP")
        self._kernel_params = interface_kernel_params(self.interface)
        n = self.num_envs
        # The compiled entry points for the argument types the wrapper passes (see tether_env.jit.specialize).
        rows32, column = np.zeros((n, 6), dtype=np.float32), np.zeros((n, 1))
        self._commands_kernel = specialize(commands_batch, column, rows32, column, self._kernel_params, column)
        self._features_kernel = specialize(features_batch, rows32, self._kernel_params, np.zeros((n, 13), np.float32))

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        self._last_obs = np.ascontiguousarray(obs, dtype=np.float32)
        mask = None if options is None else options.get("reset_mask")
        if mask is None:
            self._previous[:] = 0.0
            self._resetting[:] = False
        else:
            self._previous[np.asarray(mask, dtype=np.bool_)] = 0.0
        return self._features(obs), info

    def step(self, actions: Any) -> tuple[npt.NDArray[np.float32], Any, Any, Any, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        output = check_action(actions, self.num_envs).reshape(self.num_envs, 1)
        limited = np.empty((self.num_envs, 1))
        self._commands_kernel(output, self._last_obs, self._previous, self._kernel_params, limited)
        commands = limited.astype(np.float32)
        obs, rewards, terminated, truncated, info = self.env.step(commands)
        self._last_obs = np.ascontiguousarray(obs, dtype=np.float32)
        ended = np.asarray(terminated, dtype=np.bool_) | np.asarray(truncated, dtype=np.bool_)
        self._previous = np.where((ended | self._resetting).reshape(-1, 1), 0.0, limited)
        self._resetting = ended if self._next_step else np.zeros(self.num_envs, dtype=np.bool_)
        info = {**info, "command": commands[:, 0].astype(np.float64), "_command": np.ones(self.num_envs, bool)}
        if "final_obs" in info:
            final = np.full(self.num_envs, None, dtype=object)
            rows = np.flatnonzero(info["_final_obs"])
            if rows.size:
                features = self._features(np.stack([info["final_obs"][i] for i in rows]))
                for k, i in enumerate(rows):
                    final[i] = features[k]
            info["final_obs"] = final
        return self._features(obs), rewards, terminated, truncated, info

    def _features(self, obs: Any) -> npt.NDArray[np.float32]:
        """The interface's features of a batch of observations (compiled; ``AgentInterface.features``'s numbers)."""
        batch = np.ascontiguousarray(obs).reshape(-1, 6)
        out = np.empty((batch.shape[0], FEATURE_COUNT), dtype=np.float32)
        if batch.dtype == np.float32:
            self._features_kernel(batch, self._kernel_params, out)
        else:  # an estimator's float64 state, say: numpy's conversion, then the compiled dispatch
            features_batch(np.asarray(batch, dtype=np.float64), self._kernel_params, out)
        return out
