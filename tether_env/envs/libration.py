"""Gymnasium environment: damp a tethered satellite's librations by reeling."""

from __future__ import annotations

from collections import deque
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt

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
    EVENT_CAPTURED,
    EVENT_DIVERGED,
    observe_batch,
    safety_cost,
    termination_cost,
    termination_reason,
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


class TetherLibrationEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    r"""
    ## Description

    An end mass hangs below (or above) a satellite in a circular orbit on a
    massless rigid tether.  Gravity gradient makes it librate in pitch (in the
    orbit plane, period 3,724 s at small amplitude) and roll (out of the plane,
    3,225 s).  The only control is the tether length: reeling out as the
    tether passes the local vertical and in at the extreme angles pumps the
    roll down like a swing, and a single well-timed stroke removes pitch.
    Reeling out too hard slackens the tether, which ends the episode.

    The dynamics are Eqs. (1)-(3) of "Libration Damping of a Tethered
    Satellite by Yo-Yo Control with Angle Measurement" (see
    :mod:`tether_env.physics.rigid`), integrated with RK4 at ``physics_substep``
    (1 s) inside each ``control_interval`` (10 s) with the action held.
    Defaults: 1-km tether, 600 nmi altitude (orbit period 6,450 s).

    ## Action Space

    `Box(-1, 1, (1,), float32)`: a normalized length-acceleration command
    ``a``, clipped to [-1, 1].  The map is asymmetric because only reeling out
    is tension-limited:

    | a        | applied length acceleration Lddot (m/s^2)                            |
    |----------|----------------------------------------------------------------------|
    | 0 ... +1 | ``a * c * omega^2 * L``, c = 2.25: +1 is the tension-safe deployment limit, following L through the step |
    | -1 ... 0 | ``a * brake_accel_limit`` = ``a * 0.1``: -1 is the reel's braking limit |

    ## Observation Space

    `Box(low, high, (6,), float32)`, each component O(1) in the nominal regime
    (the bounds, far outside it, are in :func:`tether_env.envs.libration.observation_space`):

    | Num | Observation        | Value                                   | Unit of the raw quantity |
    |-----|--------------------|-----------------------------------------|--------------------------|
    | 0   | pitch angle        | theta / 0.2                             | rad                      |
    | 1   | pitch rate         | theta_dot / (sqrt(3) omega 0.2)         | rad/s                    |
    | 2   | roll angle         | phi / 0.2                               | rad                      |
    | 3   | roll rate          | phi_dot / (2 omega 0.2)                 | rad/s                    |
    | 4   | length error       | (L - 1000 m) / 100 m                    | m                        |
    | 5   | length rate        | Ldot / (1 m/s)                          | m/s                      |

    On a linear libration of amplitude 0.2 rad, (obs0, obs1) and (obs2, obs3)
    trace unit circles.  :func:`tether_env.observation_to_state` inverts it.
    That is ``observation_mode="state"``, the default: the exact state.

    ``observation_mode="measured"`` (with ``sensor=SensorParams(...)``) gives what
    the note's sensors give instead, `Box(low, high, (4,), float32)`, no angle rates:

    | Num | Observation           | Value                     |
    |-----|-----------------------|---------------------------|
    | 0   | measured pitch angle  | theta_m / 0.2             |
    | 1   | measured roll angle   | phi_m / 0.2               |
    | 2   | measured length error | (L_m - 1000 m) / 100 m    |
    | 3   | measured reel rate    | Ldot_m / (1 m/s)          |

    with ``theta_m = Q(theta + b_theta + angle_noise_std n)`` (likewise roll; ``Q``
    rounds to ``angle_quantization``, ``b`` the episode's bias, drawn at each
    episode start) and ``L_m``, ``Ldot_m`` with the encoder's white noise
    (:mod:`tether_env.sensing.sensors`).  One reading per control step, after the physics,
    and one at reset.  The sensor has been reading before the episode starts:
    ``info["measurement_history"]`` at reset holds the ``SensorParams.history`` /
    10 s readings (30 by default) of the libration coasting (tether held) into the
    initial state, oldest first, as measured observations (K, 4); the states before
    t = 0 are integrated backwards, the initial state is the same as in state mode.
    The noise comes from the env's own streams, derived from its seed and apart from
    the stream that draws the initial states: the same seed gives the same
    readings.  ``info`` keeps the true state's figures, so success is judged on
    the truth.  :class:`tether_env.EstimatedState` rebuilds the state observation
    from the readings, so every state policy runs unchanged on measured angles.
    The measured mode models the rigid tether (the readings before t = 0 and the
    estimators integrate Eqs. (1)-(3)): with ``tether_model="elastic"`` it raises ValueError.

    ## Rewards

    Each step pays ``-cost`` with

    ``cost = min(1, 0.5 A_roll / 0.2 + 0.3 A_pitch / 0.2 + 0.2 |L - L_nom| / 100 m + 0 * a^2)``

    where ``A_roll = sqrt(phi_dot^2 + 4 omega^2 phi^2) / (2 omega)`` and
    ``A_pitch = sqrt(theta_dot^2 + 3 omega^2 theta^2) / (sqrt(3) omega)`` are
    the equivalent libration amplitudes (rad) from the note's energy metric
    (Eq. 12a).  That is the default; :class:`~tether_env.RewardConfig` sets the
    weights and scales, a logarithmic shape (``shape="log"``, steep near the
    capture bounds) and a charge for every step outside the capture bounds
    (``uncaptured_weight``, default 0).  The cost is clipped to [0, 1].
    A termination pays ``-(1 + steps left in the horizon)``: the largest step
    cost for this and every remaining step, so ending an episode on purpose
    never scores better than staying in it.

    ## Starting State

    Roll and pitch start on their linear modes with amplitude and phase drawn
    uniformly, the tether at rest at a uniformly drawn length:

    | scenario  | roll amplitude (rad) | pitch amplitude (rad) | length (m)    |
    |-----------|----------------------|-----------------------|---------------|
    | "paper"   | 0 ... 0.2            | 0 ... 0.1             | 900 ... 1,100 |
    | "hard"    | 0 ... 0.35           | 0 ... 0.35            | 900 ... 1,100 |

    ``reset(options={"initial_state": {"theta": ..., "theta_dot": ..., "phi": ...,
    "phi_dot": ..., "length": ..., "length_dot": ...}})`` starts from an exact
    state (SI units; all six fields are required).  A state outside these bounds is
    refused with a ValueError naming the field and its bound (values for the defaults;
    :func:`tether_env.task.kernel.initial_rate_bounds` computes the rates for any params):

    | field                      | accepted range                  | why                                        |
    |----------------------------|---------------------------------|--------------------------------------------|
    | theta, phi                 | abs < angle_limit (pi/3 rad)    | beyond it the episode has already ended    |
    | length (and reel_length)   | inside the stops (500, 1,500) m | likewise                                   |
    | theta_dot                  | abs <= 0.0337 rad/s             | observation 1 reaches the space's bound, 100 |
    | phi_dot                    | abs <= 0.0390 rad/s             | observation 3 reaches 100                  |
    | length_dot (and reel_rate) | abs <= 100 m/s                  | observation 5 reaches 100; also at most half the lower stop per RK4 substep (L stays > 0 within one) |

    Every field must be a finite real number.  In ``observation_mode="measured"`` the state
    must also have a past: the tether coasting into it over ``SensorParams.history`` stays
    inside the stops (abs(length_dot) * history) and finite.  An accepted state observes inside
    the observation space; its later observations may leave it (reeling in fast spins the
    libration up through the Coriolis term -2 Ldot (omega + theta_dot) / L of Eq. (1)), but
    never become NaN or inf.

    ## Episode End

    | terminated / truncated | ``info["termination_reason"]`` | condition                                                  |
    |------------------------|--------------------------------|------------------------------------------------------------|
    | terminated             | "tension"                      | tension < 0 at the start or end of any substep              |
    | terminated             | "length"                       | L outside the stops [500, 1,500] m                          |
    | terminated             | "angle"                        | abs(theta) or abs(phi) > 60 deg (pi/3 rad)                  |
    | terminated             | "diverged"                     | the state, observation or step cost is no longer finite (only with extreme params, e.g. a 1e300 m/s^2 brake); the non-finite observation entries read 0 |
    | truncated              | ""                             | the horizon, 12 orbits (7,741 steps of 10 s), is reached    |

    ## Info

    Every step: ``tension`` (lowest tension per unit mass over the step's
    substeps, N/kg), ``length_accel`` (the Lddot applied at the start of the
    step, m/s^2), ``time`` (s), ``roll_energy`` and ``pitch_energy`` (Eq. 12a
    metrics, 1/s^2), ``roll_amplitude`` and ``pitch_amplitude`` (rad),
    ``length_error`` (m), ``captured`` (all three capture bounds, 0.01 rad,
    0.01 rad and 2 m, hold now) and ``termination_reason``.

    ## Elastic tether

    ``params=TetherParams(tether_model="elastic")`` replaces the rigid rod by a massless spring-damper
    paid out by the reel (:mod:`tether_env.physics.elastic`; k = EA/m = ``axial_stiffness``, 1,570 m/s^2,
    damping ratio ``axial_damping_ratio``, 0.05): the state has eight fields (an
    :class:`~tether_env.physics.elastic.ElasticTetherState`, the reel's length l and rate after the six),
    the action's map drives the reel (+1 is c omega^2 l), and the observation, reward and capture
    use the reel length and rate, what the reel encoder measures, so every policy runs unchanged.
    A six-field ``initial_state`` (and every drawn start) begins in static axial equilibrium (the
    spring carries the Eq. (3) tension at rest, reel rate = length rate); all eight fields may be
    given.  "tension" ends the episode when the spring-damper force is negative at any of the
    split integrator's nodes (40 per axial period); "length" is the reel length at the stops.
    ``info`` adds ``stretch`` (L - l, m); ``length_accel`` is the reel's acceleration: commanded at
    the start of the step, or with the reel's slew limit ``reel_jerk_limit`` (m/s^3; 0: none) where
    it got to at the end of the step.

    ## Arguments

    ``gym.make("TetherLibration-v0", params=TetherParams(...), scenario="paper",
    reward=RewardConfig(...), render_mode=None, observation_mode="state",
    sensor=None)``; ``sensor=SensorParams(...)`` only with ``observation_mode="measured"``
    (default there: an exact sensor with a 300-s history).  If ``params`` changes the
    horizon or the control interval, pass ``max_episode_steps=params.max_episode_steps``
    to ``gym.make`` too: otherwise gym.make's ``TimeLimit`` stays at the registered
    7,741 steps and cuts a longer horizon short.  The env cannot see that wrapper
    (gymnasium 1.x gives the unwrapped env a spec with ``max_episode_steps=None``),
    so it only truncates at its own horizon; ``gym.make_vec`` passes the value on
    and the vector env raises ValueError on a mismatch.

    ## Version History

    * v0: Initial version.  ``observation_mode="measured"`` and ``sensor`` are an
      option of v0; the default ``"state"`` is the original observation.
    * v0: ``reset`` refuses initial states beyond the bounds of "Starting State" (rates past the
      observation space, which used to overflow or raise inside the step), and a step whose values
      go non-finite ends the episode as "diverged"; every finite trajectory is unchanged.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        params: TetherParams | None = None,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        observation_mode: str = "state",
        sensor: SensorParams | None = None,
    ) -> None:
        self.params, self.scenario, self.reward_config = resolve_task(params, scenario, reward)
        self.sensor = check_observation_mode(observation_mode, sensor, self.params)
        """The sensor model in ``"measured"`` mode (None in ``"state"`` mode)."""
        self.observation_mode = observation_mode
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.max_episode_steps = self.params.max_episode_steps
        self.action_space = action_space()  # type: ignore[assignment]
        self.observation_space = observation_space(self.params)  # type: ignore[assignment]
        self._sensor: Sensor | None = None
        self._sensor_seeded = False
        if self.sensor is not None:
            self.observation_space = measured_observation_space(self.params, self.sensor)  # type: ignore[assignment]
            self._sensor = Sensor(self.sensor, 1)

        kernels = task_kernels(self.params, self.reward_config, 1)
        self._model = kernels.model
        self._kernel = kernels.params
        self._buffers = kernels.buffers
        self._model_info = self._model.info_arrays(self._buffers)  # views of buffers updated in place
        self._task = kernels.task
        self._buf = kernels.task_buffers
        self._active = np.ones(1, dtype=np.bool_)
        self._state = np.zeros((1, kernels.width))
        self._step_kernel = specialize(
            kernels.step, self._state, np.zeros(1), self._active, self._kernel, self._buffers
        )
        self._observe_kernel = specialize(observe_batch, self._state, self._active, self._task, self._buf)
        self._state[0, 4] = self.params.nominal_length
        self._steps = 0
        self._held = 0
        self._hold_steps = self.params.capture_hold_steps
        self._time = 0.0
        self._needs_reset = True
        self._history: deque[tuple[float, float, float, float]] = deque(maxlen=2000)
        self._spec_checked = False

    # -- gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self._check_spec()
        check_reset_options(options, ("initial_state",))
        if options and options.get("initial_state") is not None:
            initial = initial_state_from_spec(options["initial_state"], self.params)
            if self.sensor is not None:
                check_history(initial, self.sensor, self.params)
        else:
            initial = draw_initial_state(self.np_random, self.scenario, self.params)
        self._state[0] = initial
        self._steps = 0
        self._held = 0
        self._time = 0.0
        self._needs_reset = False
        b = self._buf
        self._observe_kernel(self._state, self._active, self._task, b)
        b.integration.min_tension[0] = float(tension_at_rest(self._state[0], self.params))
        b.length_accel[0] = 0.0
        b.integration.event[0] = 0
        self._model.start_rows(self._buffers, self._state, self._active)
        self._history.clear()
        self._record()
        if self._sensor is None:
            return b.obs[0].copy(), self._info()
        return self._start_measuring(seed is not None)

    def step(self, action: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ends)")
        act = check_action(action)
        b = self._buf
        self._step_kernel(self._state, act, self._active, self._kernel, self._buffers)
        self._steps += 1
        event = int(b.integration.event[0])
        self._time += float(b.integration.elapsed[0]) if event else self.params.control_interval
        terminated = event != 0
        if terminated:
            reward = -float(termination_cost(self._task, self.reward_config, self.max_episode_steps - self._steps))
        else:
            reward = -float(b.cost[0])
            self._held = self._held + 1 if b.captured[0] else 0
            if self._hold_steps and self._held >= self._hold_steps:
                terminated = True
                b.integration.event[0] = EVENT_CAPTURED
        truncated = not terminated and self._steps >= self.max_episode_steps
        self._needs_reset = terminated or truncated
        if self.render_mode is not None:
            self._record()
        return self._observation(), reward, terminated, truncated, self._info()

    def render(self) -> npt.NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                'render() called without a render_mode; use gym.make("TetherLibration-v0", render_mode="rgb_array")'
            )
            return None
        from tether_env.envs.rendering import render_frame  # matplotlib loads only when rendering

        return render_frame(self.state, self.params, list(self._history))

    # -- helpers -------------------------------------------------------------------------------

    @property
    def state(self) -> TetherState | ElasticTetherState:
        """The physical state, SI units: a :class:`TetherState`, or for the elastic tether an
        :class:`~tether_env.physics.elastic.ElasticTetherState` (eight fields, the reel's last)."""
        return physical_state(self._state[0], self.params)

    @property
    def elapsed_steps(self) -> int:
        """Control steps taken in this episode."""
        return self._steps

    def _observation(self) -> npt.NDArray[np.float32]:
        if self._sensor is None:
            return self._buf.obs[0].copy()
        obs = measured_observation(self._sensor.sample(self._state, self._active), self.params)[0]
        if self._buf.integration.event[0] == EVENT_DIVERGED:  # readings of a non-finite state
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return obs

    def _start_measuring(self, reseeded: bool) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Measured mode at reset: the episode's bias, the readings before t = 0, the t = 0 reading."""
        sensor = self._sensor
        assert sensor is not None
        if reseeded or not self._sensor_seeded:
            sensor.seed(0, sensor_entropy(self.np_random_seed))
            self._sensor_seeded = True
        sensor.start_episodes(self._active)
        history = sensor.sample_history(self._state, self._active, self.params)
        info = self._info()
        info["measurement_history"] = measured_observation(history, self.params)[0]
        return self._observation(), info

    def _info(self) -> dict[str, Any]:
        b = self._buf
        info = {
            "tension": float(b.integration.min_tension[0]),
            "length_accel": float(b.length_accel[0]),
            "time": self._time,
            "roll_energy": float(b.roll_energy[0]),
            "pitch_energy": float(b.pitch_energy[0]),
            "roll_amplitude": float(b.roll_amplitude[0]),
            "pitch_amplitude": float(b.pitch_amplitude[0]),
            "length_error": float(b.length_error[0]),
            "captured": bool(b.captured[0]),
            "termination_reason": termination_reason(b.integration.event[0]),
            "cost": float(safety_cost(b.integration.min_tension[0], self.params, self.reward_config)),
        }
        for key, values in self._model_info.items():
            info[key] = float(values[0])
        return info

    def _record(self) -> None:
        s = self._state[0]
        self._history.append((self._time, float(s[2]), float(s[0]), float(s[4])))

    def _check_spec(self) -> None:
        if self._spec_checked:
            return
        self._spec_checked = True
        spec = self.spec
        if spec is not None and spec.max_episode_steps is not None and spec.max_episode_steps != self.max_episode_steps:
            raise ValueError(
                f"gym.make's max_episode_steps={spec.max_episode_steps} disagrees with the env's horizon of "
                f"{self.max_episode_steps} steps ({self.params.horizon_orbits} orbits of "
                f"{self.params.control_interval} s steps); pass max_episode_steps=params.max_episode_steps"
            )
