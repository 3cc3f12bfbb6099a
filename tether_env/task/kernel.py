"""The reinforcement-learning task built on the dynamics, shared by both tether models.

Action scaling, observation, reward, capture and termination (the reset's initial states are in
:mod:`tether_env.task.reset`).  Written once, as numba kernels over a batch, and shared by
:class:`~tether_env.envs.libration.TetherLibrationEnv` (a batch of one) and
:class:`~tether_env.envs.vector.TetherLibrationVectorEnv`.  :class:`TetherModel` is what each
tether model supplies to them (:mod:`tether_env.task.rigid`, :mod:`tether_env.task.elastic`; the
choice between them is :func:`tether_env.task.models.tether_model_of`).  No gymnasium import.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import jitable, njit
from tether_env.params import RewardConfig, TetherParams
from tether_env.physics.rigid import EVENT_NAMES, LENGTH, FloatArray
from tether_env.physics.rigid_integrator import IntegratorParams, StepResult, zero_step_result

#: Observation scales: obs = (theta / A, theta_dot / (sqrt(3) omega A), phi / A,
#: phi_dot / (2 omega A), (L - L_nom) / OBS_LENGTH_SCALE, Ldot / OBS_LENGTH_RATE_SCALE).
OBS_ANGLE_SCALE = 0.2
"""Angle that maps to 1 in the observation (rad); rates use the same amplitude."""
OBS_LENGTH_SCALE = 100.0
"""Length error that maps to 1 in the observation (m)."""
OBS_LENGTH_RATE_SCALE = 1.0
"""Length rate that maps to 1 in the observation (m/s)."""
OBS_NAMES = ("theta", "theta_dot", "phi", "phi_dot", "length_error", "length_dot")
OBS_RATE_BOUND = 100.0
"""Bound of the observation space on each rate component (observation units): an initial rate
whose observation would pass it is refused (:func:`initial_rate_bounds`)."""


class KernelParams(NamedTuple):
    """Everything the task kernels need, built once from the env's parameters (like gymnax's
    ``EnvParams``): one struct that numba accepts, handed to each model's step kernel and
    :func:`observe_batch`."""

    integrator: IntegratorParams
    """The RK4 integrator's parameters (orbit rate, substeps, stops, angle limit, slack floor)."""
    deploy_gain: float
    """c omega^2: the normalized action +1 commands Lddot = deploy_gain * L (1/s^2)."""
    brake: float
    """The normalized action -1 commands Lddot = -brake (m/s^2)."""
    nominal_length: float
    """L_nom (m)."""
    capture_roll: float
    """Capture bound on the roll equivalent amplitude (rad)."""
    capture_pitch: float
    """Capture bound on the pitch equivalent amplitude (rad)."""
    capture_length: float
    """Capture bound on |L - L_nom| (m)."""
    roll_weight: float
    """Reward weights, scales and shape: the fields of :class:`~tether_env.RewardConfig`."""
    pitch_weight: float
    length_weight: float
    effort_weight: float
    uncaptured_weight: float
    amplitude_scale: float
    length_scale: float
    log_shape: bool
    capture_time: bool
    """``objective="capture_time"``: the step cost below replaces the weighted one."""
    step_orbits: float
    """One control interval in orbits (dt of the capture-time cost)."""
    roll_cost: float
    pitch_cost: float
    length_cost: float
    roll_log_cap: float
    """ln(angle_limit / capture_roll): the largest roll log excess that is charged."""
    pitch_log_cap: float
    """ln(angle_limit / capture_pitch)."""
    length_log_cap: float
    """ln(largest distance to a stop / capture_length)."""
    length_column: int
    """Column of the state holding the length the observation and capture use (its rate follows):
    4 (L) for the rigid tether, 6 (the reel length l, what the reel encoder measures) for the elastic one."""


