"""The state observation, estimated from measurements: every state policy on measured angles.

:func:`EstimatedState` wraps a ``TetherLibration-v0`` env in ``observation_mode="measured"``
(single: :class:`EstimatedStateWrapper`; vector, either autoreset mode:
:class:`VectorEstimatedState`) and returns, in place of the measured observation, the env's
6-value state observation with the state estimated by
:class:`~tether_env.sensing.kalman.LibrationFilter` (``estimator="kalman"``: the extended Kalman filter
on Eqs. 1-3) or :class:`~tether_env.sensing.difference.DifferenceEstimator`
(``estimator="difference"``: 60-s least-squares slopes of the angle readings).  Its observation
space is the state observation's, so the yo-yo law, the shipped PPO or any user's state policy runs
unchanged on top of it.

The estimator is told the length acceleration the env applies over each step: before the action is
passed on, it is turned into the env's length law ``Lddot = gain L + offset``
(:func:`~tether_env.sensing.kalman.length_accel_law`), which is why the wrapper must sit directly on the
measured env (gym.make's own wrappers, which leave actions alone, may lie between).  It starts each
episode from the env's readings alone, ``info["measurement_history"]`` (the readings before t = 0)
and the first reading, and never looks at the true state.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from tether_env.params import TetherParams
from tether_env.sensing.difference import DifferenceEstimator
from tether_env.sensing.kalman import LibrationFilter, length_accel_law
from tether_env.sensing.sensors import SensorParams, observation_to_measurement
from tether_env.task.spaces import action_space, check_action, observation_space

ESTIMATORS = ("kalman", "difference")
"""The ``estimator`` names: the extended Kalman filter, and finite-difference rates."""

Estimator = LibrationFilter | DifferenceEstimator


def make_estimator(
    estimator: str, params: TetherParams, sensor: SensorParams, num_envs: int, **options: Any
) -> Estimator:
    """The estimator named ``estimator`` for ``num_envs`` sub-envs; ``options`` go to its constructor
    (for the filter e.g. ``model="linear"``, ``angle_accel_noise``; for differences ``window``)."""
    if estimator == "kalman":
        return LibrationFilter(params, sensor, num_envs, **options)
    if estimator == "difference":
        return DifferenceEstimator(params, sensor, num_envs, **options)
    raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")


def measured_base(env: Any) -> Any:
    """The unwrapped env under ``env``, checked to be in ``observation_mode="measured"`` with the
    env's own action space (ValueError otherwise, in one line)."""
    base = getattr(env, "unwrapped", env)
    mode = getattr(base, "observation_mode", None)
    if mode != "measured":
        raise ValueError(
            f"EstimatedState needs an env in observation_mode='measured', got {type(base).__name__} in "
            f"observation_mode={mode!r}; make it with observation_mode='measured', sensor=SensorParams(...)"
        )
    single = getattr(env, "single_action_space", getattr(env, "action_space", None))
    if single != action_space():
        raise ValueError(
            "EstimatedState must wrap the measured env itself (or gym.make's wrappers around it): the "
            f"wrapped env's action space {single} is not the env's normalized length command"
        )
    return base


def history_and_reading(info: dict[str, Any], obs: npt.ArrayLike, params: TetherParams) -> npt.NDArray[np.float64]:
    """The readings ``(N, K + 1, 4)`` (SI) an episode starts from: ``info["measurement_history"]``
    and the first observation."""
    reading = observation_to_measurement(np.asarray(obs, dtype=np.float32).reshape(-1, 1, 4), params)
    history = info.get("measurement_history")
    if history is None:
        return reading
    past = observation_to_measurement(np.asarray(history, dtype=np.float32).reshape(reading.shape[0], -1, 4), params)
    return np.concatenate([past, reading], axis=1)


