"""Input checks shared by the state estimators (:mod:`tether_env.sensing.kalman`,
:mod:`tether_env.sensing.difference`): each returns the checked value or raises one ``ValueError``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def check_measurement(measurement: npt.ArrayLike, n: int) -> FloatArray:
    """One step's measurements (N, 4) as a contiguous float64 array."""
    z = np.ascontiguousarray(measurement, dtype=np.float64)
    if z.shape != (n, 4):
        raise ValueError(f"measurement must have shape ({n}, 4), got {z.shape}")
    return z


def check_history(measurement: npt.ArrayLike, n: int) -> FloatArray:
    """Measurements (N, 4) or (N, K, 4) as a float64 (N, K, 4) array."""
    z = np.asarray(measurement, dtype=np.float64)
    if z.ndim == 2:
        z = z[:, None, :]
    if z.ndim != 3 or z.shape[0] != n or z.shape[1] < 1 or z.shape[2] != 4:
        raise ValueError(f"measurements must have shape ({n}, 4) or ({n}, K, 4), got {np.shape(measurement)}")
    return z


def check_mask(mask: npt.ArrayLike | None, n: int) -> BoolArray:
    """A bool mask of shape (N,) (None: all sub-envs)."""
    if mask is None:
        return np.ones(n, dtype=np.bool_)
    m = np.asarray(mask)
    if m.dtype != np.bool_ or m.shape != (n,):
        raise ValueError(f"mask must be a bool array of shape ({n},), got {m.dtype} {m.shape}")
    return np.ascontiguousarray(m)


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as an int >= 1 (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_nonnegative(name: str, value: Any) -> float:
    """``value`` as a finite float >= 0 (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return float(value)
