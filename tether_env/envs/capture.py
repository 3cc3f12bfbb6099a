"""``TetherLibrationCapture-v1`` (and ``-v0``): the end-to-end learning problem, as an env of its own (single and
vector)."""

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
"""``TetherLibrationCapture-v0``'s reward: the time to capture in orbits, with log-amplitude charges on roll, pitch and
length error that stop at the capture bounds."""
CAPTURE_REWARD_V1 = replace(CAPTURE_REWARD, charge_floor=0.5)
"""``TetherLibrationCapture-v1``'s reward: v0's, with the log charges continuing below the capture bounds to half of
them, so that the residual amplitudes are held away from the bounds."""
CAPTURE_ENV_IDS = ("TetherLibrationCapture-v0", "TetherLibrationCapture-v1")
"""The capture env's registered versions, oldest first."""
CAPTURE_REWARDS = {0: CAPTURE_REWARD, 1: CAPTURE_REWARD_V1}
"""Each version's reward (its default)."""


def capture_version(env_id: str) -> int:
    """The version number of a capture env id (ValueError for another id)."""
    if env_id not in CAPTURE_ENV_IDS:
        raise ValueError(f"{env_id!r} is not a capture env; choose one of {list(CAPTURE_ENV_IDS)}")
    return CAPTURE_ENV_IDS.index(env_id)


def capture_reward(version: int) -> RewardConfig:
    """The reward of capture env version ``version`` (ValueError for one that does not exist)."""
    if isinstance(version, bool) or version not in CAPTURE_REWARDS:
        raise ValueError(f"the capture env has versions {list(CAPTURE_REWARDS)}, got {version!r}")
    return CAPTURE_REWARDS[version]


def capture_interface(params: TetherParams) -> AgentInterface:
    """The capture env's agent interface: the target-length action with the quadratic shape (fine near nominal)."""
    return AgentInterface(params, target_shape="quadratic")


def check_state_observation(observation_mode: object, sensor: object) -> None:
    """The capture env observes the exact state: ValueError, in one line, for anything else."""
    if observation_mode != "state" or sensor is not None:
        raise ValueError(
            f"TetherLibrationCapture observes the exact state only (observation_mode='state', no sensor; got "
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
    (``python -m rl_zoo3.train --algo ppo --env TetherLibrationCapture-v1 --gym-packages tether_env``) train on it.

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

    ``RewardConfig(objective="capture_time", charge_floor=0.5)``: each 10-s step costs ``dt`` = 10 s / 6,450 s
    (in orbits) while the capture bounds (0.01 rad, 0.01 rad, 2 m) do not hold, plus
    ``dt * (3 ln+(A_roll / 0.005 rad) + 1.5 ln+(A_pitch / 0.005 rad) + ln+(abs(L - 1000 m) / 1 m))`` with
    ``ln+(x) = ln(max(x, 1))`` (capped at the 60-deg angle limit and at the farther length stop): the log
    charges continue inside the capture bounds down to half of them, so that the amplitudes a policy leaves
    are held away from the bounds.  The return is minus the time to capture in orbits, plus the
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

    ``gym.make("TetherLibrationCapture-v1", params=..., scenario=..., reward=..., render_mode=...)`` as for
    ``TetherLibration-v0``; ``params`` without a hold of their own get ``capture_hold_orbits=1.0``, ``reward``
    defaults to the version's reward (``version``: 1, or 0 for ``TetherLibrationCapture-v0``, which its
    registration passes).  ``gym.make_vec("TetherLibrationCapture-v1", num_envs=N, vectorization_mode="vector_entry_point")``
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
    * v1: the reward's log charges continue below the capture bounds, to half of them
      (``RewardConfig.charge_floor=0.5``; in v0 they stop at the bounds).  Under v0 nothing held the roll
      amplitude a policy leaves away from the 0.01-rad bound: fine-tuning let it creep up to the bound, and
      the validation success of every seed collapsed once it crossed (docs: "Training that holds its best").
      Dynamics, limits, interface, observation and episode end are v0's; v0 stays registered (the shipped
      ``ppo_e2e`` model was trained on it).
    """

    def __init__(
        self,
        params: TetherParams | None = None,
        scenario: str | Scenario = "paper",
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        observation_mode: str = "state",
        sensor: SensorParams | None = None,
        version: int = 1,
    ) -> None:
        check_state_observation(observation_mode, sensor)
        inner = TetherLibrationEnv(
            params=capture_params(params), scenario=scenario, reward=reward or capture_reward(version),
            render_mode=render_mode,
        )  # fmt: skip
        super().__init__(inner, capture_interface(inner.params))


class TetherLibrationCaptureVectorEnv(VectorAgentInterface):
    """``num_envs`` copies of ``TetherLibrationCapture-v1`` (``version=0``: v0) in one compiled call (see
    :class:`TetherLibrationCaptureEnv`)."""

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
        version: int = 1,
    ) -> None:
        check_state_observation(observation_mode, sensor)
        inner = TetherLibrationVectorEnv(
            num_envs, params=capture_params(params), scenario=scenario, reward=reward or capture_reward(version),
            render_mode=render_mode, max_episode_steps=max_episode_steps, autoreset_mode=autoreset_mode,
        )  # fmt: skip
        super().__init__(inner, capture_interface(inner.params))
