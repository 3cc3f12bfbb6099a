"""The "yoyo_finish" hybrid: a learned roll pump-down, finished by the yo-yo law.  All of it, here.

The note's law spends most of an episode pumping roll down (about 5 of its 6.5 orbits on the
"paper" scenario); its one-stroke pitch control and two-step length control then finish in about
one orbit.  In the hybrid, the agent commands the tether while the roll metric is above the law's
barrier (Eq. 12a above Eq. 12b, i.e. the roll equivalent amplitude above ``phi_m = 0.01`` rad,
:func:`handover_due`).  The first time it falls to the barrier, control passes for the rest of the
episode to the yo-yo law, started fresh from that state (so it goes straight to pitch and length
control, and pumps roll down itself should roll grow again).  Every command, the agent's and the
law's, passes the interface's deployment cap (:class:`~tether_env.envs.interface.AgentInterface`), and
the env enforces its limits as always.

* Acting: :class:`YoYoFinisher` combines the agent's commands with the law's, per sub-env.
* Training: :class:`HandoverObjective` is the learning problem, a vector-env wrapper: the
  hand-over ends the agent's episode, and its reward is the env's capture-time objective, with the law's finish
  from the hand-over state simulated to the horizon by :func:`finish_with_yoyo` (one numba loop
  over the env's and the law's kernels, exactly what :class:`YoYoFinisher` does in the env).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper

from baselines import LawParams, YoYoParams, YoYoPolicy, new_memory, record_commands, yoyo_batch
from tether_env import RewardConfig, TetherParams, observation_to_state, params_of
from tether_env.envs.interface import AgentInterface
from tether_env.jit import njit
from tether_env.physics.rigid_integrator import tension_jit
from tether_env.task.elastic import (
    ElasticKernelParams,
    ElasticStepBuffers,
    elastic_kernel_params,
    elastic_step_buffers,
    step_elastic_batch,
)
from tether_env.task.kernel import (
    OBS_ANGLE_SCALE,
    OBS_LENGTH_RATE_SCALE,
    OBS_LENGTH_SCALE,
    KernelParams,
    StepBuffers,
    kernel_params,
    log_excess_batch,
    step_buffers,
)
from tether_env.task.models import task_kernels, tether_model_of
from tether_env.task.rigid import step_batch


def handover_threshold() -> float:
    """Roll equivalent amplitude at which control passes to the yo-yo law (rad): the ``phi_m`` of the law
    the hybrid uses (default :class:`~baselines.YoYoParams`)."""
    return float(YoYoParams().residual_angle)


def handover_due(observation: npt.ArrayLike, params: TetherParams) -> npt.NDArray[np.bool_]:
    """Per observation row: True where the roll metric is at or below the yo-yo law's barrier,
    ``phi_dot^2 + 4 omega^2 phi^2 <= 4 omega^2 phi_m^2`` (the law then stops pumping roll)."""
    state = observation_to_state(np.asarray(observation, dtype=np.float32).reshape(-1, 6), params)
    w2 = params.orbit_rate**2
    phi_m = handover_threshold()
    # Written as the law's kernel writes it, so that both agree to the last bit at the barrier.
    e_roll = state.phi_dot * state.phi_dot + 4.0 * w2 * state.phi * state.phi
    return np.asarray(e_roll <= 4.0 * w2 * phi_m * phi_m)


class YoYoFinisher:
    """Per-sub-env hand-over to the yo-yo law, for acting step by step.

    :meth:`combine` takes the env's observations and the agent's env commands (already through the
    interface) and returns the commands to apply: the agent's until a sub-env's roll first reaches the
    barrier, the capped yo-yo law's from then on.  The law's strokes and events start at the hand-over;
    its stretch limits' memory (elastic tether) follows the reel from the episode start, whoever commands
    it, so that the law takes over a reel that may still be accelerating, and ringing, as it is.
    """

    def __init__(self, interface: AgentInterface) -> None:
        self.interface = interface
        self.params = interface.params
        self.law = YoYoPolicy(self.params)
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
        starts = starts.reshape(-1)
        self.handed_over[starts] = False
        new = ~self.handed_over & handover_due(obs, self.params)
        self.handed_over |= new
        self.law.take_over(new)
        law_action, _ = self.law.predict(obs, episode_start=starts, deterministic=True)
        capped = np.minimum(np.asarray(law_action, dtype=np.float64).reshape(n), self.interface.deployment_cap(obs))
        law_command = capped.astype(np.float32).astype(np.float64)
        # Both as the env will get them (float32 actions), so that what remembers the command (the law, the
        # interface's step limit in LearnedPolicy's state) remembers what was applied.
        agent = np.asarray(agent_command, dtype=np.float64).reshape(n).astype(np.float32).astype(np.float64)
        command = np.where(self.handed_over, law_command, agent)
        self.law.applied(obs, command)
        return command.reshape(n, 1)


def finish_with_yoyo(
    state: npt.NDArray[np.float64],
    observation: npt.NDArray[np.float32],
    steps_left: npt.NDArray[np.int64],
    interface: AgentInterface,
    reel_accel: npt.NDArray[np.float64] | None = None,
    law_memory: tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]] | None = None,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Run the capped yo-yo law from hand-over states to the end of their episodes.

    ``state`` (n, 6), or (n, 8) for the elastic tether, is the physical state at the hand-over,
    ``observation`` (n, 6) its observation (what the law sees), ``steps_left`` the control steps left
    before the horizon; ``reel_accel`` (n,) the elastic reel's acceleration at the hand-over (its slew
    limit's state; zeros if None); ``law_memory`` the law's memory rows (fmem, imem) to start from
    (:meth:`~baselines.YoYoPolicy.reel_memory` of a law that followed the reel; None: a fresh law).
    Returns per row ``last_outside``, the last step after the hand-over (1-based) at which the capture
    bounds did not hold (0: held from the hand-over on), and ``terminated_at``, the step at which the
    episode ended early (0: it ran to the horizon).  Exactly what :class:`YoYoFinisher` does in the
    environment.
    """
    params = interface.params
    kernels = task_kernels(params, RewardConfig(), 0)
    states = np.ascontiguousarray(state, dtype=np.float64).reshape(-1, kernels.width).copy()
    obs = np.ascontiguousarray(observation, dtype=np.float32).reshape(-1, 6).copy()
    left = np.ascontiguousarray(steps_left, dtype=np.int64).reshape(-1)
    n = states.shape[0]
    last_outside = np.zeros(n, dtype=np.int64)
    terminated_at = np.zeros(n, dtype=np.int64)
    if n == 0:
        return last_outside, terminated_at
    law = YoYoPolicy(params).kernel_params
    share = float(interface.cap_share)
    fmem, imem = new_memory(n)
    if law_memory is not None:
        fmem[:], imem[:] = law_memory
    memory = (fmem, imem, np.zeros(n, dtype=np.float32), np.zeros((n, 6)))
    elastic: tuple[ElasticKernelParams, ElasticStepBuffers] | None = None
    if tether_model_of(params).has_reel:
        ekernel = elastic_kernel_params(params, RewardConfig())
        ebuf = elastic_step_buffers(n)
        if reel_accel is not None:
            ebuf.reel_accel[:] = np.asarray(reel_accel, dtype=np.float64).reshape(n)
        kernel, buf, elastic = ekernel.task, ebuf.task, (ekernel, ebuf)
    else:
        kernel, buf = kernel_params(params, RewardConfig()), step_buffers(n)
    _finish_batch(states, obs, left, kernel, (law, share, memory), buf, last_outside, terminated_at, elastic)
    return last_outside, terminated_at


