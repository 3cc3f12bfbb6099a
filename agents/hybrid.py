"""The "yoyo_finish" hybrid: a learned roll pump-down, finished by the yo-yo law.

The note's law spends most of an episode pumping roll down (about 5 of its
6.5 orbits on the "paper" scenario); its one-stroke pitch control and
two-step length control then finish in about one orbit.  In the hybrid, the
agent commands the tether while the roll metric is above the law's barrier
(Eq. 12a above Eq. 12b, i.e. the roll equivalent amplitude above
``phi_m = 0.01`` rad).  The first time it falls to the barrier, control
passes for the rest of the episode to the yo-yo law, started fresh from that
state (so it goes straight to pitch and length control, and pumps roll down
itself should roll grow again).  Every command, the agent's and the law's,
passes the ``safe_`` deployment cap of :func:`agents.sb3_vec_env.map_action`,
and the environment enforces its limits as always.

Training sees the hand-over as the end of the agent's episode: the
terminal reward is the law's measured time to capture from the hand-over
state, simulated here to the horizon (:func:`finish_with_yoyo`, one numba
loop over the environment's and the law's kernels, about 1 us per control
step).  The evaluation runs the same hybrid step by step
(:class:`YoYoFinisher`), so the time the agent is trained to minimize is the
capture time the benchmark measures.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.sb3_vec_env import deployment_cap
from baselines.yoyo import _NF, _NI, YoYoParams, YoYoPolicy, _yoyo_batch
from tether_env import RewardConfig, TetherParams, observation_to_state
from tether_env.dynamics import _njit, _tension_jit
from tether_env.task import (
    OBS_ANGLE_SCALE,
    OBS_LENGTH_RATE_SCALE,
    OBS_LENGTH_SCALE,
    KernelArgs,
    _step_batch,
)


def finish_threshold() -> float:
    """Roll equivalent amplitude at which control passes to the yo-yo law (rad): the ``phi_m`` of
    the law the hybrid uses (default :class:`~baselines.yoyo.YoYoParams`)."""
    return float(YoYoParams().residual_angle)


def handover_due(observation: npt.ArrayLike, params: TetherParams) -> npt.NDArray[np.bool_]:
    """Per observation row: True where the roll metric is at or below the yo-yo law's barrier,
    ``phi_dot^2 + 4 omega^2 phi^2 <= 4 omega^2 phi_m^2`` (the law then stops pumping roll)."""
    state = observation_to_state(np.asarray(observation, dtype=np.float32).reshape(-1, 6), params)
    w2 = params.orbit_rate**2
    phi_m = finish_threshold()
    # Written as the law's kernel writes it, so that both agree to the last bit at the barrier.
    e_roll = state.phi_dot * state.phi_dot + 4.0 * w2 * state.phi * state.phi
    return np.asarray(e_roll <= 4.0 * w2 * phi_m * phi_m)


class YoYoFinisher:
    """Per-sub-env hand-over to the yo-yo law, for acting step by step.

    :meth:`combine` takes the raw observations and the agent's env commands
    (already through its action map) and returns the commands to apply: the
    agent's until a sub-env's roll first reaches the barrier, the capped
    yo-yo law's from then on (the law's memory starts at the hand-over).
    """

    def __init__(self, params: TetherParams, safe_share: float) -> None:
        self.params = params
        self.safe_share = float(safe_share)
        self.law = YoYoPolicy(params)
        self.handed_over = np.zeros(0, dtype=np.bool_)

    def combine(
        self,
        observation: npt.NDArray[Any],
        agent_command: npt.NDArray[Any],
        episode_start: npt.NDArray[np.bool_] | None,
    ) -> npt.NDArray[np.float64]:
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, 6)
        n = obs.shape[0]
        if self.handed_over.shape != (n,):
            self.handed_over = np.zeros(n, dtype=np.bool_)
            starts = np.ones(n, dtype=np.bool_)
        else:
            starts = np.zeros(n, dtype=np.bool_) if episode_start is None else np.asarray(episode_start, bool)
        self.handed_over[starts.reshape(-1)] = False
        new = ~self.handed_over & handover_due(obs, self.params)
        self.handed_over |= new
        law_action, _ = self.law.predict(obs, episode_start=new, deterministic=True)
        capped = np.minimum(np.asarray(law_action, dtype=np.float64).reshape(n), self._cap(obs))
        law_command = capped.astype(np.float32).astype(np.float64)
        agent = np.asarray(agent_command, dtype=np.float64).reshape(n)
        return np.where(self.handed_over, law_command, agent).reshape(n, 1)

    def _cap(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        return deployment_cap(obs, self.params, share=self.safe_share).reshape(-1)


def finish_with_yoyo(
    state: npt.NDArray[np.float64],
    observation: npt.NDArray[np.float32],
    steps_left: npt.NDArray[np.int64],
    params: TetherParams,
    safe_share: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Run the capped yo-yo law from hand-over states to the end of their episodes.

    ``state`` (n, 6) is the physical state at the hand-over, ``observation``
    (n, 6) its observation (what the law sees), ``steps_left`` the control
    steps left before the horizon.  Returns per row ``last_outside``, the
    last step after the hand-over (1-based) at which the capture bounds did
    not hold (0: held from the hand-over on), and ``terminated_at``, the step
    at which the episode ended early (0: it ran to the horizon).  Exactly what
    :class:`YoYoFinisher` does in the environment.
    """
    states = np.ascontiguousarray(state, dtype=np.float64).reshape(-1, 6).copy()
    obs = np.ascontiguousarray(observation, dtype=np.float32).reshape(-1, 6).copy()
    left = np.ascontiguousarray(steps_left, dtype=np.int64).reshape(-1)
    n = states.shape[0]
    last_outside = np.zeros(n, dtype=np.int64)
    terminated_at = np.zeros(n, dtype=np.int64)
    if n == 0:
        return last_outside, terminated_at
    law = YoYoPolicy(params)
    kernel = KernelArgs.build(params, RewardConfig())
    _finish_batch(
        states,
        obs,
        left,
        kernel.step_args(),
        law._consts,
        params.orbit_rate,
        params.deploy_accel_gain,
        params.nominal_length,
        float(safe_share),
        OBS_ANGLE_SCALE,
        OBS_LENGTH_SCALE,
        OBS_LENGTH_RATE_SCALE,
        np.zeros(n, dtype=np.bool_),
        last_outside,
        terminated_at,
    )
    return last_outside, terminated_at