def kernel_params(params: TetherParams, reward: RewardConfig, length_column: int = LENGTH) -> KernelParams:
    """The :class:`KernelParams` of an env with ``params`` and ``reward``, observing the length in
    ``length_column`` (its tether model's :attr:`TetherModel.length_column`)."""
    n_substeps = params.substeps_per_step
    integrator = IntegratorParams(
        orbit_rate=params.orbit_rate,
        n_substeps=n_substeps,
        substep=params.control_interval / n_substeps,
        min_length=params.min_length,
        max_length=params.max_length,
        angle_limit=params.angle_limit,
        tension_floor=0.0,
    )
    return KernelParams(
        integrator=integrator,
        deploy_gain=params.deploy_accel_gain,
        brake=params.brake_accel_limit,
        nominal_length=params.nominal_length,
        capture_roll=params.capture_roll_amplitude,
        capture_pitch=params.capture_pitch_amplitude,
        capture_length=params.capture_length_error,
        roll_weight=reward.roll_weight,
        pitch_weight=reward.pitch_weight,
        length_weight=reward.length_weight,
        effort_weight=reward.effort_weight,
        uncaptured_weight=reward.uncaptured_weight,
        amplitude_scale=reward.amplitude_scale,
        length_scale=reward.length_scale,
        log_shape=reward.shape == "log",
        capture_time=reward.objective == "capture_time",
        step_orbits=params.control_interval / params.orbit_period,
        roll_cost=reward.roll_cost,
        pitch_cost=reward.pitch_cost,
        length_cost=reward.length_cost,
        roll_log_cap=math.log(params.angle_limit / params.capture_roll_amplitude),
        pitch_log_cap=math.log(params.angle_limit / params.capture_pitch_amplitude),
        length_log_cap=math.log(
            max(params.max_length - params.nominal_length, params.nominal_length - params.min_length)
            / params.capture_length_error
        ),
        length_column=length_column,
    )


def safety_cost(min_tension: npt.ArrayLike, params: TetherParams, reward: RewardConfig) -> npt.NDArray[np.float64]:
    """``info["cost"]``: the shortfall of the step's lowest tension below the safety margin, over the margin
    (see :attr:`RewardConfig.safety_tension_share`); 0 while comfortably taut, 1 at slack, more below."""
    margin = reward.safety_tension_share * 3.0 * params.orbit_rate**2 * params.nominal_length
    return np.maximum(0.0, margin - np.asarray(min_tension, dtype=np.float64)) / margin


