"""The reward options of RewardConfig: log shape and the per-step charge while not captured."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import tether_env  # noqa: F401  (registers the env)
from tether_env import RewardConfig, TetherParams
from tether_env.physics.rigid import linear_mode_state

PARAMS = TetherParams()


def _first_step_reward(reward: RewardConfig, roll: float, pitch: float, length: float) -> tuple[float, dict]:
    env = gym.make("TetherLibration-v0", reward=reward)
    state = linear_mode_state(roll, 0.0, pitch, 0.0, length, PARAMS.orbit_rate)
    names = ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot")
    env.reset(seed=0, options={"initial_state": dict(zip(names, state.tolist(), strict=True))})
    _, r, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    return float(r), info


def test_log_shape_costs_one_weight_at_the_scale_and_zero_at_rest() -> None:
    only_roll = RewardConfig(roll_weight=1.0, pitch_weight=0.0, length_weight=0.0, shape="log")
    r, info = _first_step_reward(only_roll, roll=0.2, pitch=0.0, length=1000.0)
    a = info["roll_amplitude"]
    expected = math.log1p(a / 0.01) / math.log1p(0.2 / 0.01)
    assert r == pytest.approx(-min(1.0, expected), rel=1e-9)
    assert abs(a - 0.2) < 0.01  # one step of free libration barely changes the amplitude
    r0, _ = _first_step_reward(only_roll, roll=0.0, pitch=0.0, length=1000.0)
    assert r0 == 0.0


def test_log_shape_is_steeper_than_linear_near_capture() -> None:
    def cost(shape: str, roll: float) -> float:
        cfg = RewardConfig(roll_weight=1.0, pitch_weight=0.0, length_weight=0.0, shape=shape)
        return -_first_step_reward(cfg, roll=roll, pitch=0.0, length=1000.0)[0]

    # Halving a 0.02 rad libration: the log cost falls by (ln 3 - ln 2) / ln 21 = 0.133 of its
    # scale value, the linear one by 0.01 / 0.2 = 0.05 (ratio 2.66).
    drop_log = cost("log", 0.02) - cost("log", 0.01)
    drop_linear = cost("linear", 0.02) - cost("linear", 0.01)
    assert drop_log > 2 * drop_linear > 0


def test_uncaptured_weight_charges_exactly_while_outside_the_bounds() -> None:
    base = RewardConfig()
    charged = RewardConfig(uncaptured_weight=0.25)
    r_base, info = _first_step_reward(base, roll=0.05, pitch=0.0, length=1000.0)
    r_charged, _ = _first_step_reward(charged, roll=0.05, pitch=0.0, length=1000.0)
    assert not info["captured"]
    assert r_charged == pytest.approx(r_base - 0.25, abs=1e-12)
    # Inside the bounds there is no charge.
    r_in_base, info_in = _first_step_reward(base, roll=0.001, pitch=0.001, length=1000.5)
    r_in_charged, _ = _first_step_reward(charged, roll=0.001, pitch=0.001, length=1000.5)
    assert info_in["captured"]
    assert r_in_charged == pytest.approx(r_in_base, abs=1e-12)


@pytest.mark.parametrize("kwargs", [{"shape": "cubic"}, {"uncaptured_weight": -0.1}, {"uncaptured_weight": math.nan}])
def test_bad_reward_options_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="RewardConfig"):
        RewardConfig(**kwargs)
