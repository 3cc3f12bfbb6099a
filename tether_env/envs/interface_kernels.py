"""The agent interface's features and commands as compiled batch kernels: one call per batch.

:class:`~tether_env.envs.interface.AgentInterface` states the interface in numpy (its ``features``,
``command``, ``limit_step`` and ``deployment_cap``), one array operation at a time; for a batch of a few
dozen rows the calls and temporaries of those operations cost many times the arithmetic.  The kernels here
compute the same numbers row by row in one compiled loop, with the same operations in the same order
(numpy's ``minimum``, ``maximum`` and ``clip`` written out with numpy's handling of ties and NaN), so that
their results are those of the numpy methods bit for bit (``tests/tether_env/test_interface_kernels.py``
checks it on random batches, for both kinds: the reel-command kind's stop guard included, at its thresholds
too).  :class:`~tether_env.envs.wrappers.VectorAgentInterface` steps through them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.envs.interface import AgentInterface
from tether_env.jit import jitable, njit
from tether_env.physics.rigid_integrator import tension_jit
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE


class InterfaceKernelParams(NamedTuple):
    """An :class:`AgentInterface`'s settings and its env's parameters, as one struct that numba accepts."""

    reel_command: bool
    """``kind == "reel_command"`` (else ``"target_length"``)."""
    quadratic: bool
    """``target_shape == "quadratic"`` (else ``"linear"``)."""
    target_range: float
    tracking_rate: float
    cap_share: float
    accel_step_limit: float
    nominal_length: float
    deploy_gain: float
    """c omega^2 (1/s^2)."""
    brake: float
    """The brake's acceleration limit (m/s^2)."""
    orbit_rate: float
    roll_bound: float
    """Capture bound on the roll amplitude (rad)."""
    pitch_bound: float
    roll_log_scale: float
    """log(OBS_ANGLE_SCALE / roll_bound): the log amplitude's divisor."""
    pitch_log_scale: float
    length_bound: float
    """Capture bound on the length error (m)."""
    length_log_scale: float
    """log1p(100 m / length_bound): the log length error's divisor."""
    control_interval: float
    """The env's control step (s): the stop guard's one step of travel."""
    upper_room: float
    """The reel-command stop guard: the upper stop less ``stop_margin`` (m), as numpy subtracts it first."""
    lower_reach_sq: float
    """The reel-command stop guard: (the lower stop plus ``stop_margin``)^2 (m^2), computed as the numpy form does."""


def interface_kernel_params(interface: AgentInterface) -> InterfaceKernelParams:
    """The kernels' struct of ``interface`` (the divisors computed by numpy, as the numpy methods do)."""
    p = interface.params
    roll, pitch, length = p.capture_roll_amplitude, p.capture_pitch_amplitude, p.capture_length_error
    return InterfaceKernelParams(
        reel_command=interface.kind == "reel_command",
        quadratic=interface.target_shape == "quadratic",
        target_range=float(interface.target_range),
        tracking_rate=float(interface.tracking_rate),
        cap_share=float(interface.cap_share),
        accel_step_limit=float(interface.accel_step_limit),
        nominal_length=p.nominal_length,
        deploy_gain=p.deploy_accel_gain,
        brake=p.brake_accel_limit,
        orbit_rate=p.orbit_rate,
        roll_bound=roll,
        pitch_bound=pitch,
        roll_log_scale=float(np.log(OBS_ANGLE_SCALE / roll)),
        pitch_log_scale=float(np.log(OBS_ANGLE_SCALE / pitch)),
        length_bound=length,
        length_log_scale=float(np.log1p(100.0 / length)),
        control_interval=p.control_interval,
        upper_room=p.max_length - interface.stop_margin,
        lower_reach_sq=(p.min_length + interface.stop_margin) ** 2,
    )


@jitable
def _minimum(a: float, b: float) -> float:
    """``np.minimum``: a NaN wins, a tie gives b."""
    return a if (a < b or a != a) else b


@jitable
def _maximum(a: float, b: float) -> float:
    """``np.maximum``: a NaN wins, a tie gives b."""
    return a if (a > b or a != a) else b


@jitable
def _clip(x: float, low: float, high: float) -> float:
    """``np.clip`` with finite bounds: NaN stays NaN, a tie keeps x."""
    if x < low:
        return low
    if x > high:
        return high
    return x


@jitable
def _sign(x: float) -> float:
    """``np.sign`` (+0.0 at either zero, NaN at NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


@jitable
def _phase(angle: float, rate: float, bound: float, log_scale: float, out: npt.NDArray[np.float32], j: int) -> None:
    """One libration's (cos, sin, log amplitude) into ``out[j:j + 3]`` (``AgentInterface.features``)."""
    radius = math.hypot(angle, rate)
    out[j] = angle / radius if radius > 0.0 else 0.0
    out[j + 1] = rate / radius if radius > 0.0 else 0.0
    amplitude = _maximum(radius * OBS_ANGLE_SCALE, 1e-12)
    out[j + 2] = _clip(math.log(amplitude / bound) / log_scale, -3.0, 2.0)


