"""Parameter validation: every invalid TetherParams, Scenario and RewardConfig raises a clear ValueError."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest

from tether_env.params import (
    SCENARIOS,
    RewardConfig,
    Scenario,
    TetherParams,
    get_scenario,
)


def float_fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if f.type in ("float", float)]


@pytest.mark.parametrize("cls", [TetherParams, Scenario, RewardConfig])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_rejected(cls: type, bad: float) -> None:
    for name in float_fields(cls):
        with pytest.raises(ValueError, match=rf"{name}.*finite|finite.*{name}"):
            cls(**{name: bad})


@pytest.mark.parametrize("cls", [TetherParams, Scenario, RewardConfig])
@pytest.mark.parametrize("bad", ["1.0", None, True, [1.0]])
def test_non_numeric_values_rejected(cls: type, bad: Any) -> None:
    for name in float_fields(cls):
        with pytest.raises(ValueError, match=name):
            cls(**{name: bad})


TETHER_INVALID: list[tuple[dict[str, Any], str]] = [
    ({"altitude": 0.0}, "altitude"),
    ({"altitude": -1e5}, "altitude"),
    ({"earth_mu": 0.0}, "earth_mu"),
    ({"earth_radius": -1.0}, "earth_radius"),
    ({"min_length": 0.0}, "min_length"),
    ({"min_length": -10.0}, "min_length"),
    ({"min_length": 1000.0}, "min_length < nominal_length"),
    ({"min_length": 1200.0}, "min_length < nominal_length"),
    ({"max_length": 1000.0}, "nominal_length < max_length"),
    ({"max_length": 800.0}, "nominal_length < max_length"),
    ({"nominal_length": 2000.0}, "nominal_length < max_length"),
    ({"deploy_accel_coeff": 3.0}, "deploy_accel_coeff"),
    ({"deploy_accel_coeff": 3.5}, "deploy_accel_coeff"),
    ({"deploy_accel_coeff": 0.0}, "deploy_accel_coeff"),
    ({"deploy_accel_coeff": -1.0}, "deploy_accel_coeff"),
    ({"brake_accel_limit": 0.0}, "brake_accel_limit"),
    ({"brake_accel_limit": -0.1}, "brake_accel_limit"),
    ({"angle_limit": 0.0}, "angle_limit"),
    ({"angle_limit": math.pi / 2}, "angle_limit"),
    ({"angle_limit": 2.0}, "angle_limit"),
    ({"control_interval": 0.0}, "control_interval"),
    ({"control_interval": -10.0}, "control_interval"),
    ({"physics_substep": 0.0}, "physics_substep"),
    ({"physics_substep": -1.0}, "physics_substep"),
    ({"horizon_orbits": 0.0}, "horizon_orbits"),
    ({"horizon_orbits": -1.0}, "horizon_orbits"),
    ({"capture_roll_amplitude": 0.0}, "capture_roll_amplitude"),
    ({"capture_pitch_amplitude": -0.01}, "capture_pitch_amplitude"),
    ({"capture_length_error": 0.0}, "capture_length_error"),
    ({"capture_length_error": 600.0}, "capture length band"),
    ({"min_length": 999.0, "capture_length_error": 2.0}, "capture length band"),
]


@pytest.mark.parametrize(("kwargs", "message"), TETHER_INVALID, ids=[str(k) for k, _ in TETHER_INVALID])
def test_invalid_tether_params(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TetherParams(**kwargs)


def test_defaults_are_the_notes_case() -> None:
    p = TetherParams()
    assert p.altitude == 600 * 1852.0
    assert p.nominal_length == 1000.0
    assert p.deploy_accel_coeff == 2.25
    assert p.physics_substep <= 1.0
    assert p.substeps_per_step * p.physics_substep >= p.control_interval
    # the horizon really is horizon_orbits orbits of control intervals
    assert (p.max_episode_steps - 1) * p.control_interval < p.horizon_orbits * p.orbit_period
    assert p.max_episode_steps * p.control_interval >= p.horizon_orbits * p.orbit_period
    assert p.deploy_accel_gain == pytest.approx(2.25 * p.orbit_rate**2)


def test_substeps_never_exceed_the_physics_substep() -> None:
    for interval, substep in [(10.0, 1.0), (10.0, 3.0), (7.5, 1.0), (1.0, 1.0), (0.5, 1.0)]:
        p = TetherParams(control_interval=interval, physics_substep=substep)
        assert p.control_interval / p.substeps_per_step <= substep + 1e-12
        assert p.substeps_per_step == max(1, math.ceil(interval / substep - 1e-9))


def test_params_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        TetherParams().altitude = 1.0  # type: ignore[misc]


SCENARIO_INVALID: list[tuple[dict[str, Any], str]] = [
    ({"roll_amplitude_min": -0.1}, "roll amplitudes"),
    ({"roll_amplitude_min": 0.3, "roll_amplitude_max": 0.2}, "roll amplitudes"),
    ({"roll_amplitude_max": math.pi / 2}, "roll amplitudes"),
    ({"pitch_amplitude_min": -0.1}, "pitch amplitudes"),
    ({"pitch_amplitude_min": 0.2, "pitch_amplitude_max": 0.1}, "pitch amplitudes"),
    ({"pitch_amplitude_max": 2.0}, "pitch amplitudes"),
    ({"length_min": 0.0}, "lengths"),
    ({"length_min": -5.0}, "lengths"),
    ({"length_min": 1200.0, "length_max": 1100.0}, "lengths"),
]


@pytest.mark.parametrize(("kwargs", "message"), SCENARIO_INVALID, ids=[str(k) for k, _ in SCENARIO_INVALID])
def test_invalid_scenario(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Scenario(**kwargs)


def test_scenario_must_fit_the_hard_limits() -> None:
    params = TetherParams()
    with pytest.raises(ValueError, match="length stops"):
        Scenario(length_min=400.0).check_fits(params)
    with pytest.raises(ValueError, match="length stops"):
        Scenario(length_max=1500.0).check_fits(params)
    with pytest.raises(ValueError, match="angle limit"):
        Scenario(roll_amplitude_max=0.5).check_fits(TetherParams(angle_limit=0.4))
    for scenario in SCENARIOS.values():
        scenario.check_fits(params)


def test_named_scenarios() -> None:
    assert get_scenario("paper").roll_amplitude_max == 0.2
    assert get_scenario("paper").pitch_amplitude_max == 0.1
    assert get_scenario("hard").roll_amplitude_max == 0.35
    assert get_scenario("hard").pitch_amplitude_max == 0.35
    for name in ("paper", "hard"):
        assert (get_scenario(name).length_min, get_scenario(name).length_max) == (900.0, 1100.0)
    custom = Scenario(name="mine", roll_amplitude_max=0.05)
    assert get_scenario(custom) is custom
    with pytest.raises(ValueError, match="unknown scenario"):
        get_scenario("easy")
    with pytest.raises(ValueError, match="unknown scenario"):
        get_scenario(3)  # type: ignore[arg-type]


REWARD_INVALID: list[tuple[dict[str, Any], str]] = [
    ({"roll_weight": -1.0}, "roll_weight"),
    ({"pitch_weight": -0.1}, "pitch_weight"),
    ({"length_weight": -0.1}, "length_weight"),
    ({"effort_weight": -0.1}, "effort_weight"),
    ({"amplitude_scale": 0.0}, "amplitude_scale"),
    ({"amplitude_scale": -0.2}, "amplitude_scale"),
    ({"length_scale": 0.0}, "length_scale"),
    ({"length_scale": -100.0}, "length_scale"),
]


@pytest.mark.parametrize(("kwargs", "message"), REWARD_INVALID, ids=[str(k) for k, _ in REWARD_INVALID])
def test_invalid_reward_config(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RewardConfig(**kwargs)


def test_valid_edge_values_accepted() -> None:
    """Boundary values that are physically fine must not be rejected."""
    TetherParams(deploy_accel_coeff=2.99, angle_limit=1.5, horizon_orbits=0.01)
    Scenario(roll_amplitude_min=0.0, roll_amplitude_max=0.0, pitch_amplitude_min=0.1, pitch_amplitude_max=0.1)
    Scenario(length_min=1000.0, length_max=1000.0)
    RewardConfig(roll_weight=0.0, pitch_weight=0.0, length_weight=0.0, effort_weight=0.0)
    TetherParams(altitude=400e3, nominal_length=10e3, min_length=5e3, max_length=20e3)  # integers fine too
    TetherParams(control_interval=10, physics_substep=1)
