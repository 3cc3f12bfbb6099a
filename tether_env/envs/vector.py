"""Native batched version of :class:`~tether_env.envs.libration.TetherLibrationEnv`."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tether_env.envs.vector_kernels import INFO_COLUMNS, info_block, step_bookkeeping
from tether_env.jit import specialize
from tether_env.params import RewardConfig, Scenario, TetherParams
from tether_env.physics.elastic import ElasticTetherState
from tether_env.physics.rigid import TetherState
from tether_env.sensing.sensors import (
    Sensor,
    SensorParams,
    check_history,
    check_observation_mode,
    measured_observation,
    measured_observation_space,
    sensor_entropy,
)
from tether_env.task.kernel import (
    EVENT_DIVERGED,
    TERMINATION_NAMES,
    observe_batch,
    safety_margin,
    termination_cost_terms,
)
from tether_env.task.models import (
    draw_initial_state,
    initial_state_from_spec,
    physical_state,
    task_kernels,
    tension_at_rest,
)
from tether_env.task.reset import check_reset_options, resolve_task
from tether_env.task.spaces import action_space, check_action, observation_space

_REASONS = np.array([TERMINATION_NAMES[k] for k in sorted(TERMINATION_NAMES)], dtype=object)


class TetherLibrationVectorEnv(VectorEnv[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[Any]]):
    """``num_envs`` copies of ``TetherLibration-v0`` stepped in one compiled call.

    Same spaces, dynamics, reward and termination as the single env (the same
    kernels run both).  Autoreset follows Gymnasium's ``NEXT_STEP`` mode by
    default: the step after a sub-env terminates or truncates resets it,
    ignores its action and returns its first observation with reward 0 and
    both flags False.  With ``autoreset_mode=AutoresetMode.SAME_STEP`` a
    finished sub-env is reset within the same step: the returned observation
    is the new episode's first, the last one is in ``info["final_obs"]``
    (object array, ``None`` where not finished) and the last step's info in
    ``info["final_info"]``, each with its ``"_"`` mask (this is what the
    Stable-Baselines3 adapter uses).  Sub-env ``i`` is seeded with ``seed + i`` on ``reset(seed=seed)``
    and draws its later initial states from its own generator, so it matches
    a single env reset with ``seed + i`` step for step.

    ``info`` holds one array per single-env key, each with the usual
    ``"_key"`` mask (all True).  ``reset(options={"initial_state": {...}})``
    takes scalars or sequences of ``num_envs`` values per field, each value within the single
    env's bounds (its "Starting State"; ValueError otherwise); a sub-env whose step goes
    non-finite terminates as "diverged", as in the single env;
    ``reset(options={"reset_mask": mask})`` (a bool array) starts new episodes
    in the masked sub-envs only, as Gymnasium's own vector envs do (with
    ``seed``, the masked sub-envs are reseeded with their entries).

    ``observation_mode="measured"`` with ``sensor=SensorParams(...)``: the measured
    observation of the single env (4 values, no angle rates), sub-env ``i``'s sensor
    streams derived from its seed (``seed + i``), so it reads what a single env
    seeded ``seed + i`` reads.  Wherever episodes start (reset, autoreset, partial
    reset), ``info["measurement_history"]`` (N, K, 4) holds their readings before
    t = 0, with ``info["_measurement_history"]`` the mask of the sub-envs that started
    (NaN elsewhere).  In ``SAME_STEP`` mode a finished sub-env is read twice in its
    last step, as a single env is: its final state (``final_obs``), then its new one.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        params: TetherParams | None = None,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        observation_mode: str = "state",
        sensor: SensorParams | None = None,
    ) -> None:
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}") from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode}")
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a single TetherLibration-v0 env instead")
        self.num_envs = int(num_envs)
        self.params, self.scenario, self.reward_config = resolve_task(params, scenario, reward)
        self.sensor = check_observation_mode(observation_mode, sensor, self.params)
        """The sensor model in ``"measured"`` mode (None in ``"state"`` mode)."""
        self.observation_mode = observation_mode
        self.max_episode_steps = self.params.max_episode_steps
        if max_episode_steps is not None and max_episode_steps != self.max_episode_steps:
            raise ValueError(
                f"max_episode_steps={max_episode_steps} disagrees with the horizon of {self.max_episode_steps} "
                "steps set by params (horizon_orbits, control_interval)"
            )
        self.render_mode = None

        self.single_action_space = action_space()
        self.single_observation_space = (
            observation_space(self.params)
            if self.sensor is None
            else measured_observation_space(self.params, self.sensor)
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        n = self.num_envs
        kernels = task_kernels(self.params, self.reward_config, n)
        self._model = kernels.model
        self._kernel = kernels.params
        self._buffers = kernels.buffers
        self._model_info = self._model.info_arrays(self._buffers)  # views of buffers updated in place
        self._task = kernels.task
        self._buf = kernels.task_buffers
        self._state = np.zeros((n, kernels.width))
        mask = np.ones(n, dtype=np.bool_)
        self._step_kernel = specialize(kernels.step, self._state, np.zeros(n), mask, self._kernel, self._buffers)
        self._observe_kernel = specialize(observe_batch, self._state, mask, self._task, self._buf)
        self._state[:, 4] = self.params.nominal_length
        self._steps = np.zeros(n, dtype=np.int64)
        self._held = np.zeros(n, dtype=np.int64)
        self._hold_steps = self.params.capture_hold_steps
        scale, penalty = termination_cost_terms(self._task, self.reward_config)
        self._limits = (self._hold_steps, self.max_episode_steps, self.params.control_interval, scale, penalty)
        """What :func:`~tether_env.envs.vector_kernels.step_bookkeeping` needs besides the buffers."""
        self._safety_margin = safety_margin(self.params, self.reward_config)
        self._time = np.zeros(n)
        self._clock = (self._steps, self._time, self._held)
        """The arrays :func:`~tether_env.envs.vector_kernels.step_bookkeeping` updates in place (never rebound)."""
        flags = np.zeros(n, dtype=np.bool_)
        self._bookkeeping_kernel = specialize(step_bookkeeping, mask, self._buf, self._clock, self._limits, flags,
                                              flags, np.zeros(n))  # fmt: skip
        self._info_kernel = specialize(info_block, self._buf, self._time, self._safety_margin,
                                       np.zeros((len(INFO_COLUMNS), n)))  # fmt: skip
        self._prev_done = np.zeros(n, dtype=np.bool_)
        self._all = np.ones(n, dtype=np.bool_)
        self._sensor = Sensor(self.sensor, n) if self.sensor is not None else None
        self._measured = np.zeros((n, 4), dtype=np.float32)
        self._started: npt.NDArray[np.bool_] | None = None
        self._history = np.zeros((n, 0, 4), dtype=np.float32)
        self._rngs: list[np.random.Generator] = [self._seed_sub_env(i, None) for i in range(n)]
        self._has_reset = False

    # -- gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        n = self.num_envs
        check_reset_options(options, ("initial_state", "reset_mask"))
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple, np.ndarray)):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list must have {n} entries, got {len(seeds)}")
        else:
            raise ValueError(f"seed must be an integer >= 0, a list of {n} of them, or None; got {seed!r}")
        if any(s is not None and not (isinstance(s, (int, np.integer)) and s >= 0) for s in seeds):
            raise ValueError(f"seeds must be integers >= 0 (or None), got {seed!r}")
        seeds = [None if s is None else int(s) for s in seeds]
        if seed is not None and not (options and options.get("reset_mask") is not None):
            self._rngs = [self._seed_sub_env(i, s) for i, s in enumerate(seeds)]
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        if options and options.get("reset_mask") is not None:
            return self._reset_masked(seeds if seed is not None else None, options)
        if options and options.get("initial_state") is not None:
            initial = initial_state_from_spec(options["initial_state"], self.params, n)
            if self.sensor is not None:
                check_history(initial, self.sensor, self.params)
            self._state[:] = initial
        else:
            for i in range(n):
                self._state[i] = draw_initial_state(self._rngs[i], self.scenario, self.params)
        self._steps[:] = 0
        self._held[:] = 0
        self._time[:] = 0.0
        self._prev_done[:] = False
        self._has_reset = True
        b = self._buf
        b.length_accel[:] = 0.0
        b.integration.event[:] = 0
        self._observe(self._all)
        self._measure_start(self._all)
        return self._observation(), self._info()

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]
    ]:
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        act = check_action(actions, self.num_envs)
        resetting = self._prev_done.copy()
        stepping = ~resetting
        self._step_kernel(self._state, act, stepping, self._kernel, self._buffers)
        self._measure(stepping)
        n = self.num_envs
        terminated, truncated, reward = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_), np.empty(n)
        # Step counts, times, held captures, flags and rewards (a held capture ends as "captured").
        self._bookkeeping_kernel(stepping, self._buf, self._clock, self._limits, terminated, truncated, reward)

        if resetting.any():
            self._start_episodes(resetting)
            reward[resetting] = 0.0

        done = terminated | truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            if not done.any():
                return self._observation(), reward, terminated, truncated, self._info()
            step_info = self._info()
            final_obs = np.full(self.num_envs, None, dtype=object)
            last = self._observation()
            for i in np.flatnonzero(done):
                final_obs[i] = last[i].copy()
            self._start_episodes(done)
            info = self._info()
            info["final_obs"] = final_obs
            info["_final_obs"] = done.copy()
            info["final_info"] = step_info
            info["_final_info"] = done.copy()
            return self._observation(), reward, terminated, truncated, info
        self._prev_done = done
        return self._observation(), reward, terminated, truncated, self._info()

    # -- helpers -------------------------------------------------------------------------------

    def _reset_masked(
        self, seeds: list[int | None] | None, options: dict[str, Any]
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """``reset(options={"reset_mask": mask})``: new episodes in the masked sub-envs only
        (Gymnasium's partial reset); the others keep their state and step count."""
        if not self._has_reset:
            raise RuntimeError("call reset() without a reset_mask before a partial reset")
        mask = options["reset_mask"]
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise ValueError(
                f"options['reset_mask'] must be a numpy bool array of shape ({self.num_envs},), "
                f"got {type(mask).__name__} {getattr(mask, 'dtype', '')} {np.shape(mask)}"
            )
        if options.get("initial_state") is not None:
            raise ValueError("options cannot hold both reset_mask and initial_state")
        if seeds is not None:
            for i in np.flatnonzero(mask):
                if seeds[i] is not None:
                    self._rngs[i] = self._seed_sub_env(int(i), seeds[i])
        self._start_episodes(mask)
        self._prev_done[mask] = False
        return self._observation(), self._info()

    @property
    def state(self) -> TetherState | ElasticTetherState:
        """The physical state of every sub-env, arrays of shape (num_envs,), SI units (eight fields for
        the elastic tether: :class:`~tether_env.physics.elastic.ElasticTetherState`)."""
        return physical_state(self._state, self.params)

    @property
    def reel_accel(self) -> npt.NDArray[np.float64]:
        """Per sub-env, the elastic reel's acceleration now (m/s^2): the state of its slew limit
        (``TetherParams.reel_jerk_limit``); zeros for the rigid tether."""
        if self._model.has_reel:
            return self._buffers.reel_accel.copy()
        return np.zeros(self.num_envs)

    @property
    def elapsed_steps(self) -> npt.NDArray[np.int64]:
        """Control steps taken in each sub-env's current episode."""
        return self._steps.copy()

    def _start_episodes(self, mask: npt.NDArray[np.bool_]) -> None:
        """Autoreset: new initial states for the sub-envs in ``mask``, from their own generators."""
        for i in np.flatnonzero(mask):
            self._state[i] = draw_initial_state(self._rngs[i], self.scenario, self.params)
        self._steps[mask] = 0
        self._held[mask] = 0
        self._time[mask] = 0.0
        self._buf.length_accel[mask] = 0.0
        self._buf.integration.event[mask] = 0
        self._observe(mask)
        self._measure_start(mask)

    def _seed_sub_env(self, index: int, seed: int | None) -> np.random.Generator:
        """Sub-env ``index``'s generator of initial states, seeded with ``seed``, and its sensor streams."""
        rng, entropy = seeding.np_random(seed)
        if self._sensor is not None:
            self._sensor.seed(index, sensor_entropy(int(entropy)))
        return rng

    def _measure(self, mask: npt.NDArray[np.bool_]) -> None:
        """Read the sensors of the sub-envs in ``mask`` (measured mode; nothing in state mode)."""
        if self._sensor is not None and mask.any():
            z = self._sensor.sample(self._state, mask)
            self._measured[mask] = measured_observation(z[mask], self.params)
            diverged = mask & (self._buf.integration.event == EVENT_DIVERGED)  # readings of non-finite states
            if diverged.any():
                self._measured[diverged] = np.nan_to_num(self._measured[diverged], nan=0.0, posinf=0.0, neginf=0.0)

    def _measure_start(self, mask: npt.NDArray[np.bool_]) -> None:
        """New episodes in ``mask``: their biases, their readings before t = 0, their first reading."""
        if self._sensor is None:
            return
        self._sensor.start_episodes(mask)
        history = self._sensor.sample_history(self._state, mask, self.params)
        self._history = measured_observation(history, self.params)
        self._started = mask.copy()
        self._measure(mask)

    def _observation(self) -> npt.NDArray[np.float32]:
        return self._buf.obs.copy() if self._sensor is None else self._measured.copy()

    def _observe(self, mask: npt.NDArray[np.bool_]) -> None:
        """Observation and reset tension of new episodes, and the tether model's own entries (the elastic reel's
        acceleration and stretch)."""
        b = self._buf
        mask = np.ascontiguousarray(mask, dtype=np.bool_)  # the specialized kernel takes C-contiguous arrays
        self._observe_kernel(self._state, mask, self._task, b)
        s = self._state[mask]
        b.integration.min_tension[mask] = tension_at_rest(s, self.params)
        self._model.start_rows(self._buffers, self._state, mask)

    def _info(self) -> dict[str, Any]:
        b = self._buf
        block = np.empty((len(INFO_COLUMNS), self.num_envs))
        self._info_kernel(b, self._time, self._safety_margin, block)  # the float entries, copied in one call
        info: dict[str, Any] = dict(zip(INFO_COLUMNS[:8], block[:8], strict=True))
        info["captured"] = b.captured.copy()
        info["termination_reason"] = _REASONS[b.integration.event]
        info["cost"] = block[8]
        for key, values in self._model_info.items():
            info[key] = values.copy()
        mask = np.ones(self.num_envs, dtype=np.bool_)
        for key in list(info):
            info["_" + key] = mask
        if self._started is not None:  # episodes started since the last info: their readings before t = 0
            info["measurement_history"] = self._history
            info["_measurement_history"] = self._started
            self._started = None
        return info