@_njit
def _finish_batch(
    state: npt.NDArray[np.float64],
    obs: npt.NDArray[np.float32],
    steps_left: npt.NDArray[np.int64],
    step_args: Any,
    law_consts: Any,
    omega: float,
    deploy_gain: float,
    nominal_length: float,
    safe_share: float,
    angle_scale: float,
    length_scale: float,
    rate_scale: float,
    captured: npt.NDArray[np.bool_],
    last_outside: npt.NDArray[np.int64],
    terminated_at: npt.NDArray[np.int64],
) -> None:
    n = state.shape[0]
    fmem = np.zeros((n, _NF))
    imem = np.zeros((n, _NI), dtype=np.int64)
    out = np.zeros(n, dtype=np.float32)
    action = np.zeros(n)
    active = steps_left > 0
    theta = np.zeros(n)
    theta_dot = np.zeros(n)
    phi = np.zeros(n)
    phi_dot = np.zeros(n)
    length = np.zeros(n)
    length_dot = np.zeros(n)
    gain = np.zeros(n)
    offset = np.zeros(n)
    cost = np.zeros(n)
    min_tension = np.zeros(n)
    length_accel = np.zeros(n)
    event = np.zeros(n, dtype=np.int8)
    elapsed = np.zeros(n)
    roll_energy = np.zeros(n)
    pitch_energy = np.zeros(n)
    roll_amp = np.zeros(n)
    pitch_amp = np.zeros(n)
    length_error = np.zeros(n)
    sqrt3 = math.sqrt(3.0)
    max_steps = 0
    for i in range(n):
        max_steps = max(max_steps, steps_left[i])
    for k in range(1, max_steps + 1):
        # What the law sees: the float32 observation scaled back (observation_to_state).
        for i in range(n):
            theta[i] = np.float64(obs[i, 0]) * angle_scale
            theta_dot[i] = np.float64(obs[i, 1]) * sqrt3 * omega * angle_scale
            phi[i] = np.float64(obs[i, 2]) * angle_scale
            phi_dot[i] = np.float64(obs[i, 3]) * 2.0 * omega * angle_scale
            length[i] = nominal_length + np.float64(obs[i, 4]) * length_scale
            length_dot[i] = np.float64(obs[i, 5]) * rate_scale
        _yoyo_batch(theta, theta_dot, phi, phi_dot, length, length_dot, fmem, imem, out, *law_consts)
        for i in range(n):
            static = _tension_jit(theta[i], theta_dot[i], phi[i], phi_dot[i], length[i], 0.0, omega)
            cap = min(1.0, max(0.0, safe_share * static / (deploy_gain * length[i])))
            action[i] = np.float64(np.float32(min(np.float64(out[i]), cap)))
        _step_batch(
            state, action, active, *step_args,
            gain, offset, obs, cost, min_tension, length_accel, event, elapsed,
            roll_energy, pitch_energy, roll_amp, pitch_amp, length_error, captured,
        )  # fmt: skip
        any_active = False
        for i in range(n):
            if not active[i]:
                continue
            if event[i] != 0:
                terminated_at[i] = k
                last_outside[i] = k
                active[i] = False
                continue
            if not captured[i]:
                last_outside[i] = k
            if k >= steps_left[i]:
                active[i] = False
            else:
                any_active = True
        if not any_active:
            break
