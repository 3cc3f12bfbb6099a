"""Action and observation spaces, the observation scaling and its inverse, and action checks."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from tether_env.params import TetherParams, as_real_array
from tether_env.physics.rigid import TetherState
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE


def observation_space(params: TetherParams) -> spaces.Box:
    """The (single-env) observation space.

    Finite bounds that no state inside the hard limits reaches: angles to
    pi/2, rates to 100 times a 0.2-rad libration's, the length one scale unit
    past each stop, the length rate to 100 m/s (the reel brake cannot build
    more than about 15 m/s between the stops).
    """
    angle = (math.pi / 2) / OBS_ANGLE_SCALE
    rate = 100.0
    low_len = (params.min_length - params.nominal_length) / OBS_LENGTH_SCALE - 1.0
    high_len = (params.max_length - params.nominal_length) / OBS_LENGTH_SCALE + 1.0
    high_rate_len = 100.0 / OBS_LENGTH_RATE_SCALE
    low = np.array([-angle, -rate, -angle, -rate, low_len, -high_rate_len], dtype=np.float32)
    high = np.array([angle, rate, angle, rate, high_len, high_rate_len], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """The (single-env) action space."""
    return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


def observation_to_state(obs: npt.ArrayLike, params: TetherParams) -> TetherState:
    """Invert the observation scaling: SI state from an observation (or a batch)."""
    arr = np.asarray(obs, dtype=np.float64)
    if arr.shape[-1:] != (6,):
        raise ValueError(f"observation must have 6 components on its last axis, got shape {arr.shape}")
    omega = params.orbit_rate
    return TetherState(
        theta=arr[..., 0] * OBS_ANGLE_SCALE,
        theta_dot=arr[..., 1] * math.sqrt(3.0) * omega * OBS_ANGLE_SCALE,
        phi=arr[..., 2] * OBS_ANGLE_SCALE,
        phi_dot=arr[..., 3] * 2.0 * omega * OBS_ANGLE_SCALE,
        length=params.nominal_length + arr[..., 4] * OBS_LENGTH_SCALE,
        length_dot=arr[..., 5] * OBS_LENGTH_RATE_SCALE,
    )


_FLOAT_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def check_action(action: Any, batch: int | None = None) -> npt.NDArray[np.float64]:
    """Validate an action (or batch of actions) and return it as a private float64 copy.

    One env takes shape ``(1,)`` or a scalar; ``batch`` envs take ``(batch, 1)``,
    the batched action space.  Raises ValueError for ``None``, a non-numeric
    value, a wrong shape or a non-finite value; out-of-range values are
    clipped later.
    """
    if type(action) is np.ndarray and action.dtype in _FLOAT_DTYPES:
        arr = action  # already real numbers: as_real_array's checks pass, its float64 copy is made below
    else:
        arr = as_real_array(action, "action")
    if batch is None:
        if arr.shape not in ((1,), ()):
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        arr = arr.reshape(1)
    elif arr.shape != (batch, 1):
        raise ValueError(f"actions must have shape ({batch}, 1), got shape {arr.shape}")
    else:
        arr = arr.reshape(batch)
    out = np.array(arr, dtype=np.float64, order="C")  # a private copy: the kernel clips in place
    if not np.isfinite(out).all():
        raise ValueError(f"action must be finite (no NaN or inf), got {action!r}")
    return out
