"""The smooth pump law: the signs of its terms, its switch near capture, and what it does in the env."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.evaluation import evaluate_policy
from baselines import PumpParams, PumpPolicy
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface
from tether_env.physics.rigid import STATE_FIELDS

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate


def _obs(**fields: float) -> np.ndarray:
    env = TetherLibrationVectorEnv(1)
    state = {name: 0.0 for name in STATE_FIELDS} | {"length": 1000.0} | fields
    obs, _ = env.reset(options={"initial_state": state})
    return obs


def test_long_at_the_vertical_short_at_the_extremes_long_with_pitch() -> None:
    pump = PumpPolicy(PARAMS)
    vertical = pump.output(_obs(phi=0.0, phi_dot=2 * OMEGA * 0.1))  # roll 0.1 rad passing the vertical
    extreme = pump.output(_obs(phi=0.1, phi_dot=0.0))
    assert vertical[0, 0] == pytest.approx(1.0) and extreme[0, 0] == pytest.approx(-1.0)  # +-200 m strokes
    pitched = pump.output(_obs(theta=0.01))
    assert pitched[0, 0] == pytest.approx(1800.0 * 0.01 / 200.0, rel=1e-5)  # the pitch damper's L* ~ theta


def test_the_pump_is_off_below_its_floor_and_ramps_up() -> None:
    pump = PumpPolicy(PARAMS)
    assert pump.output(_obs(phi=0.007))[0, 0] == 0.0
    half = 0.5 * (pump.params.roll_floor + pump.params.roll_full)
    assert pump.output(_obs(phi=half))[0, 0] == pytest.approx(-0.5, rel=1e-4)


def test_outputs_in_the_quadratic_interface_ask_for_the_same_length() -> None:
    linear = PumpPolicy(PARAMS)
    quadratic = PumpPolicy(PARAMS, interface=AgentInterface(PARAMS, target_shape="quadratic"))
    obs = TetherLibrationVectorEnv(50, scenario="hard").reset(seed=4)[0]
    offsets = quadratic.interface.target_offset(quadratic.output(obs))
    np.testing.assert_allclose(offsets, linear.interface.target_offset(linear.output(obs)), atol=1e-9)
    a, _ = linear.predict(obs)
    b, _ = quadratic.predict(obs)
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_the_pump_captures_without_slack() -> None:
    result = evaluate_policy(PumpPolicy(PARAMS), n_episodes=6, seed=10_000).summary()
    assert result["success_rate"] == 1.0 and result["tension_violations"] == 0
    # Faster than the note's roll damping: from at most 0.2 rad in well under the note's ~7 orbits.
    assert result["capture_time_orbits"]["median"] < 6.0


@pytest.mark.parametrize(("field", "value"), [("stroke", -1.0), ("pitch_gain", math.nan), ("roll_full", 0.001)])
def test_bad_settings_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValueError, match="PumpParams"):
        PumpParams(**{field: value})
