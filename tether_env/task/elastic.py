"""The task on the elastic tether: its step kernel and its :data:`ELASTIC` bundle.

With ``TetherParams(tether_model="elastic")`` the state has eight fields
(:data:`~tether_env.physics.elastic.ELASTIC_STATE_FIELDS`: the six of the rigid model, then the reel's
length l and rate), the action drives the reel (the env's normalized map applied to l), the
integrator is the elastic split of :mod:`tether_env.physics.elastic_integrator`, and the observation,
reward and capture use the reel length and rate: what the reel encoder measures, so every
policy runs unchanged on either model.  The step kernel :func:`step_elastic_batch` has the
rigid :func:`~tether_env.task.rigid.step_batch`'s signature, with :class:`ElasticKernelParams` and
:class:`ElasticStepBuffers` in place of the rigid structs.  No gymnasium import.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import RewardConfig, TetherParams
from tether_env.physics.elastic import (
    ELASTIC_STATE_FIELDS,
    REEL_LENGTH,
    ElasticTetherState,
    elastic_state_from_rigid,
    spring_damper_force,
)
from tether_env.physics.elastic_integrator import (
    ElasticIntegratorParams,
    elastic_integrator_params,
    integrate_split_batch,
)
from tether_env.physics.rigid import STATE_FIELDS, FloatArray, tension_from_trig
from tether_env.task.kernel import (
    KernelParams,
    StepBuffers,
    TetherModel,
    apply_actions,
    cost_batch,
    end_diverged,
    kernel_params,
    observe_batch,
    step_buffers,
)
from tether_env.task.reset import check_rate, initial_rate_bounds, parse_initial_state, state_column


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


def elastic_kernel_params(params: TetherParams, reward: RewardConfig) -> ElasticKernelParams:
    """The :class:`ElasticKernelParams` of an elastic env with ``params`` and ``reward``."""
    jerk = params.reel_jerk_limit if params.reel_jerk_limit > 0 else math.inf
    return ElasticKernelParams(
        task=kernel_params(params, reward, REEL_LENGTH),
        integrator=elastic_integrator_params(params, max_jerk=jerk),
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
    apply_actions(state, action, active, task, out)  # task.length_column is the reel's
    integrate_split_batch(state, out.gain, out.offset, buf.reel_accel, active, p.integrator, out.integration)
    observe_batch(state, active, task, out)
    for i in range(state.shape[0]):
        if active[i]:
            if p.slew_limited:
                out.length_accel[i] = buf.reel_accel[i]
            buf.stretch[i] = state[i, 4] - state[i, REEL_LENGTH]
    cost_batch(action, active, task, out)
    end_diverged(state, active, out)


# ---------------------------------------------------------------------------
# Initial states
# ---------------------------------------------------------------------------


def parse_elastic_initial_state(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """Elastic initial state(s) from the six rigid fields (put in static axial equilibrium) or all eight.

    Six fields: the reel length is chosen so that the spring carries the Eq. (3) tension at
    Lddot = 0, and the reel rate is the length rate (:func:`~tether_env.physics.elastic.equilibrium_reel`;
    ValueError if the state has no taut equilibrium).  Eight: taken as they are, the reel length
    inside the stops.  Shapes as :func:`~tether_env.task.reset.parse_initial_state`.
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


def elastic_tension_at_rest(state: FloatArray, params: TetherParams) -> Any:
    """The spring-damper force (negative: slack) of a state row (a float) or (N, 8) rows (N/kg)."""
    s = state.T  # components first: s[j] is a float for a row, an (N,) array for rows
    return spring_damper_force(s[4] - s[6], s[5] - s[7], s[6], params.axial_stiffness, params.axial_damping_ratio)


def start_elastic_rows(buf: ElasticStepBuffers, state: FloatArray, mask: npt.NDArray[np.bool_]) -> None:
    """Rows that start an episode: the reel at rest on its command (slew limit's state 0), their stretch."""
    buf.reel_accel[mask] = 0.0
    s = state[mask]
    buf.stretch[mask] = s[:, 4] - s[:, 6]


def _task_params(kp: ElasticKernelParams) -> KernelParams:
    return kp.task


def _task_buffers(buf: ElasticStepBuffers) -> StepBuffers:
    return buf.task


def _stretch_info(buf: ElasticStepBuffers) -> dict[str, FloatArray]:
    return {"stretch": buf.stretch}


ELASTIC = TetherModel(
    name="elastic",
    state_fields=ELASTIC_STATE_FIELDS,
    state_type=ElasticTetherState,
    length_column=REEL_LENGTH,
    has_reel=True,
    measurable=False,
    kernel_params=elastic_kernel_params,
    step_buffers=elastic_step_buffers,
    step=step_elastic_batch,
    task_params=_task_params,
    task_buffers=_task_buffers,
    from_rigid=equilibrium_or_slack,
    parse_initial_state=parse_elastic_initial_state,
    tension_at_rest=elastic_tension_at_rest,
    start_rows=start_elastic_rows,
    info_arrays=_stretch_info,
)
"""The elastic tether model: a massless spring-damper paid out by the reel."""
