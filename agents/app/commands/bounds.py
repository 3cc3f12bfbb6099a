"""Upper bounds of the command line's sizing options, and the argument types that enforce them.

Every integer that sizes memory or run time has an upper bound, stated in its ``--help`` and refused
in one line above it, so that a typo (``--phases 1e9``) costs a line instead of the machine.  The
bounds leave room far beyond every documented use; they are set from what the option allocates or
how long it runs (numbers measured on a 2-core machine, see each constant), so that the largest
accepted value still fits a 24 GiB machine.

Integers are read exactly (:func:`agents.values.as_int`): ``"1e6"`` is accepted because it is the
integer 1,000,000, ``"2.5"`` is refused, and ``"9007199254740993"`` is kept to the last digit.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Generic, TypeVar

from agents.learning.config import MAX_N_ENVS, MAX_SEED, MAX_TIMESTEPS
from agents.values import as_float, as_nonnegative_int, as_positive_int
from tether_env.sensing.sensors import MAX_HISTORY

Number = TypeVar("Number", int, float)


def _converted(convert: Callable[[str, str], Number], text: str) -> Number:
    """``convert("value", text)``, its ValueError as argparse's error (without the word "value")."""
    try:
        return convert("value", text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("value ", "", 1)) from None


class _UpperBound(Generic[Number]):
    """The bound the range types share: ``high``, set for the reason ``why``, printed with ``high_format``."""

    high: Number
    why: str
    high_format: ClassVar[str]

    def _at_most_high(self, number: Number, text: str) -> Number:
        """``number`` (read from ``text``), refused above ``high``."""
        if number > self.high:
            shown = format(self.high, self.high_format)
            raise argparse.ArgumentTypeError(f"must be at most {shown} ({self.why}), got {text!r}")
        return number

    @property
    def help(self) -> str:
        """The bound for an option's help text."""
        return f"at most {format(self.high, self.high_format)}: {self.why}"


@dataclass(frozen=True)
class IntRange(_UpperBound[int]):
    """An argparse type: an integer in ``[low, high]`` (``low`` is 0 or 1), refused above ``high`` with ``why``."""

    low: int
    high: int
    why: str
    high_format: ClassVar[str] = ","

    def __call__(self, text: str) -> int:
        number = _converted(as_positive_int if self.low >= 1 else as_nonnegative_int, text)
        return self._at_most_high(number, text)


@dataclass(frozen=True)
class FloatRange(_UpperBound[float]):
    """An argparse type: a finite number in ``[low, high]`` (``positive``: above 0), refused above ``high``."""

    low: float
    high: float
    why: str
    positive: bool = False
    high_format: ClassVar[str] = ",g"

    def __call__(self, text: str) -> float:
        number = _converted(as_float, text)
        if self.positive and not number > 0:
            raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
        if number < self.low:
            raise argparse.ArgumentTypeError(f"must be >= {self.low:g}, got {text!r}")
        return self._at_most_high(number, text)


SEED = IntRange(0, MAX_SEED, "the range of numpy seeds")

MAX_EPISODES = 100_000
"""Episodes of one evaluation: each runs up to 776 control steps (in batches of 1,000 sub-envs, 370 MB) and
keeps a record (0.74 kB in results.json); 1,000 episodes of the yo-yo law took 30 s of CPU time (measured),
so 100,000 take about 50 minutes per policy and 74 MB of results."""
EPISODES = IntRange(1, MAX_EPISODES, "each episode runs up to 776 control steps and keeps a record")

DECISION_COST_EPISODES = IntRange(0, MAX_EPISODES, "every decision of each is timed in one env")

MAX_MPC_DECISIONS = 100
"""MPC decisions ``benchmark --mpc-decisions`` times: each is a whole minimum-time search (up to 300 s of CPU)."""
MPC_DECISIONS = IntRange(0, MAX_MPC_DECISIONS, "each is a whole minimum-time search, up to 300 s of CPU")

MAX_OPTIMAL_EPISODES = 10_000
"""Initial states ``tether-rl optimal`` solves: each is one nonlinear program of up to --max-solve-time."""
OPTIMAL_EPISODES = IntRange(1, MAX_OPTIMAL_EPISODES, "each is one solve of up to --max-solve-time")
MAX_OPTIMAL_WORKERS = 1024
OPTIMAL_WORKERS = IntRange(1, MAX_OPTIMAL_WORKERS, "one solver process each, about 0.3 GiB")

TIMESTEPS = IntRange(1, MAX_TIMESTEPS, "500 times the shipped 2M-step run, about 5 days of training")

# Parallel training sub-envs (TrainConfig's bound): PPO collects n_steps x n_envs steps between updates
# (512 x 1,024 = 524,288 with the shipped n_steps, minutes per rollout).
N_ENVS = IntRange(1, MAX_N_ENVS, "PPO collects n_steps x n_envs steps between two updates")

MAX_SWEEP_SEEDS = 100
"""Seeds of one ``train --seeds`` sweep: each is a whole training run."""

MAX_CONCURRENT = 256
"""Seeds a sweep trains at a time: Ray starts one training process per seed."""
CONCURRENT = IntRange(1, MAX_CONCURRENT, "Ray starts one training process per seed")

MAX_SENSOR_HISTORY_S = MAX_HISTORY
"""``--sensor-history`` (s): :class:`~tether_env.SensorParams`' own bound (each reading before t = 0 is
integrated at every reset)."""
SENSOR_HISTORY = FloatRange(0.0, MAX_SENSOR_HISTORY_S, "each reading before t = 0 is simulated at every reset")