LawMemory = tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.float32], npt.NDArray[np.float64]]
"""The simulated finish's law memory: the law's fmem, imem, its normalized actions, the state it sees."""


@njit
def _law_actions(
    obs: npt.NDArray[np.float32],
    memory: LawMemory,
    action: npt.NDArray[np.float64],
    kernel: KernelParams,
    law: LawParams,
    cap_share: float,
) -> None:
    """The capped law's env actions from the observations (``memory``: the law's fmem, imem, out, and the
    state it sees); the law remembers the capped commands as applied (YoYoFinisher's ``applied``)."""
    fmem, imem, out, seen = memory
    omega = kernel.integrator.orbit_rate
    sqrt3 = math.sqrt(3.0)
    n = obs.shape[0]
    # What the law sees: the float32 observation scaled back (the numba twin of observation_to_state).
    for i in range(n):
        seen[i, 0] = np.float64(obs[i, 0]) * OBS_ANGLE_SCALE
        seen[i, 1] = np.float64(obs[i, 1]) * sqrt3 * omega * OBS_ANGLE_SCALE
        seen[i, 2] = np.float64(obs[i, 2]) * OBS_ANGLE_SCALE
        seen[i, 3] = np.float64(obs[i, 3]) * 2.0 * omega * OBS_ANGLE_SCALE
        seen[i, 4] = kernel.nominal_length + np.float64(obs[i, 4]) * OBS_LENGTH_SCALE
        seen[i, 5] = np.float64(obs[i, 5]) * OBS_LENGTH_RATE_SCALE
    yoyo_batch(seen, fmem, imem, out, law)
    for i in range(n):
        # The numba twin of AgentInterface.deployment_cap.
        static = tension_jit(seen[i, 0], seen[i, 1], seen[i, 2], seen[i, 3], seen[i, 4], 0.0, omega)
        cap = min(1.0, max(0.0, cap_share * static / (kernel.deploy_gain * seen[i, 4])))
        action[i] = np.float64(np.float32(min(np.float64(out[i]), cap)))
    record_commands(seen, action, fmem, law)


