"""The task on the elastic tether, and the choice between the two tether models.

With ``TetherParams(tether_model="elastic")`` the state has eight fields
(:data:`~tether_env.physics.elastic.ELASTIC_STATE_FIELDS`: the six of the rigid model, then the reel's
length l and rate), the action drives the reel (the env's normalized map applied to l), the
integrator is the elastic split of :mod:`tether_env.physics.elastic_integrator`, and the observation,
reward and capture use the reel length and rate: what the reel encoder measures, so every
policy runs unchanged on either model.  The step kernel :func:`step_elastic_batch` has the
rigid :func:`~tether_env.task.kernel.step_batch`'s signature, with :class:`ElasticKernelParams` and
:class:`ElasticStepBuffers` in place of the rigid structs.

:func:`task_kernels` and the functions after it are what both env front ends call: they pick
the rigid objects (unchanged) or the elastic ones from ``params.tether_model``.  No gymnasium import.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import RewardConfig, Scenario, TetherParams
from tether_env.physics.elastic import (
    ELASTIC_STATE_FIELDS,
    REEL_LENGTH,
    ElasticParams,
    ElasticTetherState,
    elastic_state_from_rigid,
    spring_damper_force,
)
from tether_env.physics.elastic_integrator import ElasticIntegratorParams, env_integrator_params, integrate_split_batch
from tether_env.physics.rigid import STATE_FIELDS, FloatArray, TetherState, tension_from_trig, tension_per_mass
from tether_env.task.kernel import (
    KernelParams,
    StepBuffers,
    action_law,
    check_rate,
    end_diverged,
    initial_rate_bounds,
    kernel_params,
    observe_batch,
    parse_initial_state,
    sample_initial_state,
    state_column,
    step_batch,
    step_buffers,
    step_cost,
)


class ElasticKernelParams(NamedTuple):
    """The elastic step kernel's parameters: the task's (observation on the reel columns) and the split's."""

    task: KernelParams
    """Action map, observation, capture and reward (``length_column`` = 6)."""
    integrator: ElasticIntegratorParams
    """The elastic split over one control interval, with the reel's slew limit (inf: none)."""
    slew_limited: bool
    """The reel has a slew limit: ``length_accel`` then reports the reel acceleration at the end of the step."""


class ElasticStepBuffers(NamedTuple):
    """Per-system outputs of :func:`step_elastic_batch`, and the reel's acceleration carried between steps."""

    task: StepBuffers
    """What the rigid kernel fills too (observation, cost, tension, events, amplitudes)."""
    reel_accel: FloatArray
    """The reel acceleration at the end of the last step (m/s^2): the slew limit's state (0 at a reset)."""
    stretch: FloatArray
    """L - l at the end of the step (m)."""


def elastic_params(params: TetherParams) -> ElasticParams:
    """The tether's axial spring (:class:`~tether_env.physics.elastic.ElasticParams`) of ``params``."""
    return ElasticParams(params.axial_stiffness, params.axial_damping_ratio)


def elastic_kernel_params(params: TetherParams, reward: RewardConfig) -> ElasticKernelParams:
    """The :class:`ElasticKernelParams` of an elastic env with ``params`` and ``reward``."""
    jerk = params.reel_jerk_limit if params.reel_jerk_limit > 0 else math.inf
    return ElasticKernelParams(
        task=kernel_params(params, reward),
        integrator=env_integrator_params(params, elastic_params(params), max_jerk=jerk),
        slew_limited=math.isfinite(jerk),
    )


def elastic_step_buffers(n: int) -> ElasticStepBuffers:
    """Zeroed :class:`ElasticStepBuffers` for ``n`` systems."""
    return ElasticStepBuffers(task=step_buffers(n), reel_accel=np.zeros(n), stretch=np.zeros(n))


@njit
def step_elastic_batch(
    state: FloatArray,
    action: FloatArray,
    active: npt.NDArray[np.bool_],
    p: ElasticKernelParams,
    buf: ElasticStepBuffers,
) -> None:
    """One control step of the active rows of an (N, 8) elastic state: clip the action (in place),
    map it onto the reel, integrate by the split, observe (reel length and rate), cost."""
    task = p.task
    out = buf.task
    n = state.shape[0]
    for i in range(n):
        if not active[i]:
            continue
        a, gain, offset = action_law(action[i], task)
        action[i] = a
        out.gain[i] = gain
        out.offset[i] = offset
        out.length_accel[i] = gain * state[i, REEL_LENGTH] + offset
    integrate_split_batch(state, out.gain, out.offset, buf.reel_accel, active, p.integrator, out.integration)
    observe_batch(state, active, task, out)
    for i in range(n):
        if active[i]:
            if p.slew_limited:
                out.length_accel[i] = buf.reel_accel[i]
            buf.stretch[i] = state[i, 4] - state[i, REEL_LENGTH]
            out.cost[i] = step_cost(i, action[i], task, out)
    end_diverged(state, active, out)


# ---------------------------------------------------------------------------
# Initial states
# ---------------------------------------------------------------------------