def termination_cost(p: KernelParams, reward: RewardConfig, steps_left: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """What a termination costs with ``steps_left`` control steps left after it: the largest step cost for
    this step and every remaining one (plus the penalty, for "capture_time"), so that ending an episode
    early never pays better than staying in it."""
    steps = 1.0 + np.asarray(steps_left, dtype=np.float64)
    if not p.capture_time:
        return steps
    largest = 1.0 + p.roll_cost * p.roll_log_cap + p.pitch_cost * p.pitch_log_cap + p.length_cost * p.length_log_cap
    return p.step_orbits * largest * steps + reward.termination_penalty


class StepBuffers(NamedTuple):
    """Per-system outputs of the kernels, preallocated by :func:`step_buffers`."""

    obs: npt.NDArray[np.float32]
    """The observation (N, 6)."""
    cost: FloatArray
    """The step cost (the reward is its negative)."""
    length_accel: FloatArray
    """Lddot applied at the start of the step (m/s^2)."""
    gain: FloatArray
    """The zero-order-held law over the step is Lddot = gain * L + offset (1/s^2) ..."""
    offset: FloatArray
    """... (m/s^2)."""
    integration: StepResult
    """Lowest tension, event code and integrated time of the step."""
    roll_energy: FloatArray
    """Eq. 12a metric (1/s^2)."""
    pitch_energy: FloatArray
    """Its pitch analogue (1/s^2)."""
    roll_amplitude: FloatArray
    """Roll equivalent amplitude (rad)."""
    pitch_amplitude: FloatArray
    """Pitch equivalent amplitude (rad)."""
    length_error: FloatArray
    """L - L_nom (m)."""
    captured: npt.NDArray[np.bool_]
    """All three capture bounds hold."""


def step_buffers(n: int) -> StepBuffers:
    """Zeroed :class:`StepBuffers` for ``n`` systems."""
    return StepBuffers(
        obs=np.zeros((n, 6), dtype=np.float32),
        cost=np.zeros(n),
        length_accel=np.zeros(n),
        gain=np.zeros(n),
        offset=np.zeros(n),
        integration=zero_step_result(n),
        roll_energy=np.zeros(n),
        pitch_energy=np.zeros(n),
        roll_amplitude=np.zeros(n),
        pitch_amplitude=np.zeros(n),
        length_error=np.zeros(n),
        captured=np.zeros(n, dtype=np.bool_),
    )


@njit
def observe_batch(state: FloatArray, active: npt.NDArray[np.bool_], p: KernelParams, buf: StepBuffers) -> None:
    """Observation, equivalent amplitudes, length error and capture of the active rows."""
    sqrt3 = math.sqrt(3.0)
    omega = p.integrator.orbit_rate
    obs = buf.obs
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
        buf.roll_energy[i] = e_roll
        buf.pitch_energy[i] = e_pitch
        roll_amp = math.sqrt(e_roll) / (2.0 * omega)
        pitch_amp = math.sqrt(e_pitch) / (sqrt3 * omega)
        buf.roll_amplitude[i] = roll_amp
        buf.pitch_amplitude[i] = pitch_amp
        err = state[i, p.length_column] - p.nominal_length
        buf.length_error[i] = err
        buf.captured[i] = roll_amp <= p.capture_roll and pitch_amp <= p.capture_pitch and abs(err) <= p.capture_length
        obs[i, 0] = theta / OBS_ANGLE_SCALE
        obs[i, 1] = theta_dot / (sqrt3 * omega * OBS_ANGLE_SCALE)
        obs[i, 2] = phi / OBS_ANGLE_SCALE
        obs[i, 3] = phi_dot / (2.0 * omega * OBS_ANGLE_SCALE)
        obs[i, 4] = err / OBS_LENGTH_SCALE
        obs[i, 5] = state[i, p.length_column + 1] / OBS_LENGTH_RATE_SCALE


@jitable
def action_law(action: float, p: KernelParams) -> tuple[float, float, float]:
    """The normalized action, clipped to [-1, 1], and the length law it commands over the step,
    Lddot = gain * L + offset: (clipped action, gain, offset)."""
    a = min(1.0, max(-1.0, action))
    # Asymmetric map: +1 is the tension-safe deployment limit c omega^2 L (it
    # follows L through the step), -1 the reel's braking limit.
    if a >= 0.0:
        return a, a * p.deploy_gain, 0.0
    return a, 0.0, a * p.brake


@njit
def apply_actions(state: FloatArray, action: FloatArray, active: npt.NDArray[np.bool_], p: KernelParams,
                  buf: StepBuffers) -> None:  # fmt: skip
    """Clip each active row's action in place and record the law it commands (:func:`action_law`):
    gain, offset and the acceleration they give the driven length (column ``p.length_column``) now."""
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        a, gain, offset = action_law(action[i], p)
        action[i] = a
        buf.gain[i] = gain
        buf.offset[i] = offset
        buf.length_accel[i] = gain * state[i, p.length_column] + offset


@njit
def cost_batch(action: FloatArray, active: npt.NDArray[np.bool_], p: KernelParams, buf: StepBuffers) -> None:
    """:func:`step_cost` of each active row into ``buf.cost``."""
    for i in range(action.shape[0]):
        if active[i]:
            buf.cost[i] = step_cost(i, action[i], p, buf)


@njit
def log_excess(value: float, bound: float, cap: float) -> float:
    """ln(max(value, bound) / bound), at most ``cap``: the capture-time objective's log-amplitude charge."""
    return min(cap, math.log(max(value, bound) / bound))


@njit
def end_diverged(state: FloatArray, active: npt.NDArray[np.bool_], buf: StepBuffers) -> None:
    """End every active row whose state, observation or cost is not finite (event "diverged"), with its
    non-finite observation entries zeroed and the largest step cost.  Rows with finite values are left
    untouched, so every finite trajectory is the same bit for bit."""
    obs = buf.obs
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        finite = math.isfinite(buf.cost[i])
        for j in range(state.shape[1]):
            finite = finite and math.isfinite(state[i, j])
        for j in range(obs.shape[1]):
            finite = finite and math.isfinite(obs[i, j])
        if finite:
            continue
        buf.integration.event[i] = EVENT_DIVERGED
        buf.cost[i] = 1.0
        for j in range(obs.shape[1]):
            if not math.isfinite(obs[i, j]):
                obs[i, j] = 0.0


@njit
def log_excess_batch(values: FloatArray, bound: float, cap: float) -> FloatArray:
    """:func:`log_excess` of each value: the per-row charge :func:`step_cost` makes, for objectives built
    on this one outside the kernel (the hybrid's hand-over objective in ``agents.learning.hybrid``)."""
    out = np.empty(values.shape[0])
    for i in range(values.shape[0]):
        out[i] = log_excess(values[i], bound, cap)
    return out


@njit
def step_cost(i: int, action: float, p: KernelParams, buf: StepBuffers) -> float:
    """The cost of row i's step (the reward is its negative), from the observed amplitudes and length error."""
    if p.capture_time:
        c = 0.0 if buf.captured[i] else 1.0
        c += p.roll_cost * log_excess(buf.roll_amplitude[i], p.capture_roll, p.roll_log_cap)
        c += p.pitch_cost * log_excess(buf.pitch_amplitude[i], p.capture_pitch, p.pitch_log_cap)
        c += p.length_cost * log_excess(abs(buf.length_error[i]), p.capture_length, p.length_log_cap)
        return p.step_orbits * c
    if p.log_shape:
        # log(1 + x / bound) / log(1 + scale / bound): 1 at the scale, steep near the capture bound.
        roll_term = math.log1p(buf.roll_amplitude[i] / p.capture_roll) / math.log1p(p.amplitude_scale / p.capture_roll)
        pitch_term = math.log1p(buf.pitch_amplitude[i] / p.capture_pitch) / math.log1p(
            p.amplitude_scale / p.capture_pitch
        )
        length_term = math.log1p(abs(buf.length_error[i]) / p.capture_length) / math.log1p(
            p.length_scale / p.capture_length
        )
    else:
        roll_term = buf.roll_amplitude[i] / p.amplitude_scale
        pitch_term = buf.pitch_amplitude[i] / p.amplitude_scale
        length_term = abs(buf.length_error[i]) / p.length_scale
    c = (
        p.roll_weight * roll_term
        + p.pitch_weight * pitch_term
        + p.length_weight * length_term
        + p.effort_weight * action * action
    )
    if not buf.captured[i]:
        c += p.uncaptured_weight
    return min(1.0, c)


#: Termination code of an episode ended by a held capture (``TetherParams.capture_hold_orbits``); the
#: integrator's event codes are 0-3.
EVENT_CAPTURED = 4
#: Termination code of a step whose state, observation or cost went non-finite (:func:`end_diverged`).
EVENT_DIVERGED = 5
TERMINATION_NAMES = {**EVENT_NAMES, EVENT_CAPTURED: "captured", EVENT_DIVERGED: "diverged"}


def termination_reason(code: int) -> str:
    """Name of a termination code ('' for none)."""
    return TERMINATION_NAMES[int(code)]


class TetherModel(NamedTuple):
    """One tether model: everything the env's task and its consumers need of it, in one bundle (gymnax's
    one struct and one step per model).  :data:`tether_env.task.rigid.RIGID` and
    :data:`tether_env.task.elastic.ELASTIC`; :func:`tether_env.task.models.tether_model_of` picks one."""

    name: str
    """Its ``TetherParams.tether_model``."""
    state_fields: tuple[str, ...]
    """The state's components in column order (SI units)."""
    state_type: type
    """The named tuple of a physical state (``TetherState``, ``ElasticTetherState``)."""
    length_column: int
    """Column of the length the observation and capture use; its rate is the next column."""
    has_reel: bool
    """The state carries the reel's length and rate after the end mass's, the tether stretching between
    them: the reel's slew limit and ``info["stretch"]`` exist, the yo-yo law keeps its stretch limits."""
    measurable: bool
    """The measured observation models it (its readings before t = 0 and its estimators integrate the
    rigid Eqs. (1)-(3))."""
    kernel_params: Callable[[TetherParams, RewardConfig], Any]
    """The step kernel's parameter struct of an env's ``params`` and ``reward``."""
    step_buffers: Callable[[int], Any]
    """The step kernel's zeroed buffers for n systems."""
    step: Any
    """The compiled step: ``step(state (N, width), action (N,), active (N,), kernel params, buffers)``
    clips the actions in place, integrates the active rows over one control interval, observes, costs."""
    task_params: Callable[[Any], KernelParams]
    """The :class:`KernelParams` inside the kernel params (what :func:`observe_batch` takes)."""
    task_buffers: Callable[[Any], StepBuffers]
    """The :class:`StepBuffers` inside the buffers (observation, cost, tension, events, amplitudes)."""
    from_rigid: Callable[[FloatArray, TetherParams], FloatArray]
    """A drawn rigid state (6,) as a state of this model: every model starts from the same draws."""
    parse_initial_state: Callable[[Any, TetherParams, int | None], FloatArray]
    """``options["initial_state"]`` as one state (n None) or (n, width) states; ValueError if bad."""
    tension_at_rest: Callable[[FloatArray, TetherParams], Any]
    """Tension per unit mass of a state row (a float) or (N, width) rows (an array) at a reset (N/kg)."""
    start_rows: Callable[[Any, FloatArray, npt.NDArray[np.bool_]], None]
    """Set the model's own entries of the buffers for the rows in a mask that start an episode."""
    info_arrays: Callable[[Any], dict[str, FloatArray]]
    """The model's own info entries, one value per system: views of the buffers, which the kernels update in
    place (empty: none)."""

    @property
    def width(self) -> int:
        """Components of the state."""
        return len(self.state_fields)