@njit
def _tally(
    k: int,
    buf: StepBuffers,
    active: npt.NDArray[np.bool_],
    steps_left: npt.NDArray[np.int64],
    last_outside: npt.NDArray[np.int64],
    terminated_at: npt.NDArray[np.int64],
) -> bool:
    """Record step k's outcome of the active rows; True while any row still runs."""
    any_active = False
    for i in range(active.shape[0]):
        if not active[i]:
            continue
        if buf.integration.event[i] != 0:
            terminated_at[i] = k
            last_outside[i] = k
            active[i] = False
            continue
        if not buf.captured[i]:
            last_outside[i] = k
        if k >= steps_left[i]:
            active[i] = False
        else:
            any_active = True
    return any_active


@njit
def _finish_batch(
    state: npt.NDArray[np.float64],
    obs: npt.NDArray[np.float32],
    steps_left: npt.NDArray[np.int64],
    kernel: KernelParams,
    finisher: tuple[LawParams, float, LawMemory],
    buf: StepBuffers,
    last_outside: npt.NDArray[np.int64],
    terminated_at: npt.NDArray[np.int64],
    elastic: tuple[ElasticKernelParams, ElasticStepBuffers] | None,
) -> None:
    """The capped law from ``state`` to each row's last step.  ``elastic``: None for the rigid tether;
    for the elastic one its kernel and buffers, whose ``task`` parts are ``kernel`` and ``buf`` (numba
    compiles one branch per tether: the ``is None`` test on an argument is settled at compile time)."""
    law, cap_share, memory = finisher
    n = state.shape[0]
    action = np.zeros(n)
    active = steps_left > 0
    for k in range(1, np.max(steps_left) + 1):
        _law_actions(obs, memory, action, kernel, law, cap_share)
        if elastic is None:
            step_batch(state, action, active, kernel, buf)
        else:
            step_elastic_batch(state, action, active, elastic[0], elastic[1])
        obs[:, :] = buf.obs
        if not _tally(k, buf, active, steps_left, last_outside, terminated_at):
            break