def parse_elastic_initial_state(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """Elastic initial state(s) from the six rigid fields (put in static axial equilibrium) or all eight.

    Six fields: the reel length is chosen so that the spring carries the Eq. (3) tension at
    Lddot = 0, and the reel rate is the length rate (:func:`~tether_env.physics.elastic.equilibrium_reel`;
    ValueError if the state has no taut equilibrium).  Eight: taken as they are, the reel length
    inside the stops.  Shapes as :func:`~tether_env.task.kernel.parse_initial_state`.
    """
    if isinstance(spec, dict) and ("reel_length" in spec or "reel_rate" in spec):
        missing = [name for name in ELASTIC_STATE_FIELDS if name not in spec]
        if missing:
            raise ValueError(
                f"initial_state lacks {missing}: give the six fields {list(STATE_FIELDS)} (static equilibrium) "
                f"or all eight {list(ELASTIC_STATE_FIELDS)} (SI units)"
            )
        rigid = parse_initial_state({k: spec[k] for k in STATE_FIELDS}, params, n)
        shape = () if n is None else (n,)
        reel = [state_column(name, spec[name], shape, n) for name in ("reel_length", "reel_rate")]
        if np.any(reel[0] <= params.min_length) or np.any(reel[0] >= params.max_length):
            raise ValueError(
                f"initial_state reel_length must lie inside the stops ({params.min_length}, {params.max_length}) m"
            )
        check_rate("reel_rate", reel[1], initial_rate_bounds(params)["length_dot"], params)
        return np.ascontiguousarray(np.concatenate([rigid, np.stack(reel, axis=-1)], axis=-1))
    if isinstance(spec, dict):
        unknown = set(spec) - set(ELASTIC_STATE_FIELDS)
        if unknown:
            raise ValueError(f"unknown initial_state keys {sorted(unknown)}; allowed: {list(ELASTIC_STATE_FIELDS)}")
    rigid = parse_initial_state(spec, params, n)
    return elastic_state_from_rigid(rigid, params.orbit_rate, params.axial_stiffness)


def equilibrium_or_slack(rigid: FloatArray, params: TetherParams) -> FloatArray:
    """A drawn rigid state (6,) in static axial equilibrium; with no taut equilibrium (the Eq. (3)
    tension at rest <= 0: slack for the rigid model too), unstretched, so that the first step
    ends it as "tension" as the rigid env would."""
    t_eq = tension_from_trig(
        math.cos(rigid[0]), math.cos(rigid[2]), rigid[1], rigid[3], rigid[4], 0.0, params.orbit_rate
    )
    if t_eq > 0:
        return elastic_state_from_rigid(rigid, params.orbit_rate, params.axial_stiffness)
    return np.concatenate([rigid, rigid[4:6]])


# ---------------------------------------------------------------------------
# What the env front ends call: the rigid objects, or the elastic ones
# ---------------------------------------------------------------------------


class TaskKernels(NamedTuple):
    """The step kernel of an env's tether model, its parameters and buffers (built once per env)."""

    step: Any
    """:func:`~tether_env.task.kernel.step_batch` or :func:`step_elastic_batch`."""
    params: KernelParams | ElasticKernelParams
    """Its parameter struct."""
    buffers: StepBuffers | ElasticStepBuffers
    """Its buffers."""
    task: KernelParams
    """The observation's parameters (for :func:`~tether_env.task.kernel.observe_batch`)."""
    task_buffers: StepBuffers
    """The buffers the observation, tension, events and rewards are read from."""
    width: int
    """Components of the state (6 rigid, 8 elastic)."""


def task_kernels(params: TetherParams, reward: RewardConfig, n: int) -> TaskKernels:
    """The :class:`TaskKernels` of ``n`` systems of an env with ``params`` and ``reward``."""
    if not params.is_elastic:
        kp = kernel_params(params, reward)
        buf = step_buffers(n)
        return TaskKernels(step_batch, kp, buf, kp, buf, 6)
    ekp = elastic_kernel_params(params, reward)
    ebuf = elastic_step_buffers(n)
    return TaskKernels(step_elastic_batch, ekp, ebuf, ekp.task, ebuf.task, 8)


def initial_state_from_spec(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """``options["initial_state"]`` as state(s) of the env's tether model (six fields; eight for the elastic one)."""
    if params.is_elastic:
        return parse_elastic_initial_state(spec, params, n)
    return parse_initial_state(spec, params, n)


def draw_initial_state(rng: np.random.Generator, scenario: Scenario, params: TetherParams) -> FloatArray:
    """One initial state of the env's tether model drawn from ``scenario`` (the same draws for both models)."""
    rigid = sample_initial_state(rng, scenario, params)
    return equilibrium_or_slack(rigid, params) if params.is_elastic else rigid


def tension_at_rest(state: FloatArray, params: TetherParams) -> Any:
    """Tension per unit mass of a state row (a float) or (N, width) rows at a reset (N/kg): rigid,
    Eq. (3) at Lddot = 0; elastic, the spring-damper force (negative: slack)."""
    s = state.T  # components first: s[j] is a float for a row, an (N,) array for rows
    if params.is_elastic:
        return spring_damper_force(s[4] - s[6], s[5] - s[7], s[6], params.axial_stiffness, params.axial_damping_ratio)
    return tension_per_mass(s[0], s[1], s[2], s[3], s[4], 0.0, params.orbit_rate)


def physical_state(state: FloatArray, params: TetherParams) -> TetherState | ElasticTetherState:
    """A state row (floats) or (N, width) rows (arrays) as the model's named tuple."""
    if state.ndim == 1:
        values = [float(v) for v in state]
    else:
        values = [state[:, j].copy() for j in range(state.shape[1])]
    return ElasticTetherState(*values) if params.is_elastic else TetherState(*values)
