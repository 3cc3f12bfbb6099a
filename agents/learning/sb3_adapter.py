"""A Stable-Baselines3 ``VecEnv`` over a Gymnasium vector env: the API translated, nothing added.

SB3 cannot take a Gymnasium ``VectorEnv``.  :class:`SB3VecEnvAdapter` drives one that
resets finished sub-envs within the step (``AutoresetMode.SAME_STEP``, e.g.
:class:`~tether_env.TetherLibrationVectorEnv` built with that mode, wrapped or not) and
speaks SB3's protocol, as SB3's own ``DummyVecEnv`` does: ``dones`` merges terminated
and truncated; ``info["TimeLimit.truncated"]`` marks episodes cut by truncation only
(SB3 bootstraps those, not terminations); ``info["terminal_observation"]`` holds the last
observation of a finished episode; ``info["episode"]`` holds the episode's return and
length (the sum of the rewards passed on).  Objectives, observation features and
normalization are wrappers of their own, inside (Gymnasium) or outside (SB3) the adapter.

Each sub-env's info dict also holds the vector env's own entries for it (``infos="all"``, the
default), or nothing else (``infos="sb3"``: SB3's learning reads only the entries above, and
unpacking a few dozen entries for each of a few dozen sub-envs costs more, per step, than the
physics; the training env is built so).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

INFOS = ("all", "sb3")
"""What each sub-env's info dict holds besides SB3's entries: the vector env's entries, or nothing."""


class SB3VecEnvAdapter(VecEnv):
    """SB3 view of a ``SAME_STEP`` Gymnasium vector env (see the module docs)."""

    def __init__(self, env: VectorEnv, infos: str = "all") -> None:
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"the SB3 adapter needs a vector env in AutoresetMode.SAME_STEP, got {mode!r}")
        if infos not in INFOS:
            raise ValueError(f"infos must be one of {INFOS}, got {infos!r}")
        self.env = env
        self._all_infos = infos == "all"
        self.render_mode = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: npt.NDArray[Any] = np.zeros((env.num_envs, 1))
        self._returns = np.zeros(env.num_envs)
        self._lengths = np.zeros(env.num_envs, dtype=np.int64)

    def reset(self) -> VecEnvObs:
        seeds = self._seeds
        seed: list[int | None] | None = None if all(s is None for s in seeds) else list(seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        self.reset_infos = self._rows(info)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        dones = np.asarray(terminated | truncated, dtype=np.bool_)
        infos = self._rows(info)
        self._returns += reward
        self._lengths += 1
        finished = np.flatnonzero(dones).tolist()
        final_info = info.get("final_info", {}) if self._all_infos else {}
        for i in finished:  # the finished step's entries win
            infos[i].update({k: _item(v[i]) for k, v in final_info.items() if not k.startswith("_")})
        cut = np.asarray(truncated, dtype=np.bool_) & ~np.asarray(terminated, dtype=np.bool_)
        for info_i, cut_i in zip(infos, cut.tolist(), strict=True):
            info_i["TimeLimit.truncated"] = cut_i
        for i in finished:
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": 0.0}
            self._returns[i] = 0.0
            self._lengths[i] = 0
        return obs, np.asarray(reward, dtype=np.float32), dones, infos

    def _rows(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        return _rows(info, self.num_envs) if self._all_infos else [{} for _ in range(self.num_envs)]

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [None for _ in self._indices(indices)]
        value = getattr(self.env.unwrapped, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError("the batched env shares one set of attributes; set them at construction")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"env_method({method_name!r}) is not supported by the batched env")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)


def _rows(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """Each sub-env's entries of a vector info dict (the scalars as Python numbers), built column by column."""
    keys = [k for k in info if not k.startswith("_") and k not in ("final_obs", "final_info")]
    columns = [_column(info[k], n) for k in keys]
    if not keys:
        return [{} for _ in range(n)]
    return [dict(zip(keys, values, strict=True)) for values in zip(*columns, strict=True)]


def _column(values: Any, n: int) -> list[Any]:
    """``[_item(values[i]) for i in range(n)]``, in one call for a numeric vector (``tolist`` gives the same
    Python numbers as ``item``)."""
    if isinstance(values, np.ndarray) and values.ndim == 1 and values.dtype != object:
        return values[:n].tolist()
    return [_item(values[i]) for i in range(n)]


def _item(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value
