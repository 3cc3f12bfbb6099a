"""The tether models, and the one place the env's task chooses among them.

:data:`MODELS` maps each ``TetherParams.tether_model`` to its bundle (:class:`~tether_env.task.kernel.TetherModel`:
:data:`~tether_env.task.rigid.RIGID`, :data:`~tether_env.task.elastic.ELASTIC`); :func:`tether_model_of` is the
lookup.  The functions after it are what the env front ends call, written once for every model.  A new tether
model is one more bundle module and one more entry here (and its name in ``tether_env.params.TETHER_MODELS``,
which validates ``TetherParams``).  No gymnasium import.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from tether_env.params import RewardConfig, Scenario, TetherParams
from tether_env.physics.rigid import FloatArray
from tether_env.task.elastic import ELASTIC
from tether_env.task.kernel import KernelParams, StepBuffers, TetherModel
from tether_env.task.reset import sample_initial_state
from tether_env.task.rigid import RIGID

MODELS: dict[str, TetherModel] = {model.name: model for model in (RIGID, ELASTIC)}
"""Every tether model, by its ``TetherParams.tether_model``."""


def tether_model_of(params: TetherParams) -> TetherModel:
    """The :class:`~tether_env.task.kernel.TetherModel` of ``params.tether_model``."""
    return MODELS[params.tether_model]


class TaskKernels(NamedTuple):
    """The step kernel of an env's tether model, its parameters and buffers (built once per env)."""

    model: TetherModel
    """The tether model they belong to."""
    step: Any
    """Its compiled step (:attr:`TetherModel.step`)."""
    params: Any
    """Its parameter struct."""
    buffers: Any
    """Its buffers."""
    task: KernelParams
    """The observation's parameters (for :func:`~tether_env.task.kernel.observe_batch`)."""
    task_buffers: StepBuffers
    """The buffers the observation, tension, events and rewards are read from."""
    width: int
    """Components of the state (6 rigid, 8 elastic)."""


def task_kernels(params: TetherParams, reward: RewardConfig, n: int) -> TaskKernels:
    """The :class:`TaskKernels` of ``n`` systems of an env with ``params`` and ``reward``."""
    model = tether_model_of(params)
    kernel = model.kernel_params(params, reward)
    buffers = model.step_buffers(n)
    return TaskKernels(
        model, model.step, kernel, buffers, model.task_params(kernel), model.task_buffers(buffers), model.width
    )


def initial_state_from_spec(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """``options["initial_state"]`` as state(s) of the env's tether model (six fields; eight for the elastic one)."""
    return tether_model_of(params).parse_initial_state(spec, params, n)


def draw_initial_state(rng: np.random.Generator, scenario: Scenario, params: TetherParams) -> FloatArray:
    """One initial state of the env's tether model drawn from ``scenario`` (the same draws for every model)."""
    return tether_model_of(params).from_rigid(sample_initial_state(rng, scenario, params), params)


def tension_at_rest(state: FloatArray, params: TetherParams) -> Any:
    """Tension per unit mass of a state row (a float) or (N, width) rows at a reset (N/kg): rigid,
    Eq. (3) at Lddot = 0; elastic, the spring-damper force (negative: slack)."""
    return tether_model_of(params).tension_at_rest(state, params)


def physical_state(state: FloatArray, params: TetherParams) -> Any:
    """A state row (floats) or (N, width) rows (arrays) as the model's named tuple."""
    if state.ndim == 1:
        values = [float(v) for v in state]
    else:
        values = [state[:, j].copy() for j in range(state.shape[1])]
    return tether_model_of(params).state_type(*values)
