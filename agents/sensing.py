"""What a policy is shown: the exact state, or the state estimated from measured angles.

:class:`Sensing` is the one description the commands, the evaluation, the training stack and the
model directory share: the env's ``observation_mode``, its :class:`~tether_env.SensorParams` and
the estimator (:data:`tether_env.ESTIMATORS`) that turns the measurements back into the state
observation, through which every state policy runs (:func:`tether_env.EstimatedState`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from gymnasium.vector import AutoresetMode, VectorEnv

from tether_env import (
    ESTIMATORS,
    OBSERVATION_MODES,
    EstimatedState,
    RewardConfig,
    Scenario,
    SensorParams,
    TetherLibrationVectorEnv,
    TetherParams,
)

SENSOR_FIELDS = tuple(f.name for f in fields(SensorParams))


@dataclass(frozen=True)
class Sensing:
    """The observation a policy gets: ``observation_mode`` ``"state"`` (exact; no sensor, no
    estimator) or ``"measured"`` (``sensor``, default exact with a 300-s history, read through
    ``estimator``, default ``"kalman"``).  ValueError, in one line, for anything else."""

    observation_mode: str = "state"
    sensor: SensorParams | None = None
    estimator: str | None = None

    def __post_init__(self) -> None:
        if self.observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"observation_mode must be one of {OBSERVATION_MODES}, got {self.observation_mode!r}")
        if self.observation_mode == "state":
            if self.sensor is not None or self.estimator is not None:
                raise ValueError("a sensor and an estimator need observation_mode 'measured'")
            return
        if self.sensor is None:
            object.__setattr__(self, "sensor", SensorParams())
        elif not isinstance(self.sensor, SensorParams):
            raise ValueError(f"sensor must be a tether_env.SensorParams, got {type(self.sensor).__name__}")
        if self.estimator is None:
            object.__setattr__(self, "estimator", "kalman")
        elif self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {ESTIMATORS}, got {self.estimator!r}")

    @property
    def measured(self) -> bool:
        return self.observation_mode == "measured"

    def vector_env(
        self,
        num_envs: int,
        params: TetherParams,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
    ) -> tuple[VectorEnv, TetherLibrationVectorEnv]:
        """(the vector env a state policy acts in, the unwrapped vector env under it): the measured env
        through the estimator, or the state env itself."""
        base = TetherLibrationVectorEnv(
            num_envs, params=params, scenario=scenario, reward=reward, autoreset_mode=autoreset_mode,
            observation_mode=self.observation_mode, sensor=self.sensor,
        )  # fmt: skip
        return (EstimatedState(base, self.estimator or "kalman") if self.measured else base), base

    def describe(self) -> dict[str, Any]:
        """Plain data for results.json and model.json: ``observation_mode``, ``estimator``, ``sensor``."""
        return {
            "observation_mode": self.observation_mode,
            "estimator": self.estimator,
            "sensor": asdict(self.sensor) if self.sensor is not None else None,
        }

    @classmethod
    def from_description(cls, data: Any) -> Sensing:
        """The inverse of :meth:`describe` (a missing mode is ``"state"``: models made before the measured
        observation existed)."""
        if not isinstance(data, dict):
            raise ValueError(f"a sensing description must be a mapping, got {type(data).__name__}")
        sensor = data.get("sensor")
        if sensor is not None and not isinstance(sensor, dict):
            raise ValueError(f"sensor must be a mapping of SensorParams fields, got {sensor!r}")
        return cls(
            observation_mode=data.get("observation_mode", "state"),
            sensor=SensorParams(**sensor) if sensor is not None else None,
            estimator=data.get("estimator"),
        )

    def label(self) -> str:
        """A short text: ``exact state`` or ``kalman, angle noise 0.001 rad`` (and other sensor fields set)."""
        if not self.measured:
            return "exact state"
        assert self.sensor is not None
        default = SensorParams()
        parts = [f"{self.estimator}", f"angle noise {self.sensor.angle_noise_std:g} rad"]
        for name in SENSOR_FIELDS:
            value = getattr(self.sensor, name)
            if name != "angle_noise_std" and not math.isclose(value, getattr(default, name)):
                parts.append(f"{name} {value:g}")
        return ", ".join(parts)

    def differences(self, other: Sensing) -> list[str]:
        """The sensor and estimator settings of ``other`` that differ from these, as ``name=value (this
        run: value)`` notes (for a model evaluated with other sensing than it was trained with)."""
        notes = []
        if self.estimator != other.estimator:
            notes.append(f"estimator={self.estimator!r} (this run: {other.estimator!r})")
        if self.sensor is not None and other.sensor is not None:
            for name in SENSOR_FIELDS:
                mine, theirs = getattr(self.sensor, name), getattr(other.sensor, name)
                if not math.isclose(mine, theirs, rel_tol=1e-12, abs_tol=0.0):
                    notes.append(f"sensor {name}={mine!r} (this run: {theirs!r})")
        return notes


STATE = Sensing()
"""The exact state observation."""
