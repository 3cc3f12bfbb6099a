"""The learning agent's interface to the env: a target-length action and phase features.

:class:`AgentInterface` is one object that turns the env's observation into what
a learning agent sees (:meth:`~AgentInterface.features`) and the agent's output
into the env's normalized command (:meth:`~AgentInterface.command`).  Both work
from the observation alone (what a reel controller and an angle sensor give), so
a policy trained through the interface runs on any env that gives the same
observation.  The env's own limits are the same under the interface as without
it: the interface only shapes what the agent asks for.

The action.  The agent's output u in [-1, 1] asks for the tether length
``L* = L_nom + u * target_range`` (200 m by default; ``target_shape="quadratic"``:
``L_nom + u * abs(u) * target_range``, finer near the nominal length), and a critically damped PD
law tracks it, ``Lddot = w_c^2 (L* - L) - 2 w_c Ldot`` with ``w_c =
tracking_rate``, expressed in the env's command units (a share of ``c omega^2 L``
on the deployment side, of the brake on the retraction side).  A deployment
command is then capped at ``cap_share`` (75 %) of the static tension computed
from the observation (the tension with Lddot = 0): at zero libration the cap is
the c = 2.25 limit, and it is lower where librations or a pitch rate against the
orbit lower the tension; the rest is the margin that covers the tension changes
within one held control interval.  Exploration noise then moves the tether by
metres, not by integrated random accelerations.

The reel-command kind (``kind="reel_command"``): u is the env's normalized reel command itself (u = 1
the deployment limit ``c omega^2 L``, u = -1 the full brake), still capped by the deployment cap: the
action a policy needs to fly a time-optimal trajectory, which rides the tension limit with bang-bang
strokes that a tracked target length only approximates.  The target-length settings do not apply to it.
Nothing tracks a length there, so a command held a little too long carries the tether into a stop: a stop
guard, computed from the observation, overrides a command that, held for one control step, would leave no
room to stop before a length stop less ``stop_margin``: the full brake ahead of the upper stop (stopping
distance ``Ldot^2 / (2 B)``), the deployment at the cap ahead of the lower one (under ``Lddot = k L`` a
retraction at ``Ldot`` stops at ``sqrt(L^2 - Ldot^2 / k)``).

The features (13 values): the 6 observation values; for roll and for pitch, the
phase of the linear libration (cos, sin: the observation pairs on the unit circle)
and its log amplitude ``log(A / A_capture) / log(0.2 rad / A_capture)`` (1 at
0.2 rad, 0 at the capture bound, clipped to [-3, 2]); the signed log length error
``sign(dL) log(1 + |dL| / dL_capture) / log(1 + 100 m / dL_capture)``.  The phase
and log amplitude keep the stroke timing readable when the libration is small,
where the raw values shrink to zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from tether_env.params import TetherParams
from tether_env.physics.elastic import reel_law_from_action
from tether_env.physics.rigid import tension_per_mass
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_SCALE
from tether_env.task.spaces import observation_space, observation_to_state

#: Number of features :meth:`AgentInterface.features` returns.
FEATURE_COUNT = 13
TARGET_SHAPES = ("linear", "quadratic")
KINDS = ("target_length", "reel_command")
"""What the agent's output asks for: a tether length the PD law tracks, or the env's reel command itself."""
FEATURE_NAMES = (
    "theta",
    "theta_dot",
    "phi",
    "phi_dot",
    "length_error",
    "length_dot",
    "roll_phase_cos",
    "roll_phase_sin",
    "roll_log_amplitude",
    "pitch_phase_cos",
    "pitch_phase_sin",
    "pitch_log_amplitude",
    "log_length_error",
)


@dataclass(frozen=True)
class AgentInterface:
    """Features and the target-length command for an env with ``params`` (see the module docs)."""

    params: TetherParams
    """The env's parameters (orbit rate, deployment limit, brake, nominal length, capture bounds)."""
    target_range: float = 200.0
    """u = +-1 asks for L_nom +- this length (m)."""
    tracking_rate: float = 4.6e-3
    """w_c of the critically damped PD tracking law (rad/s): a 100-m error asks for about the
    c = 2.25 deployment limit at 1 km (w_c^2 * 100 m = 2.1e-3 m/s^2)."""
    cap_share: float = 0.75
    """Share of the static tension (Lddot = 0) a deployment command may use up (-)."""
    target_shape: str = "linear"
    """How u maps to the length offset: ``"linear"``, ``u * target_range``; ``"quadratic"``,
    ``u * abs(u) * target_range`` (the same full strokes, and 100 times finer near the nominal length:
    u = 0.1 asks for 2 m, where the capture band is, instead of 20 m)."""

    kind: str = "target_length"
    """What the output u asks for (:data:`KINDS`): ``"target_length"``, the length the PD law tracks;
    ``"reel_command"``, the env's normalized reel command itself (see the module docs).  Both are capped
    by the deployment cap."""

    stop_margin: float = 5.0
    """The reel-command kind's stop guard: distance kept from the length stops (m), on top of one control
    step of travel."""

    accel_step_limit: float = 0.0
    """Largest change of the commanded reel acceleration from one control step to the next (m/s^2; 0: none).
    The interface itself stays memoryless: :meth:`limit_step` is applied by whoever remembers the last
    command (the wrappers in :mod:`tether_env.envs.wrappers`, ``agents.learning.policies.LearnedPolicy``).  On the
    elastic tether each command step rings the axial mode; :func:`baselines.stretch_limits.interface_step_limit`
    gives the step that keeps that ringing inside the tension the deployment cap leaves."""

    def __post_init__(self) -> None:
        if not isinstance(self.params, TetherParams):
            raise ValueError(f"params must be a TetherParams, got {type(self.params).__name__}")
        for name in ("target_range", "tracking_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"AgentInterface.{name} must be a finite number > 0, got {value!r}")
        if not (isinstance(self.cap_share, (int, float)) and 0 < self.cap_share <= 1):
            raise ValueError(f"AgentInterface.cap_share must be in (0, 1], got {self.cap_share!r}")
        limit = self.accel_step_limit
        if not (isinstance(limit, (int, float)) and np.isfinite(limit) and limit >= 0):
            raise ValueError(f"AgentInterface.accel_step_limit must be a finite number >= 0, got {limit!r}")
        if not (isinstance(self.stop_margin, (int, float)) and np.isfinite(self.stop_margin) and self.stop_margin >= 0):
            raise ValueError(f"AgentInterface.stop_margin must be a finite number >= 0, got {self.stop_margin!r}")
        if self.kind not in KINDS:
            raise ValueError(f"AgentInterface.kind must be one of {KINDS}, got {self.kind!r}")
        if self.target_shape not in TARGET_SHAPES:
            raise ValueError(f"AgentInterface.target_shape must be one of {TARGET_SHAPES}, got {self.target_shape!r}")

    # -- spaces ---------------------------------------------------------------------------------

    @property
    def feature_space(self) -> spaces.Box:
        """Box of the 13 features (the env's observation bounds for the first 6)."""
        base = observation_space(self.params)
        bound = self.params.capture_length_error
        length_high = float(np.log1p(1000.0 / bound) / np.log1p(100.0 / bound))
        low = np.concatenate([base.low, [-1, -1, -3, -1, -1, -3, -length_high]]).astype(np.float32)
        high = np.concatenate([base.high, [1, 1, 2, 1, 1, 2, length_high]]).astype(np.float32)
        return spaces.Box(low, high, dtype=np.float32)

    @property
    def action_space(self) -> spaces.Box:
        """The agent's output u in [-1, 1]."""
        return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    # -- observation -> features ------------------------------------------------------------------

    def features(self, observation: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """The 13 features of one observation (6,) or a batch (N, 6)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(-1, 6)
        columns = [batch]
        p = self.params
        for angle, rate, bound in ((2, 3, p.capture_roll_amplitude), (0, 1, p.capture_pitch_amplitude)):
            radius = np.hypot(batch[:, angle], batch[:, rate])
            safe = np.where(radius > 0.0, radius, 1.0)
            cos = np.where(radius > 0.0, batch[:, angle] / safe, 0.0)
            sin = np.where(radius > 0.0, batch[:, rate] / safe, 0.0)
            amplitude = np.maximum(radius * OBS_ANGLE_SCALE, 1e-12)
            log_amp = np.clip(np.log(amplitude / bound) / np.log(OBS_ANGLE_SCALE / bound), -3.0, 2.0)
            columns.append(np.stack([cos, sin, log_amp], axis=1))
        error = batch[:, 4] * OBS_LENGTH_SCALE
        bound = p.capture_length_error
        columns.append((np.sign(error) * np.log1p(np.abs(error) / bound) / np.log1p(100.0 / bound)).reshape(-1, 1))
        out = np.concatenate(columns, axis=1).astype(np.float32)
        return out[0] if single else out

    # -- agent output -> env command -----------------------------------------------------------------

    def command(self, output: npt.ArrayLike, observation: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The env's normalized command for the agent's output u (clipped to [-1, 1]), per observation row;
        same shape as ``output``."""
        u = np.clip(np.asarray(output, dtype=np.float64), -1.0, 1.0)
        if self.kind == "reel_command":
            return self._guarded(u, observation)
        p = self.params
        state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), p)
        length = state.length.reshape(u.shape)
        length_dot = state.length_dot.reshape(u.shape)
        target = p.nominal_length + self.target_offset(u)
        w = self.tracking_rate
        accel = w * w * (target - length) - 2.0 * w * length_dot
        command = self._command_for(accel, length)
        return np.minimum(command, self.deployment_cap(observation).reshape(command.shape))

    def _guarded(self, u: npt.NDArray[np.float64], observation: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The reel command ``u`` under the deployment cap and the stop guard (see the module docs): the
        command is overridden when, held for one control step, it would leave a state that cannot stop
        before a stop less ``stop_margin``.  The vector wrapper steps through its compiled twin
        (:mod:`tether_env.envs.interface_kernels`, tested equal bit for bit): a change here goes there too."""
        p = self.params
        state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), p)
        length = state.length.reshape(u.shape)
        rate = state.length_dot.reshape(u.shape)
        cap = self.deployment_cap(observation).reshape(u.shape)
        command = np.minimum(u, cap)
        gain, offset = reel_law_from_action(command, p.deploy_accel_gain, p.brake_accel_limit)
        accel = gain * length + offset
        dt = p.control_interval
        length_1 = length + rate * dt + 0.5 * accel * dt * dt
        rate_1 = rate + accel * dt
        room_up = np.maximum(p.max_length - self.stop_margin - length_1, 0.0)
        brake = (rate_1 > 0.0) & (rate_1**2 > 2.0 * p.brake_accel_limit * room_up)
        k = p.deploy_accel_gain * cap  # Lddot = k L while deploying at the cap
        reach_sq = length_1**2 - rate_1**2 / np.maximum(k, 1e-300)  # where a retraction at rate_1 stops
        deploy = (rate_1 < 0.0) & (reach_sq < (p.min_length + self.stop_margin) ** 2)
        command = np.where(deploy, cap, command)
        return np.where(brake, -1.0, command)

    def limit_step(
        self, command: npt.ArrayLike, previous: npt.ArrayLike, observation: npt.ArrayLike
    ) -> npt.NDArray[np.float64]:
        """``command`` (normalized, per observation row) moved to within :attr:`accel_step_limit` (m/s^2) of
        the reel acceleration that ``previous`` (the last command; 0 at an episode's start) asked for at the
        observed length; unchanged when the limit is 0.  Same shape as ``command``."""
        cmd = np.asarray(command, dtype=np.float64)
        if self.accel_step_limit == 0.0:
            return cmd
        p = self.params
        state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), p)
        length = state.length.reshape(cmd.shape)
        prev = np.asarray(previous, dtype=np.float64).reshape(cmd.shape)

        def accel(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            gain, offset = reel_law_from_action(a, p.deploy_accel_gain, p.brake_accel_limit)
            return gain * length + offset

        wanted = np.clip(accel(cmd), accel(prev) - self.accel_step_limit, accel(prev) + self.accel_step_limit)
        return self._command_for(wanted, length)

    def _command_for(self, accel: npt.NDArray[np.float64], length: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The normalized command (clipped to [-1, 1]) that asks for the length acceleration ``accel`` at ``length``:
        the inverse of the env's action map."""
        p = self.params
        command = np.where(accel >= 0.0, accel / (p.deploy_accel_gain * length), accel / p.brake_accel_limit)
        return np.clip(command, -1.0, 1.0)

    def target_offset(self, output: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The length offset from nominal that the output u (clipped to [-1, 1]) asks for (m)."""
        u = np.clip(np.asarray(output, dtype=np.float64), -1.0, 1.0)
        return u * self.target_range if self.target_shape == "linear" else u * np.abs(u) * self.target_range

    def output_for(self, offset: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The output u that asks for a length offset (m), clipped to the reachable range: the inverse of
        :meth:`target_offset`."""
        x = np.clip(np.asarray(offset, dtype=np.float64) / self.target_range, -1.0, 1.0)
        return x if self.target_shape == "linear" else np.sign(x) * np.sqrt(np.abs(x))

    def deployment_cap(self, observation: npt.ArrayLike, share: float | None = None) -> npt.NDArray[np.float64]:
        """Largest normalized deployment command per observation row: ``share`` (default
        :attr:`cap_share`) of the static tension over the deployment limit, in [0, 1]."""
        p = self.params
        share = self.cap_share if share is None else share
        state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), p)
        static = tension_per_mass(state.theta, state.theta_dot, state.phi, state.phi_dot, state.length, 0.0,
                                  p.orbit_rate)  # fmt: skip
        return np.clip(share * static / (p.deploy_accel_gain * state.length), 0.0, 1.0)

    def describe(self) -> dict[str, Any]:
        """The interface's settings under their field names (units in the field docs), for records (``model.json``)."""
        return {
            "kind": self.kind,
            "target_range": self.target_range,
            "tracking_rate": self.tracking_rate,
            "cap_share": self.cap_share,
            "target_shape": self.target_shape,
            "accel_step_limit": self.accel_step_limit,
            "stop_margin": self.stop_margin,
            "features": list(FEATURE_NAMES),
        }