class HandoverObjective(VectorWrapper):
    """The hybrid's learning problem, over a ``SAME_STEP`` :class:`~tether_env.TetherLibrationVectorEnv`.

    ``objective`` is a :class:`~tether_env.RewardConfig` with ``objective="capture_time"``: the env's
    capture-time objective (its ``roll_cost``, ``pitch_cost``, ``length_cost`` and ``termination_penalty``),
    charged in orbits from the env's step records with the env kernel's own log excess
    (:func:`tether_env.task.kernel.log_excess_batch`: bound the capture bound, capped as the env caps it):
    ``-dt`` per control step (dt = :attr:`KernelParams.step_orbits`, one control interval in orbits; while
    the agent acts the roll is above the barrier, outside the capture bounds) less ``dt * roll_cost *
    l(A_roll)`` and the pitch and length charges; at the hand-over, minus the law's simulated time from
    there to capture (the whole remaining horizon if it does not capture, plus ``termination_penalty`` if the
    episode ends early); a termination while the agent acts costs the remaining horizon plus
    ``termination_penalty``.  Unlike the env's own, time paid in a lump at the end of the agent's episode
    is paid as the discounted sum of the per-step costs it stands for (discount ``gamma``), so that the
    discounted return is a monotone function of the total capture time (a plain sum would make a late
    hand-over look cheaper under discounting); the termination penalty is a lump sum.

    A hand-over ends the sub-env's episode as a termination (the tail is in the reward, nothing is left
    to bootstrap): its last observation is in ``info["final_obs"]``, and it starts a new episode in the
    same step, as a ``SAME_STEP`` autoreset does.  New episodes that start at or below the barrier are
    redrawn: the law alone would fly them, and the agent has nothing to learn there.
    ``info["handover"]`` and ``info["tail_reward"]`` (orbits) report the hand-overs.
    """

    def __init__(self, env: VectorEnv, interface: AgentInterface, gamma: float, objective: RewardConfig) -> None:
        if env.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("HandoverObjective needs a vector env in AutoresetMode.SAME_STEP")
        if not isinstance(objective, RewardConfig) or objective.objective != "capture_time":
            raise ValueError(f"HandoverObjective's objective must be a capture_time RewardConfig, got {objective!r}")
        super().__init__(env)
        self.interface = interface
        self.params = params_of(env)
        self.gamma = float(gamma)
        self.objective = objective
        kernel = kernel_params(self.params, objective)
        self._dt = kernel.step_orbits
        self._charges = [
            (weight, key, bound, cap)
            for weight, key, bound, cap in (
                (objective.roll_cost, "roll_amplitude", kernel.capture_roll, kernel.roll_log_cap),
                (objective.pitch_cost, "pitch_amplitude", kernel.capture_pitch, kernel.pitch_log_cap),
                (objective.length_cost, "length_error", kernel.capture_length, kernel.length_log_cap),
            )
            if weight > 0.0
        ]
        self._law = YoYoPolicy(self.params)
        self._follow = bool(self._law.kernel_params.reel.enabled)
        self._obs: npt.NDArray[np.float32] | None = None

    def reset(self, *, seed: Any = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        obs, info = self._redraw(obs, info, np.ones(self.num_envs, dtype=np.bool_))
        self._law.reset()
        self._obs = np.asarray(obs, dtype=np.float32).copy()
        return obs, info

    def _follow_reel(self, actions: Any) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """The law's reel memory after the agent's ``actions`` from the last observations (see the class docs)."""
        if self._obs is None:
            raise RuntimeError("HandoverObjective: step() before reset()")
        self._law.predict(self._obs, deterministic=True)
        self._law.applied(self._obs, actions)
        return self._law.reel_memory()

    def _redraw(self, obs: Any, info: dict[str, Any], new: npt.NDArray[np.bool_]) -> tuple[Any, dict[str, Any]]:
        redraw = new & handover_due(obs, self.params)
        while redraw.any():
            obs, info = self.env.reset(options={"reset_mask": redraw})
            redraw = redraw & handover_due(obs, self.params)
        return obs, info

    def _discounted(self, steps: npt.ArrayLike) -> npt.NDArray[np.float64]:
        m = np.asarray(steps, dtype=np.float64)
        g = self.gamma
        return m if g == 1.0 else (1.0 - g**m) / (1.0 - g)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        memory = self._follow_reel(actions) if self._follow else None
        obs, env_reward, terminated, truncated, info = self.env.step(actions)
        dones = terminated | truncated
        step_info = info["final_info"] if dones.any() else info
        dt = self._dt
        reward = np.full(self.num_envs, -dt)
        for weight, key, bound, cap in self._charges:
            reward -= dt * weight * log_excess_batch(np.abs(np.asarray(step_info[key], dtype=np.float64)), bound, cap)
        # The env pays -(1 + steps left) at a termination: this step and every remaining one.
        lost = -env_reward[terminated]
        reward[terminated] = -dt * self._discounted(lost) - self.objective.termination_penalty
        handover = ~dones & handover_due(obs, self.params)
        tail = np.zeros(self.num_envs)
        if handover.any():
            tail, finish_reward = self._finish(obs, handover, memory)
            reward += finish_reward
        ended = dones | handover
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(ended):
            final_obs[i] = info["final_obs"][i] if dones[i] else obs[i].copy()
        if handover.any():
            obs, info = self.env.reset(options={"reset_mask": handover})
        if ended.any():
            obs, info = self._redraw(obs, info, ended)
            if self._follow:
                self._law.reset(ended)
        self._obs = np.asarray(obs, dtype=np.float32).copy()
        info = {
            **{k: v for k, v in info.items() if k not in ("final_obs", "_final_obs", "final_info", "_final_info")},
            "handover": handover,
            "tail_reward": tail,
        }
        if ended.any():
            info.update(final_obs=final_obs, _final_obs=ended, final_info=step_info, _final_info=ended)
        return obs, reward, terminated | handover, truncated, info

    def _finish(
        self,
        obs: npt.NDArray[np.float32],
        handover: npt.NDArray[np.bool_],
        memory: tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]] | None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The simulated finish of the handed-over sub-envs: (tail in orbits, its learning reward)."""
        venv = self.env.unwrapped
        idx = np.flatnonzero(handover)
        steps_left = venv.max_episode_steps - venv.elapsed_steps[idx]  # type: ignore[attr-defined]
        state = np.column_stack(venv.state)[idx]  # type: ignore[attr-defined]
        reel_accel = venv.reel_accel[idx]  # type: ignore[attr-defined]
        law_memory = None if memory is None else (memory[0][idx], memory[1][idx])
        last_outside, terminated_at = finish_with_yoyo(
            state, obs[idx], steps_left, self.interface, reel_accel, law_memory
        )
        failed = terminated_at > 0
        tail_steps = np.where(failed, steps_left, last_outside)
        penalty = np.where(failed, self.objective.termination_penalty, 0.0)
        tail = np.zeros(self.num_envs)
        reward = np.zeros(self.num_envs)
        tail[idx] = -tail_steps * self._dt - penalty
        reward[idx] = -self._dt * self.gamma * self._discounted(tail_steps) - penalty
        return tail, reward
