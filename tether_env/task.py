"""The reinforcement-learning task built on the dynamics.

Action scaling, observation, reward, capture and termination, and the
drawing of initial librations.  Written once, as numba kernels over a batch,
and shared by :class:`~tether_env.env.TetherLibrationEnv` (a batch of one) and
:class:`~tether_env.vector_env.TetherLibrationVectorEnv`.  No gymnasium import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env.dynamics import (
    EVENT_NAMES,
    STATE_FIELDS,
    FloatArray,
    _integrate_batch,
    _njit,
    linear_mode_state,
)
from tether_env.params import RewardConfig, Scenario, TetherParams, get_scenario

#: Observation scales: obs = (theta / A, theta_dot / (sqrt(3) omega A), phi / A,
#: phi_dot / (2 omega A), (L - L_nom) / OBS_LENGTH_SCALE, Ldot / OBS_LENGTH_RATE_SCALE).
OBS_ANGLE_SCALE = 0.2
"""Angle that maps to 1 in the observation (rad); rates use the same amplitude."""
OBS_LENGTH_SCALE = 100.0
"""Length error that maps to 1 in the observation (m)."""
OBS_LENGTH_RATE_SCALE = 1.0
"""Length rate that maps to 1 in the observation (m/s)."""
OBS_NAMES = ("theta", "theta_dot", "phi", "phi_dot", "length_error", "length_dot")


@dataclass(frozen=True)
class KernelArgs:
    """Parameters flattened to floats for the kernels."""

    omega: float
    deploy_gain: float
    brake: float
    n_substeps: int
    dt: float
    min_length: float
    max_length: float
    angle_limit: float
    nominal_length: float
    cap_roll: float
    cap_pitch: float
    cap_length: float
    w_roll: float
    w_pitch: float
    w_length: float
    w_effort: float
    amplitude_scale: float
    length_scale: float
    log_shape: bool
    w_uncaptured: float

    @classmethod
    def build(cls, params: TetherParams, reward: RewardConfig) -> KernelArgs:
        n_substeps = params.substeps_per_step
        return cls(
            omega=params.orbit_rate,
            deploy_gain=params.deploy_accel_gain,
            brake=params.brake_accel_limit,
            n_substeps=n_substeps,
            dt=params.control_interval / n_substeps,
            min_length=params.min_length,
            max_length=params.max_length,
            angle_limit=params.angle_limit,
            nominal_length=params.nominal_length,
            cap_roll=params.capture_roll_amplitude,
            cap_pitch=params.capture_pitch_amplitude,
            cap_length=params.capture_length_error,
            w_roll=reward.roll_weight,
            w_pitch=reward.pitch_weight,
            w_length=reward.length_weight,
            w_effort=reward.effort_weight,
            amplitude_scale=reward.amplitude_scale,
            length_scale=reward.length_scale,
            log_shape=reward.shape == "log",
            w_uncaptured=reward.uncaptured_weight,
        )

    def observe_args(self) -> tuple[float, ...]:
        return (self.omega, self.nominal_length, self.cap_roll, self.cap_pitch, self.cap_length)

    def step_args(self) -> tuple[Any, ...]:
        return (
            self.omega,
            self.deploy_gain,
            self.brake,
            self.n_substeps,
            self.dt,
            self.min_length,
            self.max_length,
            self.angle_limit,
            self.nominal_length,
            self.cap_roll,
            self.cap_pitch,
            self.cap_length,
            self.w_roll,
            self.w_pitch,
            self.w_length,
            self.w_effort,
            self.amplitude_scale,
            self.length_scale,
            self.log_shape,
            self.w_uncaptured,
        )


class TaskBuffers:
    """Preallocated per-system outputs of the kernels."""

    def __init__(self, n: int) -> None:
        self.obs = np.zeros((n, 6), dtype=np.float32)
        self.cost = np.zeros(n)
        self.min_tension = np.zeros(n)
        self.length_accel = np.zeros(n)
        self.event = np.zeros(n, dtype=np.int8)
        self.elapsed = np.zeros(n)
        self.roll_energy = np.zeros(n)
        self.pitch_energy = np.zeros(n)
        self.roll_amplitude = np.zeros(n)
        self.pitch_amplitude = np.zeros(n)
        self.length_error = np.zeros(n)
        self.captured = np.zeros(n, dtype=np.bool_)
        self.gain = np.zeros(n)
        self.offset = np.zeros(n)


@_njit
def _observe_batch(
    state: FloatArray,
    active: npt.NDArray[np.bool_],
    omega: float,
    nominal_length: float,
    cap_roll: float,
    cap_pitch: float,
    cap_length: float,
    obs: npt.NDArray[np.float32],
    roll_energy: FloatArray,
    pitch_energy: FloatArray,
    roll_amp: FloatArray,
    pitch_amp: FloatArray,
    length_error: FloatArray,
    captured: npt.NDArray[np.bool_],
) -> None:
    sqrt3 = math.sqrt(3.0)
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        theta = state[i, 0]
        theta_dot = state[i, 1]
        phi = state[i, 2]
        phi_dot = state[i, 3]
        # Equivalent amplitudes from the energy-like metrics (Eq. 12a and its pitch analogue).
        e_roll = phi_dot * phi_dot + 4.0 * omega * omega * phi * phi
        e_pitch = theta_dot * theta_dot + 3.0 * omega * omega * theta * theta
        roll_energy[i] = e_roll
        pitch_energy[i] = e_pitch
        roll_amp[i] = math.sqrt(e_roll) / (2.0 * omega)
        pitch_amp[i] = math.sqrt(e_pitch) / (sqrt3 * omega)
        err = state[i, 4] - nominal_length
        length_error[i] = err
        captured[i] = roll_amp[i] <= cap_roll and pitch_amp[i] <= cap_pitch and abs(err) <= cap_length
        obs[i, 0] = theta / OBS_ANGLE_SCALE
        obs[i, 1] = theta_dot / (sqrt3 * omega * OBS_ANGLE_SCALE)
        obs[i, 2] = phi / OBS_ANGLE_SCALE
        obs[i, 3] = phi_dot / (2.0 * omega * OBS_ANGLE_SCALE)
        obs[i, 4] = err / OBS_LENGTH_SCALE
        obs[i, 5] = state[i, 5] / OBS_LENGTH_RATE_SCALE


@_njit
def _step_batch(
    state: FloatArray,
    action: FloatArray,
    active: npt.NDArray[np.bool_],
    omega: float,
    deploy_gain: float,
    brake: float,
    n_substeps: int,
    dt: float,
    min_length: float,
    max_length: float,
    angle_limit: float,
    nominal_length: float,
    cap_roll: float,
    cap_pitch: float,
    cap_length: float,
    w_roll: float,
    w_pitch: float,
    w_length: float,
    w_effort: float,
    amplitude_scale: float,
    length_scale: float,
    log_shape: bool,
    w_uncaptured: float,
    gain: FloatArray,
    offset: FloatArray,
    obs: npt.NDArray[np.float32],
    cost: FloatArray,
    min_tension: FloatArray,
    length_accel: FloatArray,
    event: npt.NDArray[np.int8],
    elapsed: FloatArray,
    roll_energy: FloatArray,
    pitch_energy: FloatArray,
    roll_amp: FloatArray,
    pitch_amp: FloatArray,
    length_error: FloatArray,
    captured: npt.NDArray[np.bool_],
) -> None:
    n = state.shape[0]
    for i in range(n):
        if not active[i]:
            continue
        a = action[i]
        a = min(1.0, max(-1.0, a))
        action[i] = a
        # Asymmetric map: +1 is the tension-safe deployment limit c omega^2 L (it
        # follows L through the step), -1 the reel's braking limit.
        if a >= 0.0:
            gain[i] = a * deploy_gain
            offset[i] = 0.0
        else:
            gain[i] = 0.0
            offset[i] = a * brake
        length_accel[i] = gain[i] * state[i, 4] + offset[i]
    _integrate_batch(
        state,
        gain,
        offset,
        omega,
        n_substeps,
        dt,
        min_length,
        max_length,
        angle_limit,
        0.0,
        active,
        min_tension,
        event,
        elapsed,
    )
    _observe_batch(
        state,
        active,
        omega,
        nominal_length,
        cap_roll,
        cap_pitch,
        cap_length,
        obs,
        roll_energy,
        pitch_energy,
        roll_amp,
        pitch_amp,
        length_error,
        captured,
    )
    for i in range(n):
        if not active[i]:
            continue
        if log_shape:
            # log(1 + x / bound) / log(1 + scale / bound): 1 at the scale, steep near the capture bound.
            roll_term = math.log1p(roll_amp[i] / cap_roll) / math.log1p(amplitude_scale / cap_roll)
            pitch_term = math.log1p(pitch_amp[i] / cap_pitch) / math.log1p(amplitude_scale / cap_pitch)
            length_term = math.log1p(abs(length_error[i]) / cap_length) / math.log1p(length_scale / cap_length)
        else:
            roll_term = roll_amp[i] / amplitude_scale
            pitch_term = pitch_amp[i] / amplitude_scale
            length_term = abs(length_error[i]) / length_scale
        c = w_roll * roll_term + w_pitch * pitch_term + w_length * length_term + w_effort * action[i] * action[i]
        if not captured[i]:
            c += w_uncaptured
        cost[i] = min(1.0, c)


def resolve_task(
    params: TetherParams | None, scenario: str | Scenario, reward: RewardConfig | None
) -> tuple[TetherParams, Scenario, RewardConfig]:
    """Defaults and checks of the arguments every front end takes (clear ValueErrors)."""
    params = params if params is not None else TetherParams()
    if not isinstance(params, TetherParams):
        raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
    resolved = get_scenario(scenario)
    resolved.check_fits(params)
    reward = reward if reward is not None else RewardConfig()
    if not isinstance(reward, RewardConfig):
        raise ValueError(f"reward must be a RewardConfig, got {type(reward).__name__}")
    return params, resolved, reward


def sample_initial_state(rng: np.random.Generator, scenario: Scenario, params: TetherParams) -> FloatArray:
    """Draw one initial state (shape (6,)) from ``scenario``: amplitude, phase, length."""
    u = rng.random(5)
    roll_amp = scenario.roll_amplitude_min + u[0] * (scenario.roll_amplitude_max - scenario.roll_amplitude_min)
    pitch_amp = scenario.pitch_amplitude_min + u[2] * (scenario.pitch_amplitude_max - scenario.pitch_amplitude_min)
    length = scenario.length_min + u[4] * (scenario.length_max - scenario.length_min)
    return linear_mode_state(roll_amp, 2 * math.pi * u[1], pitch_amp, 2 * math.pi * u[3], length, params.orbit_rate)


def parse_initial_state(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """Build initial state(s) from a mapping of the six named fields (SI units).

    Missing fields default to the equilibrium at the nominal length.  With
    ``n`` given, each field may be a scalar or a sequence of ``n`` values and
    an ``(n, 6)`` array is returned; otherwise a ``(6,)`` array.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"options['initial_state'] must be a dict with keys {STATE_FIELDS}, got {type(spec).__name__}")
    unknown = set(spec) - set(STATE_FIELDS)
    if unknown:
        raise ValueError(f"unknown initial_state keys {sorted(unknown)}; allowed: {list(STATE_FIELDS)}")
    defaults = {"length": params.nominal_length}
    shape = () if n is None else (n,)
    columns = []
    for name in STATE_FIELDS:
        raw = spec.get(name, defaults.get(name, 0.0))
        try:
            value = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"initial_state[{name!r}] must be a number, got {raw!r}") from exc
        try:
            value = np.broadcast_to(value, shape)
        except ValueError as exc:
            raise ValueError(
                f"initial_state[{name!r}] must be a scalar"
                + ("" if n is None else f" or have {n} values")
                + f", got shape {value.shape}"
            ) from exc
        if not np.all(np.isfinite(value)):
            raise ValueError(f"initial_state[{name!r}] must be finite, got {raw!r}")
        columns.append(value)
    state = np.stack(columns, axis=-1).astype(np.float64)
    lengths = state[..., 4]
    if np.any(lengths <= params.min_length) or np.any(lengths >= params.max_length):
        raise ValueError(f"initial_state length must lie inside the stops ({params.min_length}, {params.max_length}) m")
    if np.any(np.abs(state[..., 0]) >= params.angle_limit) or np.any(np.abs(state[..., 2]) >= params.angle_limit):
        raise ValueError(f"initial_state angles must be inside the angle limit {params.angle_limit} rad")
    return np.ascontiguousarray(state)


def termination_reason(code: int) -> str:
    """Name of an integrator event code ('' for none)."""
    return EVENT_NAMES[int(code)]
