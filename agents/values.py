"""Reading numbers from text and config values: one set of rules for the command line and YAML files.

``"2e6"``, ``"2_000_000"`` and ``2000000.0`` are all the integer 2,000,000; booleans are never
numbers; NaN and infinity are refused.  Each function raises ``ValueError`` naming the value.
"""

from __future__ import annotations

import math
from typing import Any


def as_float(name: str, value: Any) -> float:
    """A finite float from a number or numeric text (underscores allowed)."""
    raw = value
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {raw!r}")
    if isinstance(value, str):
        try:
            value = float(value.replace("_", ""))
        except ValueError:
            raise ValueError(f"{name} must be a number, got {raw!r}") from None
    if not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {raw!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ValueError(f"{name} must be finite, got {raw!r}")
    return result


def as_int(name: str, value: Any, kind: str = "an integer") -> int:
    """An integer from an int, a whole float or numeric text (``2e6``, ``"2_000_000"``)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    number = as_float(name, value)
    if not number.is_integer():
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    return int(number)


def as_positive_int(name: str, value: Any) -> int:
    """An integer >= 1."""
    number = as_int(name, value, "a positive integer")
    if number < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return number


def as_nonnegative_int(name: str, value: Any) -> int:
    """An integer >= 0."""
    number = as_int(name, value, "a non-negative integer")
    if number < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return number


def as_positive_float(name: str, value: Any) -> float:
    """A finite float > 0."""
    number = as_float(name, value)
    if not number > 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return number
