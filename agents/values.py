"""Reading numbers from text and config values: one set of rules for the command line and YAML files.

``"2e6"``, ``"2_000_000"`` and ``2000000.0`` are all the integer 2,000,000; booleans are never
numbers; NaN and infinity are refused.  Each function raises ``ValueError`` naming the value.

Integer text is read exactly, never through a float: ``"9007199254740993"`` stays that integer
(a float would round it to ...992), and ``"1e6"`` or ``"2.5e3"`` are accepted only because they
are exact integers (``"2.5"`` and ``"1e-3"`` are refused).  Text of more than
:data:`MAX_INT_DIGITS` digits is refused before it is converted, so a typo such as ``"1e999999999"``
costs nothing; callers bound their own integers far below that.
"""

from __future__ import annotations

import decimal
import math
import re
from typing import Any

MAX_INT_DIGITS = 100
"""Integer text is refused above this many digits (every integer option is bounded far below 10**100)."""

_PLAIN_INT = re.compile(r"[+-]?[0-9]+")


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
    """An integer from an int, a whole float or numeric text (``2e6``, ``"2_000_000"``), text read exactly."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, str):
        return _int_from_text(name, value, kind)
    number = as_float(name, value)
    if not number.is_integer():
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    return int(number)


def _int_from_text(name: str, text: str, kind: str) -> int:
    """The integer that ``text`` spells exactly (``"12"``, ``"1_000"``, ``"1e6"``, ``"2.5e3"``)."""
    plain = text.strip().replace("_", "")
    if _PLAIN_INT.fullmatch(plain):
        if len(plain.lstrip("+-")) > MAX_INT_DIGITS:
            raise ValueError(f"{name} is too large, got {text!r}")
        return int(plain)
    try:
        number = decimal.Decimal(plain)
    except decimal.InvalidOperation:
        raise ValueError(f"{name} must be a number, got {text!r}") from None
    if not number.is_finite():
        raise ValueError(f"{name} must be finite, got {text!r}")
    if number.adjusted() >= MAX_INT_DIGITS:
        raise ValueError(f"{name} is too large, got {text!r}")
    if number != number.to_integral_value():
        raise ValueError(f"{name} must be {kind}, got {text!r}")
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
