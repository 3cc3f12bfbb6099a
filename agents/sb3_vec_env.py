"""Stable-Baselines3 ``VecEnv`` over the native batched environment.

SB3 cannot take a Gymnasium ``VectorEnv``; this adapter drives
:class:`~tether_env.TetherLibrationVectorEnv` (all sub-envs in one compiled
call) in its ``SAME_STEP`` autoreset mode and speaks SB3's protocol: ``dones``
merges terminated and truncated, ``info["TimeLimit.truncated"]`` marks horizon
truncations (SB3 bootstraps those and not terminations), and
``info["terminal_observation"]`` carries the last observation of a finished
episode.  An optional agent-side action map turns the policy's output into
the environment's normalized command; the environment clips and enforces its
limits either way.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from tether_env import RewardConfig, Scenario, TetherLibrationVectorEnv, TetherParams, observation_to_state
from tether_env.dynamics import tension_per_mass

ACTION_MAPS = ("direct", "symmetric", "safe_symmetric", "safe_cubic", "target_length")

#: ``"target_length"`` map: the policy output u in [-1, 1] asks for the length
#: ``L_nom + u * TARGET_LENGTH_RANGE`` (m) ...
TARGET_LENGTH_RANGE = 200.0
#: ... tracked by a critically damped PD law of this bandwidth (rad/s): a 100-m error
#: asks for about the c = 2.25 deployment limit at 1 km (omega_c^2 * 100 m = 2.1e-3 m/s^2).
TARGET_TRACKING_RATE = 4.6e-3

#: Share of the static tension (the tension with Lddot = 0) that a
#: "safe_symmetric" deployment command may use up; the rest is the margin that
#: covers the tension changes within one held control interval.
SAFE_TENSION_SHARE = 0.75


def map_action(
    policy_action: npt.NDArray[Any],
    action_map: str,
    params: TetherParams,
    observation: npt.NDArray[Any] | None = None,
) -> npt.NDArray[np.float64]:
    """Map a policy output in [-1, 1] to the environment's normalized command.

    ``"direct"``: unchanged.  ``"symmetric"``: the negative half is scaled so
    that -1 commands the same magnitude as the deployment limit at the
    nominal length, ``-c omega^2 L_nom``, instead of the reel's full braking
    limit (about 47 times larger); a learning agent then explores both
    directions at the same physical scale.  ``"safe_symmetric"``: as
    "symmetric", and a deployment command is capped at
    ``SAFE_TENSION_SHARE`` of the static tension computed from the
    observation, ``Lddot <= 0.75 * T0/m`` (at zero libration
    ``T0/m = 3 omega^2 L``, so the cap equals the c = 2.25 limit there and is
    lower where librations or a pitch rate against the orbit lower the
    tension).  ``"safe_cubic"``: the negative half is ``-|u|^3`` of the full
    braking limit (fine resolution near zero, full authority at -1, e.g.
    u = -0.28 is the deployment limit's magnitude), with the same deployment
    cap.  ``"target_length"``: u asks for a tether length,
    ``L* = L_nom + u * TARGET_LENGTH_RANGE``, and a critically damped PD law
    tracks it, ``Lddot = w_c^2 (L* - L) - 2 w_c Ldot`` with
    ``w_c = TARGET_TRACKING_RATE``, scaled to the env command (deployment side
    as a share of ``c omega^2 L``, retraction side of the brake), with the
    same deployment cap; exploration noise then moves the tether by metres,
    not by integrated random accelerations.  The safe maps and
    "target_length" need ``observation``.  The environment's limits are the
    same under every map; these only shape what the agent asks for.
    """
    u = np.clip(np.asarray(policy_action, dtype=np.float64), -1.0, 1.0)
    if action_map == "direct":
        return u
    if action_map not in ACTION_MAPS:
        raise ValueError(f"unknown action_map {action_map!r}; choose one of {ACTION_MAPS}")
    if action_map == "target_length":
        if observation is None:
            raise ValueError(f"action_map {action_map!r} needs the observation")
        state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), params)
        length = state.length.reshape(u.shape)
        length_dot = state.length_dot.reshape(u.shape)
        target = params.nominal_length + u * TARGET_LENGTH_RANGE
        w = TARGET_TRACKING_RATE
        accel = w * w * (target - length) - 2.0 * w * length_dot
        command = np.where(accel >= 0.0, accel / (params.deploy_accel_gain * length), accel / params.brake_accel_limit)
        command = np.clip(command, -1.0, 1.0)
        return np.minimum(command, deployment_cap(observation, params).reshape(command.shape))
    if action_map == "safe_cubic":
        mapped = np.where(u < 0.0, u * u * u, u)
    else:
        scale = params.deploy_accel_gain * params.nominal_length / params.brake_accel_limit
        mapped = np.where(u < 0.0, u * scale, u)
    if action_map != "symmetric":
        if observation is None:
            raise ValueError(f"action_map {action_map!r} needs the observation")
        mapped = np.minimum(mapped, deployment_cap(observation, params).reshape(mapped.shape))
    return mapped


def deployment_cap(
    observation: npt.NDArray[Any], params: TetherParams, share: float = SAFE_TENSION_SHARE
) -> npt.NDArray[np.float64]:
    """Largest normalized deployment command of the "safe_" maps, per observation row:
    ``share`` (default ``SAFE_TENSION_SHARE``) of the static tension over the deployment limit, in [0, 1]."""
    state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(-1, 6), params)
    static = tension_per_mass(
        state.theta, state.theta_dot, state.phi, state.phi_dot, state.length, 0.0, params.orbit_rate
    )
    return np.clip(share * static / (params.deploy_accel_gain * state.length), 0.0, 1.0)


OBS_FEATURES = ("raw", "phase")
BASE_POLICIES = ("none", "yoyo", "yoyo_finish")

#: Equivalent amplitude (rad) that the observation maps to a radius of 1.
_OBS_AMPLITUDE = 0.2


def observation_features(
    observation: npt.NDArray[Any], obs_features: str, params: TetherParams
) -> npt.NDArray[np.float32]:
    """What the agent sees, computed from the environment's observation.

    ``"raw"``: the observation itself (6 values).  ``"phase"``: the 6 values,
    then for roll and for pitch the phase of the linear libration (cos, sin:
    the observation pairs on the unit circle) and its log amplitude,
    ``log(A / A_capture) / log(0.2 rad / A_capture)`` (1 at 0.2 rad, 0 at the
    capture bound, clipped to [-3, 2]), then the signed log length error
    ``sign(dL) log(1 + |dL| / dL_capture) / log(1 + 100 m / dL_capture)``
    (13 values).  The phase and log amplitude keep the stroke timing readable
    when the libration is small, where the raw values shrink to zero.
    """
    obs = np.asarray(observation, dtype=np.float64)
    if obs_features == "raw":
        return obs.astype(np.float32)
    if obs_features != "phase":
        raise ValueError(f"unknown obs_features {obs_features!r}; choose one of {OBS_FEATURES}")
    single = obs.ndim == 1
    batch = obs.reshape(-1, 6)
    columns = [batch]
    for angle, rate, bound in ((2, 3, params.capture_roll_amplitude), (0, 1, params.capture_pitch_amplitude)):
        radius = np.hypot(batch[:, angle], batch[:, rate])
        safe = np.where(radius > 0.0, radius, 1.0)
        cos = np.where(radius > 0.0, batch[:, angle] / safe, 0.0)
        sin = np.where(radius > 0.0, batch[:, rate] / safe, 0.0)
        amplitude = np.maximum(radius * _OBS_AMPLITUDE, 1e-12)
        log_amp = np.clip(np.log(amplitude / bound) / np.log(_OBS_AMPLITUDE / bound), -3.0, 2.0)
        columns.append(np.stack([cos, sin, log_amp], axis=1))
    error = batch[:, 4] * 100.0
    bound = params.capture_length_error
    columns.append((np.sign(error) * np.log1p(np.abs(error) / bound) / np.log1p(100.0 / bound)).reshape(-1, 1))
    out = np.concatenate(columns, axis=1).astype(np.float32)
    return out[0] if single else out


def feature_space(obs_features: str, params: TetherParams, base_policy: str = "none") -> spaces.Box:
    """Observation space of :func:`observation_features` (plus the base policy's action
    as a last column when there is a base policy)."""
    space = _feature_space(obs_features, params)
    if base_policy in ("none", "yoyo_finish"):
        return space
    if base_policy not in BASE_POLICIES:
        raise ValueError(f"unknown base_policy {base_policy!r}; choose one of {BASE_POLICIES}")
    low = np.concatenate([space.low, [-1.0]]).astype(np.float32)
    high = np.concatenate([space.high, [1.0]]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def combine_residual(
    base_action: npt.NDArray[Any],
    policy_action: npt.NDArray[Any],
    residual_scale: float,
    action_map: str,
    params: TetherParams,
    observation: npt.NDArray[Any],
) -> npt.NDArray[np.float64]:
    """Env command of a residual policy: ``base + residual_scale * u``, clipped to
    [-1, 1], then (for the "safe_" maps) the deployment cap of :func:`map_action`."""
    u = np.clip(np.asarray(policy_action, dtype=np.float64), -1.0, 1.0)
    total = np.clip(np.asarray(base_action, dtype=np.float64).reshape(u.shape) + residual_scale * u, -1.0, 1.0)
    if action_map.startswith("safe_") or action_map == "target_length":
        return np.minimum(total, deployment_cap(observation, params).reshape(total.shape))
    return total


def _feature_space(obs_features: str, params: TetherParams) -> spaces.Box:
    from tether_env.env import observation_space

    base = observation_space(params)
    if obs_features == "raw":
        return base
    if obs_features != "phase":
        raise ValueError(f"unknown obs_features {obs_features!r}; choose one of {OBS_FEATURES}")
    length_high = float(np.log1p(1000.0 / params.capture_length_error) / np.log1p(100.0 / params.capture_length_error))
    low = np.concatenate([base.low, [-1, -1, -3, -1, -1, -3, -length_high]]).astype(np.float32)
    high = np.concatenate([base.high, [1, 1, 2, 1, 1, 2, length_high]]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class TetherSB3VecEnv(VecEnv):
    """SB3 vectorized environment of ``num_envs`` tether systems stepped together.

    ``shaping > 0`` adds potential-based reward shaping (Ng, Harada and Russell,
    1999) to the reward SB3 learns from, ``gamma * Phi(s') - Phi(s)`` with
    :meth:`potential`: an immediate credit for every step that lowers the
    libration, which the step cost alone pays back only slowly.  The
    ``episode`` records in ``info`` keep the environment's own return.
    """

    def __init__(
        self,
        num_envs: int,
        params: TetherParams | None = None,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        action_map: str = "direct",
        obs_features: str = "raw",
        shaping: float = 0.0,
        gamma: float = 0.99,
        base_policy: str = "none",
        residual_scale: float = 0.2,
        violation_penalty: float = 12.0,
        action_repeat: int = 1,
        roll_cost: float = 0.0,
        pitch_cost: float = 0.0,
    ) -> None:
        for name, value in (("roll_cost", roll_cost), ("pitch_cost", pitch_cost)):
            if not (value >= 0.0 and np.isfinite(value)):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        self.roll_cost = float(roll_cost)
        self.pitch_cost = float(pitch_cost)
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.action_repeat = int(action_repeat)
        if not (violation_penalty >= 0.0 and np.isfinite(violation_penalty)):
            raise ValueError(f"violation_penalty must be a finite number >= 0, got {violation_penalty!r}")
        if base_policy not in BASE_POLICIES:
            raise ValueError(f"unknown base_policy {base_policy!r}; choose one of {BASE_POLICIES}")
        if not (0.0 < residual_scale <= 2.0):
            raise ValueError(f"residual_scale must be in (0, 2], got {residual_scale!r}")
        if not (shaping >= 0.0 and np.isfinite(shaping)):
            raise ValueError(f"shaping must be a finite number >= 0, got {shaping!r}")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
        if obs_features not in OBS_FEATURES:
            raise ValueError(f"unknown obs_features {obs_features!r}; choose one of {OBS_FEATURES}")
        if action_map not in ACTION_MAPS:
            raise ValueError(f"unknown action_map {action_map!r}; choose one of {ACTION_MAPS}")
        self.venv = TetherLibrationVectorEnv(
            num_envs=num_envs,
            params=params,
            scenario=scenario,
            reward=reward,
            autoreset_mode=AutoresetMode.SAME_STEP,
        )
        self.params = self.venv.params
        self.action_map = action_map
        self.obs_features = obs_features
        self.shaping = float(shaping)
        self.base_policy = base_policy
        self.residual_scale = float(residual_scale)
        self._base: Any = None
        if base_policy == "yoyo":
            from baselines import YoYoPolicy

            self._base = YoYoPolicy(self.venv)
        self.finish = base_policy == "yoyo_finish"
        self.violation_penalty = float(violation_penalty)
        self._step_orbits = self.params.control_interval / self.params.orbit_period
        if self.finish:
            from agents.hybrid import finish_threshold

            self._finish_threshold = finish_threshold()
        self._base_action = np.zeros((num_envs, 1))
        self.gamma = float(gamma)
        self._potential = np.zeros(num_envs)
        self.render_mode = None
        super().__init__(num_envs, feature_space(obs_features, self.params, base_policy), self.venv.single_action_space)
        self._actions: npt.NDArray[np.float64] = np.zeros((num_envs, 1))
        self._policy_action: npt.NDArray[Any] = np.zeros((num_envs, 1))
        self._last_obs: npt.NDArray[np.float32] = np.zeros((num_envs, 6), dtype=np.float32)
        self._returns = np.zeros(num_envs)
        self._lengths = np.zeros(num_envs, dtype=np.int64)

    # -- VecEnv protocol -----------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        seeds = self._seeds
        seed_arg: list[int | None] | None = None if all(s is None for s in seeds) else list(seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seed_arg, options=options)
        self.reset_infos = self._split_info(info)
        self._reset_seeds()
        self._reset_options()
        if self.finish:
            obs, info = self._skip_finished_starts(obs, info, np.ones(self.num_envs, dtype=np.bool_))
        self._last_obs = obs
        self._potential = self.potential(info)
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return self._agent_obs(obs, np.ones(self.num_envs, dtype=np.bool_))

    def step_async(self, actions: np.ndarray) -> None:
        self._policy_action = np.asarray(actions).reshape(self.num_envs, 1)
        self._map_actions(self._policy_action)

    def _map_actions(self, policy_action: npt.NDArray[Any]) -> None:
        """Env commands for the policy's output, through the action map (with the current observation)."""
        if self._base is None:
            self._actions = map_action(policy_action, self.action_map, self.params, self._last_obs)
        else:
            self._actions = combine_residual(
                self._base_action, policy_action, self.residual_scale, self.action_map, self.params, self._last_obs
            )

    def step_wait(self) -> VecEnvStepReturn:
        """One agent step: ``action_repeat`` env steps with the policy's output held (the action
        map is applied at every env step, with that step's observation).  The rewards of the env
        steps are summed.  A sub-env whose episode ends within the block reports that step's
        ``done`` and info; its new episode coasts (command 0, free libration) for the rest of the
        block and starts with the next agent step."""
        if self.action_repeat == 1:
            return self._env_step()
        n = self.num_envs
        total = np.zeros(n, dtype=np.float32)
        ended = np.zeros(n, dtype=np.bool_)
        block_infos: list[dict[str, Any]] = [{} for _ in range(n)]
        features: Any = None
        for j in range(self.action_repeat):
            if j > 0:
                self._map_actions(self._policy_action)
                self._actions[ended] = 0.0
            features, reward, dones, infos = self._env_step()
            live = ~ended
            total[live] += reward[live]
            for i in np.flatnonzero(live):
                block_infos[i] = infos[i]
            ended |= dones
        return features, total, ended, block_infos

    def _env_step(self) -> VecEnvStepReturn:
        if self.finish:
            return self._step_wait_finish()
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._last_obs = obs
        dones = terminated | truncated
        self._returns += reward
        self._lengths += 1
        step_info = info.get("final_info", info) if dones.any() else info
        infos = self._split_info(step_info)
        if self.shaping > 0.0:
            # Potential-based shaping, gamma * Phi(s') - Phi(s), with s' the last state of a
            # finished episode (not 0, so that ending an episode never refunds its potential).
            next_potential = self.potential(step_info)
            learn_reward = reward + self.gamma * next_potential - self._potential
            self._potential = np.where(dones, self.potential(info), next_potential)
        else:
            learn_reward = reward
        terminal_obs: dict[int, npt.NDArray[np.float32]] = {}
        for i in np.flatnonzero(dones):
            terminal = observation_features(info["final_obs"][i], self.obs_features, self.params)
            if self._base is not None:
                # The last base action (the base policy restarts with the new episode).
                terminal = np.append(terminal, np.float32(self._base_action[i, 0]))
            terminal_obs[int(i)] = terminal
        self._close_episodes(infos, terminal_obs, terminated, truncated)
        features = self._agent_obs(obs, dones)
        return features, learn_reward.astype(np.float32), dones, infos

    # -- "yoyo_finish": the agent's episode ends where the yo-yo law takes over ---------------

    def _step_wait_finish(self) -> VecEnvStepReturn:
        """One step of the hybrid's learning problem (see :mod:`agents.hybrid`).

        The reward is the capture-time objective in orbits: one control interval
        per agent step; at the hand-over, the law's simulated time from there to
        capture (the whole remaining horizon if it does not capture, plus
        ``violation_penalty`` if the episode ends early); a termination while
        the agent acts costs the remaining horizon plus ``violation_penalty``.
        Time paid in a lump at the end of the agent's episode is paid as the
        discounted sum of the per-step costs it stands for, so that the
        discounted return is a monotone function of the total capture time (a
        plain sum would make a late hand-over look cheaper under discounting);
        the violation penalty is a lump sum.  ``roll_cost`` k > 0 adds
        ``-k dt ln(A_roll / 0.01 rad)`` per step while the agent acts, and
        ``pitch_cost`` the same for the pitch amplitude (not part of the
        objective: denser signals).  ``info["episode"]["r"]`` is the
        undiscounted objective, minus the capture time (less one step) in orbits.
        """
        from agents.hybrid import finish_with_yoyo, handover_due

        venv = self.venv
        horizon = venv.max_episode_steps
        obs, env_reward, terminated, truncated, info = venv.step(self._actions)
        dones = terminated | truncated
        step_info = info.get("final_info", info) if dones.any() else info
        dt = self._step_orbits
        # Discount per env step (the agent's gamma spans action_repeat env steps).
        g = self.gamma ** (1.0 / self.action_repeat)

        def discounted(steps: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
            m = np.asarray(steps, dtype=np.float64)
            return m if g == 1.0 else (1.0 - g**m) / (1.0 - g)

        learn_reward = np.full(self.num_envs, -dt)
        objective = np.full(self.num_envs, -dt)
        if self.roll_cost > 0.0:
            # A per-step charge on the log roll amplitude: the time objective alone is too weak a
            # signal under discounting when the capture takes several discount horizons.
            ratio = np.maximum(np.asarray(step_info["roll_amplitude"]) / self._finish_threshold, 1.0)
            learn_reward -= dt * self.roll_cost * np.log(ratio)
        if self.pitch_cost > 0.0:
            # Pitch pumped up while the agent acts is the law's to remove, and a large one takes long.
            ratio = np.maximum(np.asarray(step_info["pitch_amplitude"]) / self._finish_threshold, 1.0)
            learn_reward -= dt * self.pitch_cost * np.log(ratio)
        # The env pays -(1 + steps left) at a termination: this step and every remaining one.
        lost = -env_reward[terminated]
        learn_reward[terminated] = -dt * discounted(lost) - self.violation_penalty
        objective[terminated] = -dt * lost - self.violation_penalty
        handover = ~dones & handover_due(obs, self.params)
        tail = np.zeros(self.num_envs)
        if handover.any():
            idx = np.flatnonzero(handover)
            steps_left = horizon - venv.elapsed_steps[idx]
            last_outside, terminated_at = finish_with_yoyo(
                np.column_stack(venv.state)[idx], obs[idx], steps_left, self.params, SAFE_TENSION_SHARE
            )
            failed = terminated_at > 0
            tail_steps = np.where(failed, steps_left, last_outside)
            penalty = np.where(failed, self.violation_penalty, 0.0)
            tail[idx] = -tail_steps * dt - penalty
            objective[idx] += tail[idx]
            learn_reward[idx] += -dt * g * discounted(tail_steps) - penalty
        self._returns += objective
        if self.shaping > 0.0:
            next_potential = self.potential(step_info)
            learn_reward = learn_reward + self.gamma * next_potential - self._potential
        final_obs = info.get("final_obs")
        infos = self._split_info(step_info)
        ended = dones | handover
        self._lengths += 1
        terminal_obs: dict[int, npt.NDArray[np.float32]] = {}
        for i in np.flatnonzero(ended):
            last = final_obs[i] if dones[i] and final_obs is not None else obs[i]
            terminal_obs[int(i)] = observation_features(last, self.obs_features, self.params)
            infos[i]["handover"] = bool(handover[i])
            infos[i]["tail_reward"] = float(tail[i])
        self._close_episodes(infos, terminal_obs, terminated, truncated)
        if handover.any():
            obs, info = venv.reset(options={"reset_mask": handover})
        if ended.any():
            obs, info = self._skip_finished_starts(obs, info, ended)
        if self.shaping > 0.0:
            self._potential = self.potential(info)
        self._last_obs = obs
        features = observation_features(obs, self.obs_features, self.params)
        return features, learn_reward.astype(np.float32), ended, infos

    def _close_episodes(
        self,
        infos: list[dict[str, Any]],
        terminal_obs: dict[int, npt.NDArray[np.float32]],
        terminated: npt.NDArray[np.bool_],
        truncated: npt.NDArray[np.bool_],
    ) -> None:
        """SB3's end-of-episode entries for the sub-envs in ``terminal_obs`` (their last agent
        observation): ``terminal_observation``, ``TimeLimit.truncated`` (horizon only) and the
        ``episode`` record; the return and length counters restart.  Others get
        ``TimeLimit.truncated = False``."""
        for i in range(self.num_envs):
            if i not in terminal_obs:
                infos[i]["TimeLimit.truncated"] = False
                continue
            infos[i]["terminal_observation"] = terminal_obs[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": 0.0}
            self._returns[i] = 0.0
            self._lengths[i] = 0

    def _skip_finished_starts(
        self, obs: npt.NDArray[np.float32], info: dict[str, Any], new: npt.NDArray[np.bool_]
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Redraw new episodes that start at or below the hand-over barrier: the law alone
        would fly them, and the agent has nothing to learn there."""
        from agents.hybrid import handover_due

        redraw = new & handover_due(obs, self.params)
        while redraw.any():
            obs, info = self.venv.reset(options={"reset_mask": redraw})
            redraw = redraw & handover_due(obs, self.params)
        return obs, info

    def _agent_obs(self, obs: npt.NDArray[np.float32], episode_start: npt.NDArray[np.bool_]) -> np.ndarray:
        features = observation_features(obs, self.obs_features, self.params)
        if self._base is None:
            return features
        base, _ = self._base.predict(obs, episode_start=episode_start, deterministic=True)
        self._base_action = np.asarray(base, dtype=np.float64).reshape(self.num_envs, 1)
        return np.concatenate([features, self._base_action.astype(np.float32)], axis=1)

    def potential(self, info: dict[str, Any]) -> npt.NDArray[np.float64]:
        """Shaping potential Phi(s) = -shaping * (w_roll A_roll / A_scale + w_pitch A_pitch / A_scale
        + w_length |dL| / dL_scale), with the weights and scales of the reward config."""
        if self.shaping == 0.0:
            return np.zeros(self.num_envs)
        if self.finish:
            # Time to go of an exponential decay is proportional to the log of the amplitude:
            # Phi = -shaping * ln(A_roll / phi_m), in orbits per e-fold.
            ratio = np.maximum(np.asarray(info["roll_amplitude"]) / self._finish_threshold, 1.0)
            return -self.shaping * np.log(ratio)
        rc = self.venv.reward_config
        terms = (
            rc.roll_weight * np.asarray(info["roll_amplitude"]) / rc.amplitude_scale
            + rc.pitch_weight * np.asarray(info["pitch_amplitude"]) / rc.amplitude_scale
            + rc.length_weight * np.abs(np.asarray(info["length_error"])) / rc.length_scale
        )
        return -self.shaping * terms

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [None for _ in self._indices(indices)]
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError("the batched tether env shares one set of attributes; set them at construction")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"env_method({method_name!r}) is not supported by the batched tether env")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    # -- helpers -------------------------------------------------------------------------------

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def _split_info(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        keys = [k for k in info if not k.startswith("_") and k not in ("final_obs", "final_info")]
        columns = {k: info[k] for k in keys}
        return [{k: _item(columns[k][i]) for k in keys} for i in range(self.num_envs)]


def _item(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value
