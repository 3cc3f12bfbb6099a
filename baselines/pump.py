"""A smooth scripted law on the target-length interface: a phase-locked roll pump and a pitch damper.

Memoryless: the commanded tether length is a function of the observation alone,

    L* = L_nom - stroke * g(A_roll) * cos(2 psi_roll) + pitch_gain * theta,

through :class:`~tether_env.envs.interface.AgentInterface` (the critically damped length tracking and the
deployment cap every learned policy uses), clipped to the interface's +-200 m.

* **Roll pump.**  ``cos(2 psi) = (4 omega^2 phi^2 - phi_dot^2) / (4 omega^2 A^2)`` is +1 at the extreme
  roll angles and -1 at the vertical, so the tether is long at the vertical and short at the extremes:
  the yo-yo's timing, as a smooth stroke of a fixed ``stroke`` (the yo-yo's 50 m, pumped harder), which
  removes the same share of roll energy per cycle at every amplitude.  ``g`` switches it off near capture:
  0 below ``roll_floor``, 1 above ``roll_full`` (a pump left running re-excites pitch).
* **Pitch damper.**  ``L* ~ theta`` makes ``Ldot ~ theta_dot``, and Eq. (4)'s ``-2 Ldot omega / L`` term
  then damps the pitch libration (a retraction where the yo-yo law plans one stroke).
* **Length.**  Every term averages to zero, so the tether comes home to L_nom as the librations die out.

It is a reference for the learned policies and the teacher of the kickstarted ones (``TrainConfig.kickstart``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.policy import BatchedPolicy
from tether_env import observation_to_state
from tether_env.envs.interface import AgentInterface


@dataclass(frozen=True)
class PumpParams:
    """Settings of :class:`PumpPolicy`."""

    stroke: float = 200.0
    """Half-range of the roll pump's length stroke (m)."""
    pitch_gain: float = 1800.0
    """Commanded length per radian of pitch angle (m/rad)."""
    roll_floor: float = 0.008
    """Roll equivalent amplitude below which the pump is off (rad)."""
    roll_full: float = 0.02
    """Roll equivalent amplitude from which the pump runs at its full stroke (rad)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"PumpParams.{f.name} must be a finite number, got {value!r}")
            if value < 0:
                raise ValueError(f"PumpParams.{f.name} must be >= 0, got {value!r}")
        if not self.roll_floor < self.roll_full:
            raise ValueError(f"PumpParams needs roll_floor < roll_full, got {self.roll_floor}, {self.roll_full}")


class PumpPolicy(BatchedPolicy):
    """The pump law (see the module docs) for a single env or a vector env; SB3's ``predict``.

    ``PumpPolicy(env, **pump_params)``; :meth:`output` gives the interface's action u in [-1, 1] (what a
    policy trained through :class:`~tether_env.envs.interface.AgentInterface` outputs), ``predict`` the env
    command it becomes.
    """

    def __init__(
        self, env: Any, params: PumpParams | None = None, interface: AgentInterface | None = None, **pump_params: Any
    ) -> None:
        super().__init__(env)
        unknown = set(pump_params) - {f.name for f in fields(PumpParams)}
        if unknown:
            raise ValueError(f"unknown pump parameters {sorted(unknown)}; see PumpParams")
        base = params if params is not None else PumpParams()
        self.params = PumpParams(**{**asdict(base), **pump_params})
        self.interface = interface if interface is not None else AgentInterface(self.env_params)
        """The interface whose action u :meth:`output` gives (its target shape; the command is the same)."""

    def output(self, observation: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The interface action u, shape (N, 1), for observations (N, 6)."""
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, 6)
        s = observation_to_state(obs, self.env_params)
        w2 = self.env_params.orbit_rate**2
        roll_energy = s.phi_dot * s.phi_dot + 4.0 * w2 * s.phi * s.phi
        amplitude = np.sqrt(roll_energy / (4.0 * w2))
        cos2 = np.where(
            roll_energy > 0, (4.0 * w2 * s.phi * s.phi - s.phi_dot * s.phi_dot) / np.maximum(roll_energy, 1e-300), 0.0
        )
        p = self.params
        ramp = np.clip((amplitude - p.roll_floor) / (p.roll_full - p.roll_floor), 0.0, 1.0)
        target = -p.stroke * ramp * cos2 + p.pitch_gain * s.theta
        return self.interface.output_for(target).reshape(-1, 1)

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        self._out[:] = self.interface.command(self.output(obs), obs).reshape(-1).astype(np.float32)

    def describe(self) -> dict[str, Any]:
        """The law's settings, for records."""
        return asdict(self.params)
