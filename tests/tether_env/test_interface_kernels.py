"""The compiled interface kernels give the numpy interface's numbers bit for bit, and the vector wrapper uses them."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import FEATURE_COUNT, AgentInterface
from tether_env.envs.interface_kernels import commands_batch, features_batch, interface_kernel_params
from tether_env.envs.wrappers import VectorAgentInterface

PARAMS = TetherParams()
SETTINGS = [
    {},
    {"target_shape": "quadratic"},
    {"kind": "reel_command"},
    {"kind": "reel_command", "stop_margin": 0.0, "cap_share": 0.5},
    {"kind": "reel_command", "stop_margin": 60.0, "accel_step_limit": 2e-3},
    {"accel_step_limit": 1e-4},
    {"accel_step_limit": 3e-3, "target_shape": "quadratic", "cap_share": 0.5},
]


def random_batch(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Observations across scales (tiny librations to beyond the limits, exact zeros), outputs beyond [-1, 1]
    (and exact zeros), last commands in [-1, 1]."""
    obs = rng.normal(size=(n, 6)) * rng.choice([1e-5, 1e-2, 0.3, 1.0, 4.0], size=(n, 6))
    obs[rng.random((n, 6)) < 0.02] = 0.0
    output = rng.uniform(-1.3, 1.3, size=(n, 1))
    output[rng.random(n) < 0.02] = 0.0
    previous = rng.uniform(-1.0, 1.0, size=(n, 1))
    return obs.astype(np.float32), output, previous


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit (signed zeros told apart, NaN equal to NaN)."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("settings", SETTINGS)
def test_kernels_equal_the_numpy_interface_bit_for_bit(settings: dict[str, object]) -> None:
    interface = AgentInterface(PARAMS, **settings)  # type: ignore[arg-type]
    kernel = interface_kernel_params(interface)
    obs, output, previous = random_batch(np.random.default_rng(len(str(settings))), 20_000)
    features = np.empty((len(obs), FEATURE_COUNT), dtype=np.float32)
    features_batch(obs, kernel, features)
    assert same_bits(features, interface.features(obs))
    features64 = np.empty_like(features)
    features_batch(obs.astype(np.float64) * 1.1, kernel, features64)  # float64 observations (an estimator's)
    assert same_bits(features64, interface.features(obs.astype(np.float64) * 1.1))
    commands = np.empty((len(obs), 1))
    commands_batch(output, obs, previous, kernel, commands)
    reference = interface.limit_step(interface.command(output, obs), previous, obs)
    assert same_bits(commands, reference)
    assert np.all(np.isfinite(commands)) and np.all(np.abs(commands) <= 1.0)
    if interface.kind == "reel_command":  # the batch reaches both stops: the guard overrides both ways
        capped = np.minimum(np.clip(output, -1.0, 1.0), interface.deployment_cap(obs).reshape(-1, 1))
        guarded = interface.command(output, obs)
        assert np.sum((guarded == -1.0) & (capped > -1.0)) > 100  # the brake ahead of the upper stop
        assert np.sum(guarded > capped) > 100  # the deployment at the cap ahead of the lower stop


def test_the_kernels_stop_guard_is_the_numpy_guard_at_its_thresholds() -> None:
    """Reel commands from states that, held one step, end just inside and just outside the guard's
    thresholds (the margins where a rounding difference would show) give the numpy guard's commands."""
    interface = AgentInterface(PARAMS, kind="reel_command", stop_margin=5.0)
    rng = np.random.default_rng(11)
    n = 20_000
    obs = np.zeros((n, 6))
    obs[:, :4] = rng.normal(scale=0.2, size=(n, 4))
    rate = rng.uniform(-12.0, 12.0, size=n)
    upper = rate > 0  # toward the upper stop: where the braking distance just fits, +- a few cm
    room = np.where(upper, rate**2 / (2.0 * PARAMS.brake_accel_limit), 0.0)
    length = np.where(upper, PARAMS.max_length - 5.0 - room, PARAMS.min_length + 5.0 + rng.uniform(0, 200, n))
    length += rng.normal(scale=0.05, size=n) - rate * PARAMS.control_interval
    obs[:, 4] = (length - PARAMS.nominal_length) / 100.0
    obs[:, 5] = rate
    obs32 = obs.astype(np.float32)
    output = rng.uniform(-1.0, 1.0, size=(n, 1))
    commands = np.empty((n, 1))
    commands_batch(output, obs32, np.zeros((n, 1)), interface_kernel_params(interface), commands)
    reference = interface.command(output, obs32)
    assert same_bits(commands, reference)
    assert 0.05 < np.mean(reference[upper] == -1.0) < 0.95  # both sides of the brake threshold are visited


@pytest.mark.parametrize("kind", ["target_length", "reel_command"])
def test_the_vector_wrapper_steps_as_the_numpy_interface_does(kind: str) -> None:
    """The wrapper's features and env commands, step by step through episode ends, are those of the numpy
    interface applied to the inner env's observations."""
    short = TetherParams(horizon_orbits=0.05)  # 33 steps: several episode ends (SAME_STEP final_obs)
    interface = AgentInterface(short, accel_step_limit=2e-3, kind=kind)
    inner = TetherLibrationVectorEnv(6, params=short, autoreset_mode=AutoresetMode.SAME_STEP)
    seen: dict[str, Any] = {}
    inner_step = inner.step

    def recording_step(actions: Any) -> Any:
        seen["result"] = inner_step(actions)
        return seen["result"]

    inner.step = recording_step  # type: ignore[method-assign]
    env = VectorAgentInterface(inner, interface)
    features, _ = env.reset(seed=3)
    last, _ = TetherLibrationVectorEnv(6, params=short).reset(seed=3)
    assert same_bits(features, interface.features(last))
    previous = np.zeros((6, 1))
    rng = np.random.default_rng(5)
    finals = 0
    for _ in range(80):
        output = rng.uniform(-1.0, 1.0, size=(6, 1)).astype(np.float32)
        expected = interface.limit_step(interface.command(output, last), previous, last)
        features, _, terminated, truncated, info = env.step(output)
        assert same_bits(info["command"], expected[:, 0].astype(np.float32).astype(np.float64))
        last, _, _, _, inner_info = seen["result"]
        assert same_bits(features, interface.features(last))
        for i in np.flatnonzero(inner_info.get("_final_obs", np.zeros(6, bool))):
            assert same_bits(info["final_obs"][i], interface.features(inner_info["final_obs"][i]))
            finals += 1
        previous = np.where((terminated | truncated).reshape(-1, 1), 0.0, expected)
    assert finals > 0
