"""TetherLibrationCapture-v0: the capture-time reward, the held-capture episode end, info["cost"], the interface."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tether_env
from tether_env import RewardConfig, SensorParams, TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.envs.capture import (
    CAPTURE_HOLD_ORBITS,
    CAPTURE_REWARD,
    TetherLibrationCaptureEnv,
    TetherLibrationCaptureVectorEnv,
)
from tether_env.physics.rigid import STATE_FIELDS

PARAMS = TetherParams()
DT = PARAMS.control_interval / PARAMS.orbit_period
AT_REST = {name: 0.0 for name in STATE_FIELDS} | {"length": 1000.0}


def test_capture_env_passes_gymnasium_check_env_and_is_registered() -> None:
    env = gym.make(tether_env.ENV_ID_CAPTURE)
    assert env.observation_space.shape == (13,) and env.action_space.shape == (1,)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version.*")
        check_env(TetherLibrationCaptureEnv(), skip_render_check=True)
    assert env.unwrapped.params.capture_hold_orbits == CAPTURE_HOLD_ORBITS  # type: ignore[attr-defined]
    assert "## Version History" in (TetherLibrationCaptureEnv.__doc__ or "")


def test_capture_time_cost_is_time_plus_log_excess() -> None:
    reward = RewardConfig(objective="capture_time", roll_cost=2.0, pitch_cost=1.0, length_cost=0.5)
    env = TetherLibrationEnv(reward=reward)
    state = AT_REST | {"phi": 0.05, "theta": 0.02, "length": 1010.0}
    env.reset(options={"initial_state": state})
    _, r, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert not terminated and not info["captured"]
    expected = DT * (1.0 + 2.0 * math.log(info["roll_amplitude"] / 0.01)
                     + 1.0 * math.log(info["pitch_amplitude"] / 0.01)
                     + 0.5 * math.log(abs(info["length_error"]) / 2.0))  # fmt: skip
    assert r == pytest.approx(-expected, rel=1e-9)
    # Inside the bounds a step costs nothing.
    env.reset(options={"initial_state": AT_REST})
    _, r, *_, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["captured"] and r == 0.0


def test_a_termination_never_pays_better_than_staying() -> None:
    reward = RewardConfig(objective="capture_time", roll_cost=3.0, pitch_cost=1.5, length_cost=1.0,
                          termination_penalty=5.0)  # fmt: skip
    env = TetherLibrationEnv(reward=reward, params=TetherParams(horizon_orbits=0.2))
    env.reset(options={"initial_state": AT_REST | {"length": 600.0, "phi": 0.3}})
    total, steps = 0.0, 0
    while True:  # full brake into the lower stop
        _, r, terminated, truncated, info = env.step(np.array([-1.0], dtype=np.float32))
        total += r
        steps += 1
        if terminated or truncated:
            break
    assert info["termination_reason"] == "length"
    left = env.max_episode_steps - steps
    largest = 1.0 + 3.0 * math.log(PARAMS.angle_limit / 0.01) * (1 + 0.5) + 1.0 * math.log(500.0 / 2.0)
    assert r == pytest.approx(-(DT * largest * (left + 1) + 5.0))
    assert r < -DT * largest * left  # worse than paying the largest step cost for every step left


def test_the_episode_ends_at_a_held_capture() -> None:
    params = TetherParams(capture_hold_orbits=0.05)
    env = TetherLibrationEnv(params=params, reward=CAPTURE_REWARD)
    env.reset(options={"initial_state": AT_REST})
    for k in range(1, params.capture_hold_steps + 1):
        _, r, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        assert r == 0.0 and not truncated
        assert terminated == (k == params.capture_hold_steps)
    assert info["termination_reason"] == "captured"
    # The vector env ends the same sub-envs at the same step.
    venv = TetherLibrationVectorEnv(3, params=params)
    venv.reset(options={"initial_state": {**AT_REST, "phi": [0.0, 0.05, 0.0]}})
    for _ in range(params.capture_hold_steps):
        _, _, terminated, _, info = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert list(terminated) == [True, False, True]
    assert list(info["termination_reason"]) == ["captured", "", "captured"]


def test_safety_cost_is_zero_when_taut_and_positive_near_slack() -> None:
    env = TetherLibrationEnv()
    env.reset(options={"initial_state": AT_REST})
    *_, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["cost"] == 0.0  # at rest the tension is 3 omega^2 L, four times the margin
    env.reset(options={"initial_state": AT_REST})
    *_, info = env.step(np.array([1.0], dtype=np.float32))  # deploying at c = 2.25 of 3 omega^2 L
    static = 3 * PARAMS.orbit_rate**2 * 1000.0
    assert info["tension"] < 0.25 * static
    assert info["cost"] == pytest.approx((0.25 * static - info["tension"]) / (0.25 * static))
    assert 0.0 < info["cost"] < 1.0


def test_capture_vector_env_equals_single_envs() -> None:
    n, seed = 3, 8
    params = TetherParams(horizon_orbits=0.05)
    venv = TetherLibrationCaptureVectorEnv(n, params=params)
    obs, _ = venv.reset(seed=seed)
    singles = [TetherLibrationCaptureEnv(params=params) for _ in range(n)]
    for i, single in enumerate(singles):
        o, _ = single.reset(seed=seed + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    for _ in range(20):
        u = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        obs, rewards, *_ = venv.step(u)
        for i, single in enumerate(singles):
            o, r, *_ = single.step(u[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == r


@pytest.mark.parametrize(("field", "value"), [("objective", "speed"), ("length_cost", -1.0),
                                              ("safety_tension_share", 0.0)])  # fmt: skip
def test_bad_reward_settings_are_refused(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        RewardConfig(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "kwargs",
    [{"observation_mode": "measured"}, {"observation_mode": "measured", "sensor": SensorParams(angle_noise_std=1e-3)},
     {"sensor": SensorParams()}, {"observation_mode": "noisy"}],
)  # fmt: skip
def test_capture_env_observes_the_state_only_and_says_so_in_one_line(kwargs: dict) -> None:
    makers = (
        lambda: gym.make(tether_env.ENV_ID_CAPTURE, **kwargs),
        lambda: gym.make_vec(tether_env.ENV_ID_CAPTURE, num_envs=2, vectorization_mode="vector_entry_point", **kwargs),
    )
    for make in makers:
        with pytest.raises(ValueError, match="observes the exact state only") as err:
            make()
        assert "\n" not in str(err.value)
    assert TetherLibrationCaptureEnv(observation_mode="state").observation_space.shape == (13,)


def test_an_interface_of_its_own_commands_the_env_and_must_share_its_params() -> None:
    """interface= replaces the action interface (the same action then asks for another length), in the single
    and the vector env alike; one made with other params is refused in one line."""
    from dataclasses import replace

    from tether_env.envs.capture import capture_interface, capture_params

    params = capture_params(PARAMS)
    wide = replace(capture_interface(params), target_range=500.0, cap_share=0.9)
    lengths = {}
    for name, interface in (("default", None), ("wide", wide)):
        single = TetherLibrationCaptureEnv(interface=interface)
        vector = TetherLibrationCaptureVectorEnv(2, interface=interface)
        single.reset(seed=3, options={"initial_state": AT_REST})
        vector.reset(seed=3, options={"initial_state": AT_REST})
        for _ in range(30):
            obs, *_ = single.step(np.array([0.5], dtype=np.float32))
            vec_obs, *_ = vector.step(np.full((2, 1), 0.5, dtype=np.float32))
        np.testing.assert_array_equal(obs, vec_obs[0])
        lengths[name] = float(obs[4])
    assert lengths["wide"] > lengths["default"] > 0.0  # 125 m asked against 50 m, from rest at 1 km
    for env_class in (TetherLibrationCaptureEnv, lambda **kw: TetherLibrationCaptureVectorEnv(2, **kw)):
        with pytest.raises(ValueError, match="other params than the env's"):
            env_class(interface=capture_interface(PARAMS))  # PARAMS has no capture hold
        with pytest.raises(ValueError, match="must be an AgentInterface"):
            env_class(interface="wide")
