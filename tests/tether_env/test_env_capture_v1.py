"""TetherLibrationCapture-v1: v0 with the log charges continuing below the capture bounds to half of them."""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import tether_env
from tether_env import RewardConfig, TetherLibrationEnv, TetherParams
from tether_env.envs.capture import (
    CAPTURE_ENV_IDS,
    CAPTURE_REWARD,
    CAPTURE_REWARD_V1,
    TetherLibrationCaptureEnv,
    TetherLibrationCaptureVectorEnv,
    capture_reward,
    capture_version,
)
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.task.kernel import kernel_params, termination_cost

PARAMS = TetherParams()
DT = PARAMS.control_interval / PARAMS.orbit_period
AT_REST = {name: 0.0 for name in STATE_FIELDS} | {"length": 1000.0}
#: Inside every capture bound, above half of each: v0 charges nothing there, v1 charges each quantity.
INSIDE = AT_REST | {"phi": 0.007, "theta": 0.007, "length": 1001.5}


def _step_at(state: dict[str, float], reward: RewardConfig) -> tuple[float, dict]:
    env = TetherLibrationEnv(reward=reward)
    env.reset(options={"initial_state": state})
    _, r, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert not terminated
    return float(r), info


@pytest.mark.filterwarnings("ignore:.*TetherLibrationCapture-v0 is out of date")
def test_both_versions_are_registered_with_their_rewards() -> None:
    assert CAPTURE_ENV_IDS == (tether_env.ENV_ID_CAPTURE_V0, tether_env.ENV_ID_CAPTURE)
    assert tether_env.ENV_ID_CAPTURE == "TetherLibrationCapture-v1"
    for env_id, reward in ((tether_env.ENV_ID_CAPTURE_V0, CAPTURE_REWARD), (tether_env.ENV_ID_CAPTURE, CAPTURE_REWARD_V1)):
        assert capture_reward(capture_version(env_id)) == reward
        assert gym.make(env_id).unwrapped.reward_config == reward  # type: ignore[attr-defined]
        vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        assert vector.env.reward_config == reward  # type: ignore[attr-defined]
    assert CAPTURE_REWARD_V1 == replace(CAPTURE_REWARD, charge_floor=0.5)
    assert "* v1:" in (TetherLibrationCaptureEnv.__doc__ or "")


def test_v1_charges_inside_the_bounds_down_to_half_of_them() -> None:
    r0, info = _step_at(INSIDE, CAPTURE_REWARD)
    assert info["captured"] and r0 == 0.0  # v0: nothing inside the bounds
    r1, info = _step_at(INSIDE, CAPTURE_REWARD_V1)
    assert info["captured"]
    expected = DT * (3.0 * math.log(info["roll_amplitude"] / 0.005) + 1.5 * math.log(info["pitch_amplitude"] / 0.005)
                     + 1.0 * math.log(abs(info["length_error"]) / 1.0))  # fmt: skip
    assert r1 == pytest.approx(-expected, rel=1e-9) and r1 < 0.0
    # Below half of every bound neither version charges anything.
    deep = AT_REST | {"phi": 0.002, "theta": 0.002, "length": 1000.5}
    assert _step_at(deep, CAPTURE_REWARD_V1)[0] == 0.0


def test_v1_outside_the_bounds_pays_v0_plus_the_charges_over_the_half_bounds() -> None:
    state = AT_REST | {"phi": 0.05, "theta": 0.02, "length": 1010.0}
    r0, info = _step_at(state, CAPTURE_REWARD)
    r1, _ = _step_at(state, CAPTURE_REWARD_V1)
    assert not info["captured"]
    assert r1 - r0 == pytest.approx(-DT * (3.0 + 1.5 + 1.0) * math.log(2.0), rel=1e-9)


def test_v1_caps_its_charges_and_its_termination_cost_at_the_half_bounds() -> None:
    k1 = kernel_params(PARAMS, CAPTURE_REWARD_V1)
    k0 = kernel_params(PARAMS, CAPTURE_REWARD)
    assert (k1.roll_floor, k1.pitch_floor, k1.length_floor) == (0.005, 0.005, 1.0)
    assert (k0.roll_floor, k0.pitch_floor, k0.length_floor) == (0.01, 0.01, 2.0)
    assert k1.roll_log_cap == pytest.approx(k0.roll_log_cap + math.log(2.0))
    assert termination_cost(k1, CAPTURE_REWARD_V1, 10) > termination_cost(k0, CAPTURE_REWARD, 10)


def test_v1_has_v0s_dynamics_and_episode_ends() -> None:
    """Same actions, same states, observations and episode ends: only the rewards differ."""
    n, seed = 4, 3
    params = TetherParams(horizon_orbits=0.2, capture_hold_orbits=0.02)
    envs = [TetherLibrationCaptureVectorEnv(n, params=params, version=v) for v in (0, 1)]
    first = [env.reset(seed=seed)[0] for env in envs]
    np.testing.assert_array_equal(*first)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(150):
        u = rng.uniform(-0.3, 0.3, size=(n, 1)).astype(np.float32)
        (o0, _, t0, tr0, i0), (o1, _, t1, tr1, i1) = (env.step(u) for env in envs)
        np.testing.assert_array_equal(o0, o1)
        np.testing.assert_array_equal(t0, t1)
        np.testing.assert_array_equal(tr0, tr1)
        np.testing.assert_array_equal(i0["termination_reason"], i1["termination_reason"])
        ends += int(t0.sum() + tr0.sum())
    assert ends > 0


@pytest.mark.parametrize("value", [0.0, -0.5, 1.5, math.nan])
def test_a_charge_floor_outside_0_1_is_refused_in_one_line(value: float) -> None:
    with pytest.raises(ValueError, match="charge_floor") as err:
        RewardConfig(charge_floor=value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("version", [2, -1, True])
def test_an_unknown_version_is_refused(version: int) -> None:
    with pytest.raises(ValueError, match="versions"):
        TetherLibrationCaptureEnv(version=version)
