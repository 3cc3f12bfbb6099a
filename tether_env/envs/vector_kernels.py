"""The vector env's per-step bookkeeping as compiled kernels: one call each instead of a few dozen numpy operations.

:class:`~tether_env.envs.vector.TetherLibrationVectorEnv` steps its sub-envs in one compiled call of the tether
model's kernel; what it does around that call (step counts, episode time, held captures, rewards, the flags, the
info arrays) costs, on a batch of a few dozen sub-envs, several times the physics when written as numpy
operations on the batch.  These kernels do it row by row with the same operations in the same order, so that
every number is the one the numpy form gives (``tests/tether_env/test_vector_env.py`` steps the vector env
against single envs).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.task.kernel import EVENT_CAPTURED, StepBuffers

INFO_COLUMNS = (
    "tension",
    "length_accel",
    "time",
    "roll_energy",
    "pitch_energy",
    "roll_amplitude",
    "pitch_amplitude",
    "length_error",
    "cost",
)
"""The float entries of the vector env's info, in the rows of :func:`info_block`'s block."""


@njit
def step_bookkeeping(
    stepping: npt.NDArray[np.bool_],
    buf: StepBuffers,
    clock: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]],
    limits: tuple[int, int, float, float, float],
    terminated: npt.NDArray[np.bool_],
    truncated: npt.NDArray[np.bool_],
    reward: npt.NDArray[np.float64],
) -> None:
    """After the step kernel: the rows' step counts, episode times and held-capture counts (``clock``: steps,
    time, held; updated in place), their termination and truncation flags and their rewards.

    ``limits``: the capture hold (control steps; 0: none), the horizon (control steps), the control interval
    (s), and the termination cost's scale and penalty (``termination_cost`` = scale * (1 + steps left) +
    penalty).  A held capture marks the row's event "captured" in ``buf``.
    """
    steps, time, held = clock
    hold_steps, max_steps, control_interval, scale, penalty = limits
    event = buf.integration.event
    for i in range(stepping.shape[0]):
        ended = False
        if stepping[i]:
            steps[i] += 1
            ended = event[i] != 0
            time[i] += buf.integration.elapsed[i] if ended else control_interval
        steps_left = max_steps - steps[i]
        reward[i] = -(scale * (1.0 + np.float64(steps_left)) + penalty) if ended else -buf.cost[i]
        if hold_steps and stepping[i]:
            held[i] = held[i] + 1 if (buf.captured[i] and not ended) else 0
            if not ended and held[i] >= hold_steps:
                event[i] = EVENT_CAPTURED
                ended = True
        terminated[i] = ended
        truncated[i] = stepping[i] and not ended and steps[i] >= max_steps


@njit
def info_block(
    buf: StepBuffers, time: npt.NDArray[np.float64], safety_margin: float, block: npt.NDArray[np.float64]
) -> None:
    """The info's float entries (:data:`INFO_COLUMNS`) into the rows of ``block`` (9, N): copies of the
    buffers and the episode times, and the safety cost ``max(0, margin - tension) / margin``
    (``tether_env.task.kernel.safety_cost``, with numpy's ``maximum`` written out: a tie or a NaN gives the
    second operand)."""
    tension = buf.integration.min_tension
    for i in range(time.shape[0]):
        block[0, i] = tension[i]
        block[1, i] = buf.length_accel[i]
        block[2, i] = time[i]
        block[3, i] = buf.roll_energy[i]
        block[4, i] = buf.pitch_energy[i]
        block[5, i] = buf.roll_amplitude[i]
        block[6, i] = buf.pitch_amplitude[i]
        block[7, i] = buf.length_error[i]
        shortfall = safety_margin - tension[i]
        block[8, i] = (0.0 if shortfall < 0.0 else shortfall) / safety_margin
