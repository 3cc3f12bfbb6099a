"""``TetherLibrationCapture-v0``: the end-to-end learning problem, as an env of its own (single and vector)."""

from __future__ import annotations

from dataclasses import replace

from gymnasium.vector import AutoresetMode

from tether_env.envs.interface import AgentInterface
from tether_env.envs.libration import TetherLibrationEnv
from tether_env.envs.vector import TetherLibrationVectorEnv
from tether_env.envs.wrappers import AgentInterfaceWrapper, VectorAgentInterface
from tether_env.params import RewardConfig, Scenario, TetherParams
from tether_env.sensing.sensors import SensorParams

CAPTURE_HOLD_ORBITS = 1.0
"""A capture episode ends once the capture bounds have held for this long (orbits)."""
CAPTURE_REWARD = RewardConfig(objective="capture_time", roll_cost=3.0, pitch_cost=1.5, length_cost=1.0,
                         termination_penalty=12.0)  # fmt: skip
"""The capture env's reward: the time to capture in orbits, with log-amplitude charges on roll and pitch."""


def capture_interface(params: TetherParams) -> AgentInterface:
    """The capture env's agent interface: the target-length action with the quadratic shape (fine near nominal)."""
    return AgentInterface(params, target_shape="quadratic")


def check_state_observation(observation_mode: object, sensor: object) -> None:
    """The capture env observes the exact state: ValueError, in one line, for anything else."""
    if observation_mode != "state" or sensor is not None:
        raise ValueError(
            f"TetherLibrationCapture-v0 observes the exact state only (observation_mode='state', no sensor; got "
            f"{observation_mode!r}, sensor {sensor!r}): its phase features need the angle rates; for measured "
            "angles use TetherLibration-v0 with observation_mode='measured'"
        )


def capture_params(params: TetherParams | None = None) -> TetherParams:
    """``params`` (default: the defaults) with the capture env's episode end, unless they set a hold of their own."""
    base = params if params is not None else TetherParams()
    return base if base.capture_hold_orbits > 0 else replace(base, capture_hold_orbits=CAPTURE_HOLD_ORBITS)


