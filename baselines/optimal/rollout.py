"""Policies and action sequences run in the env itself, and the env's capture time.

The capture time is the one of ``agents.evaluation``: the earliest control
step from which the capture bounds hold at every step to the end of the
episode, with no termination; the episode is never cut short at capture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS


@dataclass
class Rollout:
    """One episode in the env, step by step."""

    actions: npt.NDArray[np.float64]
    """The normalized action applied at each control step (clipped to [-1, 1]), shape (M,)."""
    states: npt.NDArray[np.float64]
    """Physical state at the reset and after each step, shape (M + 1, 6)."""
    captured: npt.NDArray[np.bool_]
    """The env's ``captured`` flag at the reset and after each step, shape (M + 1,)."""
    min_tension: float
    """Lowest tension per unit mass over every substep of the episode (N/kg)."""
    termination_reason: str
    """'' when the episode reached its horizon."""
    capture_step: int | None
    """Earliest step index from which ``captured`` holds to the end (None: not captured, or terminated)."""
    orbit_period: float
    control_interval: float

    @property
    def capture_time_orbits(self) -> float | None:
        """The capture time as ``agents.evaluation`` measures it (orbits), None when not captured."""
        if self.capture_step is None:
            return None
        return self.capture_step * self.control_interval / self.orbit_period


def initial_state_dict(initial_state: npt.ArrayLike) -> dict[str, float]:
    """The six named fields of a state array (6,), as the env's ``reset`` option wants them."""
    state = check_state(initial_state)
    return {name: float(state[i]) for i, name in enumerate(STATE_FIELDS)}


def check_state(initial_state: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """A finite physical state of shape (6,), or one ValueError."""
    if isinstance(initial_state, dict):
        missing = [name for name in STATE_FIELDS if name not in initial_state]
        if missing:
            raise ValueError(f"initial_state lacks the fields {missing}; give all six of {list(STATE_FIELDS)}")
        initial_state = [initial_state[name] for name in STATE_FIELDS]
    try:
        state = np.asarray(initial_state, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"initial_state must be six numbers, got {initial_state!r}") from exc
    if state.shape != (6,) or not np.all(np.isfinite(state)):
        raise ValueError(f"initial_state must be six finite numbers {STATE_FIELDS}, got {state!r}")
    return state


def capture_step(captured: npt.NDArray[np.bool_], terminated: bool) -> int | None:
    """Earliest index from which ``captured`` is True to the end (None if it is False at the end or terminated)."""
    if terminated or not bool(captured[-1]):
        return None
    outside = np.flatnonzero(~captured)
    return int(outside[-1] + 1) if outside.size else 0


def rollout(
    initial_state: npt.ArrayLike,
    params: TetherParams,
    *,
    actions: npt.ArrayLike | None = None,
    policy: Any = None,
    n_steps: int | None = None,
) -> Rollout:
    """Run ``actions`` (then action 0) or ``policy`` in a fresh :class:`~tether_env.TetherLibrationEnv`.

    The episode starts at ``initial_state`` (all six fields) and runs to the
    env's horizon (or ``n_steps`` steps, or a termination).  ``policy`` has
    SB3's ``predict``; it is told the episode starts at its first call.
    """
    state0 = check_state(initial_state)
    if (actions is None) == (policy is None):
        raise ValueError("give exactly one of actions and policy")
    planned = None if actions is None else np.asarray(actions, dtype=np.float64).reshape(-1)
    if planned is not None and not np.all(np.isfinite(planned)):
        raise ValueError("actions must be finite")
    env = TetherLibrationEnv(params=params)
    horizon = env.max_episode_steps if n_steps is None else min(int(n_steps), env.max_episode_steps)
    obs, info = env.reset(options={"initial_state": initial_state_dict(state0)})
    states = [np.asarray(env.state, dtype=np.float64)]
    captured = [bool(info["captured"])]
    applied: list[float] = []
    min_tension = float(info["tension"])
    reason = ""
    for k in range(horizon):
        if planned is not None:
            a = float(planned[k]) if k < planned.size else 0.0
        else:
            act, _ = policy.predict(obs, state=None, episode_start=np.array([k == 0]), deterministic=True)
            a = float(np.asarray(act, dtype=np.float64).reshape(-1)[0])
        obs, _, terminated, truncated, info = env.step(np.array([a]))
        applied.append(min(1.0, max(-1.0, a)))
        states.append(np.asarray(env.state, dtype=np.float64))
        captured.append(bool(info["captured"]))
        min_tension = min(min_tension, float(info["tension"]))
        if terminated:
            reason = str(info["termination_reason"])
            break
        if truncated:
            break
    flags = np.asarray(captured, dtype=np.bool_)
    return Rollout(
        actions=np.asarray(applied),
        states=np.asarray(states),
        captured=flags,
        min_tension=min_tension if math.isfinite(min_tension) else -math.inf,
        termination_reason=reason,
        capture_step=capture_step(flags, bool(reason)),
        orbit_period=params.orbit_period,
        control_interval=params.control_interval,
    )


def replay(solution_or_actions: Any, initial_state: npt.ArrayLike, params: TetherParams) -> Rollout:
    """The solution's actions (an :class:`~baselines.optimal.OptimalSolution` or an action array) run
    open-loop in the env from ``initial_state``, then action 0 to the horizon; the env judges capture and tension."""
    actions = getattr(solution_or_actions, "actions", solution_or_actions)
    return rollout(initial_state, params, actions=np.asarray(actions, dtype=np.float64))