def EstimatedState(env: Any, estimator: str = "kalman", **options: Any) -> Any:  # noqa: N802 - a wrapper's name
    """Wrap a measured env (single or vector) so that it gives the estimated state observation.

    ``estimator``: ``"kalman"`` (default) or ``"difference"``; ``options`` go to the estimator.
    ValueError for a state-mode env or an unknown estimator.
    """
    if isinstance(env, VectorEnv):
        return VectorEstimatedState(env, estimator, **options)
    return EstimatedStateWrapper(env, estimator, **options)


class EstimatedStateWrapper(gym.Wrapper[npt.NDArray[np.float32], npt.NDArray[np.float32], Any, Any]):
    """One measured env seen through a state estimator (see the module docs and :func:`EstimatedState`)."""

    def __init__(self, env: gym.Env[Any, Any], estimator: str = "kalman", **options: Any) -> None:
        base = measured_base(env)
        super().__init__(env)
        self.params: TetherParams = base.params
        self.estimator_name = estimator
        self.estimator = make_estimator(estimator, base.params, base.sensor, 1, **options)
        self.observation_space = observation_space(base.params)  # type: ignore[assignment]
        self._started = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.estimator.reset(history_and_reading(info, obs, self.params))
        self._started = True
        return self.estimator.observation()[0], info

    def step(self, action: Any) -> tuple[npt.NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        gain, offset = length_accel_law(check_action(action), self.params)
        obs, reward, terminated, truncated, info = self.env.step(action)
        reading = observation_to_measurement(np.asarray(obs, dtype=np.float32).reshape(1, 4), self.params)
        self.estimator.update(reading, gain, offset)
        return self.estimator.observation()[0], reward, terminated, truncated, info


class VectorEstimatedState(VectorWrapper):
    """A measured vector env seen through a state estimator, in either autoreset mode.

    Sub-envs that start an episode (their ``info["_measurement_history"]`` is set) are started from
    their readings; the others are updated with the step's reading and the length law of their action.
    In ``SAME_STEP`` mode a finished sub-env is first updated with its last reading, whose estimate
    replaces ``info["final_obs"]``, then started anew.
    """

    def __init__(self, env: VectorEnv, estimator: str = "kalman", **options: Any) -> None:
        base = measured_base(env)
        super().__init__(env)
        self.params: TetherParams = base.params
        self.estimator_name = estimator
        self.estimator = make_estimator(estimator, base.params, base.sensor, self.num_envs, **options)
        self.single_observation_space = observation_space(base.params)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._same_step = env.metadata.get("autoreset_mode") == AutoresetMode.SAME_STEP
        self._started = False

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        self._start(obs, info)
        self._started = True
        return self.estimator.observation(), info

    def step(self, actions: Any) -> tuple[npt.NDArray[np.float32], Any, Any, Any, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        gain, offset = length_accel_law(check_action(actions, self.num_envs), self.params)
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        n = self.num_envs
        started = info.get("_measurement_history", np.zeros(n, dtype=np.bool_))
        if self._same_step and "final_obs" in info:
            finished = np.asarray(info["_final_obs"], dtype=np.bool_)
            last = np.full((n, 4), np.nan, dtype=np.float32)
            for i in np.flatnonzero(finished):
                last[i] = info["final_obs"][i]
            self.estimator.update(observation_to_measurement(last, self.params), gain, offset, finished)
            estimate = self.estimator.observation()
            final = np.full(n, None, dtype=object)
            for i in np.flatnonzero(finished):
                final[i] = estimate[i]
            info = {**info, "final_obs": final}
        stepped = ~started
        if stepped.any():
            reading = observation_to_measurement(np.asarray(obs, dtype=np.float32), self.params)
            self.estimator.update(reading, gain, offset, np.ascontiguousarray(stepped))
        if started.any():
            self._start(obs, info)
        return self.estimator.observation(), rewards, terminated, truncated, info

    def _start(self, obs: npt.ArrayLike, info: dict[str, Any]) -> None:
        mask = np.ascontiguousarray(info.get("_measurement_history", np.ones(self.num_envs, dtype=np.bool_)))
        self.estimator.reset(history_and_reading(info, obs, self.params), mask)