@njit
def features_batch(obs: npt.NDArray[np.floating], kp: InterfaceKernelParams, out: npt.NDArray[np.float32]) -> None:
    """The 13 features of each observation row of ``obs`` (N, 6) into ``out`` (N, 13): what
    ``AgentInterface.features`` returns."""
    for i in range(obs.shape[0]):
        row = out[i]
        for j in range(6):
            row[j] = np.float64(obs[i, j])
        _phase(np.float64(obs[i, 2]), np.float64(obs[i, 3]), kp.roll_bound, kp.roll_log_scale, row, 6)
        _phase(np.float64(obs[i, 0]), np.float64(obs[i, 1]), kp.pitch_bound, kp.pitch_log_scale, row, 9)
        error = np.float64(obs[i, 4]) * OBS_LENGTH_SCALE
        row[12] = _sign(error) * math.log1p(abs(error) / kp.length_bound) / kp.length_log_scale


@jitable
def _command_for(accel: float, length: float, kp: InterfaceKernelParams) -> float:
    """``AgentInterface._command_for``: the normalized command asking for ``accel`` at ``length``."""
    command = accel / (kp.deploy_gain * length) if accel >= 0.0 else accel / kp.brake
    return _clip(command, -1.0, 1.0)


@jitable
def _reel_accel(command: float, length: float, kp: InterfaceKernelParams) -> float:
    """The reel acceleration the env's action map gives ``command`` at ``length`` (``reel_law_from_action``)."""
    a = _clip(command, -1.0, 1.0)
    gain = a * kp.deploy_gain if a >= 0.0 else 0.0
    offset = 0.0 if a >= 0.0 else a * kp.brake
    return gain * length + offset


@jitable
def _stop_guard(command: float, cap: float, length: float, rate: float, kp: InterfaceKernelParams) -> float:
    """``AgentInterface._guarded`` after the cap: the full brake, or the deployment at the cap, where ``command``
    held for one control step would leave no room to stop before a length stop less the margin."""
    accel = _reel_accel(command, length, kp)
    dt = kp.control_interval
    length_1 = length + rate * dt + 0.5 * accel * dt * dt
    rate_1 = rate + accel * dt
    room_up = _maximum(kp.upper_room - length_1, 0.0)
    if rate_1 > 0.0 and rate_1 * rate_1 > 2.0 * kp.brake * room_up:
        return -1.0
    k = kp.deploy_gain * cap  # Lddot = k L while deploying at the cap
    reach_sq = length_1 * length_1 - rate_1 * rate_1 / _maximum(k, 1e-300)
    if rate_1 < 0.0 and reach_sq < kp.lower_reach_sq:
        return cap
    return command


@njit
def commands_batch(
    output: npt.NDArray[np.float64],
    obs: npt.NDArray[np.floating],
    previous: npt.NDArray[np.float64],
    kp: InterfaceKernelParams,
    out: npt.NDArray[np.float64],
) -> None:
    """Per row, the env command for the agent's output u (``output`` (N, 1)) at observation ``obs`` (N, 6), moved
    within the step limit of the last command ``previous`` (N, 1): ``AgentInterface.command`` followed by
    ``AgentInterface.limit_step``, into ``out`` (N, 1)."""
    omega = kp.orbit_rate
    for i in range(obs.shape[0]):
        u = _clip(output[i, 0], -1.0, 1.0)
        # The numba twin of observation_to_state, operation for operation.
        theta = np.float64(obs[i, 0]) * OBS_ANGLE_SCALE
        theta_dot = np.float64(obs[i, 1]) * math.sqrt(3.0) * omega * OBS_ANGLE_SCALE
        phi = np.float64(obs[i, 2]) * OBS_ANGLE_SCALE
        phi_dot = np.float64(obs[i, 3]) * 2.0 * omega * OBS_ANGLE_SCALE
        length = kp.nominal_length + np.float64(obs[i, 4]) * OBS_LENGTH_SCALE
        length_dot = np.float64(obs[i, 5]) * OBS_LENGTH_RATE_SCALE
        static = tension_jit(theta, theta_dot, phi, phi_dot, length, 0.0, omega)
        cap = _clip(kp.cap_share * static / (kp.deploy_gain * length), 0.0, 1.0)
        if kp.reel_command:
            command = _stop_guard(_minimum(u, cap), cap, length, length_dot, kp)
        else:
            offset = u * abs(u) * kp.target_range if kp.quadratic else u * kp.target_range
            target = kp.nominal_length + offset
            w = kp.tracking_rate
            accel = w * w * (target - length) - 2.0 * w * length_dot
            command = _minimum(_command_for(accel, length, kp), cap)
        if kp.accel_step_limit != 0.0:
            last = _reel_accel(previous[i, 0], length, kp)
            wanted = _clip(_reel_accel(command, length, kp), last - kp.accel_step_limit, last + kp.accel_step_limit)
            command = _command_for(wanted, length, kp)
        out[i, 0] = command