class TetherLibrationCaptureEnv(AgentInterfaceWrapper):
    r"""
    ## Description

    The libration-damping task of ``TetherLibration-v0`` (the same dynamics, limits and starting states),
    posed for an agent that learns it end to end: the action asks for a tether length, the observation
    carries the libration phases, the reward is the time to capture, and an episode ends once the
    capture has held.  ``tether-rl train`` and RL Zoo
    (``python -m rl_zoo3.train --algo ppo --env TetherLibrationCapture-v0 --gym-packages tether_env``) train on it.

    ## Action Space

    `Box(-1, 1, (1,), float32)`: u asks for the tether length ``L* = 1000 m + 200 m * u * abs(u)`` (full
    strokes of +-200 m, and fine steps near the nominal length: u = 0.1 asks for 2 m), tracked by a
    critically damped PD law (4.6e-3 rad/s), in v0's command units, with a deployment command capped at
    75 % of the static tension computed from the observation (:class:`tether_env.envs.interface.AgentInterface`).
    The v0 limits (deployment ``c omega^2 L``, brake 0.1 m/s^2, stops, angles) are enforced as in v0.

    ## Observation Space

    `Box(low, high, (13,), float32)`:

    | Num | Observation                         | Value                                                      |
    |-----|-------------------------------------|------------------------------------------------------------|
    | 0-5 | v0's observation                    | theta/0.2, theta_dot/(sqrt(3) omega 0.2), phi/0.2, phi_dot/(2 omega 0.2), (L - 1000 m)/100 m, Ldot/(1 m/s) |
    | 6-7 | roll phase                          | (cos, sin) of the point (obs2, obs3) on the unit circle    |
    | 8   | roll log amplitude                  | log(A_roll / 0.01 rad) / log(0.2 / 0.01), clipped to [-3, 2] |
    | 9-10| pitch phase                         | (cos, sin) of (obs0, obs1)                                 |
    | 11  | pitch log amplitude                 | log(A_pitch / 0.01 rad) / log(0.2 / 0.01), clipped to [-3, 2] |
    | 12  | signed log length error             | sign(dL) log(1 + abs(dL)/2 m) / log(1 + 100 m/2 m)         |

    ## Rewards

    ``RewardConfig(objective="capture_time")``: each 10-s step costs ``dt`` = 10 s / 6,450 s (in orbits)
    while the capture bounds (0.01 rad, 0.01 rad, 2 m) do not hold, plus
    ``dt * (3 ln+(A_roll / 0.01 rad) + 1.5 ln+(A_pitch / 0.01 rad) + ln+(abs(L - 1000 m) / 2 m))`` with
    ``ln+(x) = ln(max(x, 1))`` (capped at the 60-deg angle limit and at the farther length stop).  The return is minus the time to capture in orbits, plus the
    log-amplitude charges.  A termination costs the largest step cost for this and every step left in
    the horizon, plus 12 orbits.  ``info["cost"]`` (not part of the reward) is the step's tension shortfall
    below a safety margin (see :class:`~tether_env.RewardConfig`).

    ## Episode End

    | terminated / truncated | ``info["termination_reason"]`` | condition                                       |
    |------------------------|--------------------------------|-------------------------------------------------|
    | terminated             | "captured"                     | the capture bounds have held for 1 orbit        |
    | terminated             | "tension", "length", "angle"   | as in TetherLibration-v0                        |
    | terminated             | "diverged"                     | as in TetherLibration-v0 (non-finite values)    |
    | truncated              | ""                             | the horizon, 12 orbits                          |

    ## Arguments

    ``gym.make("TetherLibrationCapture-v0", params=..., scenario=..., reward=..., render_mode=...)`` as for v0;
    ``params`` without a hold of their own get ``capture_hold_orbits=1.0``, ``reward`` defaults to the
    reward above.  ``gym.make_vec("TetherLibrationCapture-v0", num_envs=N, vectorization_mode="vector_entry_point")``
    gives the native vector env with the same interface.  It observes the exact state: ``observation_mode``
    other than ``"state"``, or a ``sensor``, raises ValueError (measured angles are an option of
    ``TetherLibration-v0``).

    ## Version History

    * v0: the initial version: ``TetherLibration-v0``'s dynamics, limits and starting states, with the
      target-length action, the phase features, the capture-time reward and the episode end at a held
      capture.  (A task of its own beside ``TetherLibration-v0``, not a newer version of it:
      ``TetherLibration-v0`` stays the physics env every benchmark runs.)
      Initial states outside the documented rate bounds are refused, and a step that goes non-finite
      ends as "diverged" (as in ``TetherLibration-v0``; every finite trajectory is unchanged).
    """

    def __init__(
        self,
        params: TetherParams | None = None,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        observation_mode: str = "state",
        sensor: SensorParams | None = None,
    ) -> None:
        check_state_observation(observation_mode, sensor)
        inner = TetherLibrationEnv(
            params=capture_params(params), scenario=scenario, reward=reward or CAPTURE_REWARD, render_mode=render_mode
        )
        super().__init__(inner, capture_interface(inner.params))


class TetherLibrationCaptureVectorEnv(VectorAgentInterface):
    """``num_envs`` copies of ``TetherLibrationCapture-v0`` in one compiled call (see :class:`TetherLibrationCaptureEnv`)."""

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
        check_state_observation(observation_mode, sensor)
        inner = TetherLibrationVectorEnv(
            num_envs, params=capture_params(params), scenario=scenario, reward=reward or CAPTURE_REWARD,
            render_mode=render_mode, max_episode_steps=max_episode_steps, autoreset_mode=autoreset_mode,
        )  # fmt: skip
        super().__init__(inner, capture_interface(inner.params))
