"""The task on the rigid tether (the note's model): its step kernel and its :data:`RIGID` bundle.

The state has six fields (:data:`~tether_env.physics.rigid.STATE_FIELDS`), the action drives the
length L directly, and the integrator is the RK4 of :mod:`tether_env.physics.rigid` (Eqs. 1-3).
No gymnasium import.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import TetherParams
from tether_env.physics.rigid import LENGTH, STATE_FIELDS, FloatArray, TetherState, tension_per_mass
from tether_env.physics.rigid_integrator import integrate_batch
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
from tether_env.task.reset import parse_initial_state


@njit
def step_batch(
    state: FloatArray, action: FloatArray, active: npt.NDArray[np.bool_], p: KernelParams, buf: StepBuffers
) -> None:
    """One control step of the active rows: clip the action (in place) and map it, integrate, observe, cost."""
    apply_actions(state, action, active, p, buf)
    integrate_batch(state, buf.gain, buf.offset, active, p.integrator, buf.integration)
    observe_batch(state, active, p, buf)
    cost_batch(action, active, p, buf)
    end_diverged(state, active, buf)


def rigid_tension_at_rest(state: FloatArray, params: TetherParams) -> Any:
    """Eq. (3) at Lddot = 0 of a state row (a float) or (N, 6) rows (N/kg)."""
    s = state.T  # components first: s[j] is a float for a row, an (N,) array for rows
    return tension_per_mass(s[0], s[1], s[2], s[3], s[4], 0.0, params.orbit_rate)


def _same_kernel_params(kp: KernelParams) -> KernelParams:
    return kp


def _same_buffers(buf: StepBuffers) -> StepBuffers:
    return buf


def _drawn_state(rigid: FloatArray, params: TetherParams) -> FloatArray:
    return rigid


def _no_rows(buf: StepBuffers, state: FloatArray, mask: npt.NDArray[np.bool_]) -> None:
    """The rigid model keeps nothing of its own between steps."""


def _no_info(buf: StepBuffers) -> dict[str, FloatArray]:
    return {}


RIGID = TetherModel(
    name="rigid",
    state_fields=STATE_FIELDS,
    state_type=TetherState,
    length_column=LENGTH,
    has_reel=False,
    measurable=True,
    kernel_params=kernel_params,
    step_buffers=step_buffers,
    step=step_batch,
    task_params=_same_kernel_params,
    task_buffers=_same_buffers,
    from_rigid=_drawn_state,
    parse_initial_state=parse_initial_state,
    tension_at_rest=rigid_tension_at_rest,
    start_rows=_no_rows,
    info_arrays=_no_info,
)
"""The rigid tether model: a massless rigid rod whose length the reel sets."""
