"""The agent interface: the target-length command, the deployment cap and the phase features."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import FEATURE_COUNT, AgentInterface
from tether_env.physics.rigid import STATE_FIELDS, linear_mode_state, tension_per_mass

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
INTERFACE = AgentInterface(PARAMS)


def _obs_of(states: np.ndarray) -> np.ndarray:
    env = TetherLibrationVectorEnv(num_envs=len(states))
    obs, _ = env.reset(options={"initial_state": {n: states[:, i] for i, n in enumerate(STATE_FIELDS)}})
    return obs


def test_cap_is_a_share_of_the_static_tension() -> None:
    # At rest the cap is 0.75 * 3 omega^2 L / (2.25 omega^2 L) = 1: no cap.
    rest = linear_mode_state(0.0, 0.0, 0.0, 0.0, 1000.0, OMEGA).reshape(1, 6)
    # A pitch rate against the orbit lowers the static tension.
    low = linear_mode_state(0.0, 0.0, 0.3, -math.pi / 2, 1000.0, OMEGA).reshape(1, 6)
    low[0, 1] = -0.4 * OMEGA
    states = np.concatenate([rest, low])
    cap = INTERFACE.deployment_cap(_obs_of(states))
    assert cap[0] == pytest.approx(1.0)
    static = tension_per_mass(*[states[1, i] for i in range(5)], 0.0, OMEGA)
    assert 0.0 <= cap[1] < 1.0
    assert cap[1] * PARAMS.deploy_accel_gain * states[1, 4] == pytest.approx(0.75 * static, rel=1e-5)


def test_command_is_the_pd_law_in_env_units() -> None:
    states = np.array([[0.0, 0.0, 0.0, 0.0, 950.0, 0.1], [0.0, 0.0, 0.0, 0.0, 1050.0, 0.0]])
    obs = _obs_of(states)
    u = np.array([[0.25], [0.0]])
    command = INTERFACE.command(u, obs)
    w = INTERFACE.tracking_rate
    deploy = w * w * (1050.0 - 950.0) - 2 * w * 0.1  # > 0: a share of c omega^2 L
    retract = w * w * (1000.0 - 1050.0)  # < 0: a share of the brake
    assert command[0, 0] == pytest.approx(deploy / (PARAMS.deploy_accel_gain * 950.0), rel=1e-6)
    assert command[1, 0] == pytest.approx(retract / PARAMS.brake_accel_limit, rel=1e-6)
    assert command.shape == u.shape


def test_target_length_command_tracks_the_asked_length() -> None:
    env = TetherLibrationVectorEnv(num_envs=3)
    lengths = [1000.0, 1000.0, 900.0]
    at_rest = {name: [0.0] * 3 for name in STATE_FIELDS} | {"length": lengths}
    obs, _ = env.reset(options={"initial_state": at_rest})
    # At the nominal length and at rest, u = 0 asks for nothing.
    zero = INTERFACE.command(np.zeros((3, 1)), obs)
    assert zero[0, 0] == 0.0 and zero[1, 0] == 0.0
    # Holding u: the length settles on L_nom + u * range without overshooting past it, and
    # never more than the deployment cap is asked.
    u = np.array([[0.5], [-0.5], [0.0]])
    targets = PARAMS.nominal_length + u[:, 0] * INTERFACE.target_range
    start = env.state.length.copy()
    for _ in range(400):
        command = INTERFACE.command(u, obs)
        assert np.all(command <= INTERFACE.deployment_cap(obs).reshape(-1, 1) + 1e-12)
        obs, _, terminated, _, _ = env.step(command)
        assert not terminated.any()
        assert np.all((env.state.length - targets) * np.sign(start - targets) >= -0.5)
    assert env.state.length == pytest.approx(targets, abs=1.0)


def test_phase_features_read_phase_and_amplitude() -> None:
    roll_phase, pitch_phase = 1.1, -2.0
    state = linear_mode_state(0.2, roll_phase, 0.01, pitch_phase, 1100.0, OMEGA).reshape(1, 6)
    obs = _obs_of(state)
    feats = INTERFACE.features(obs)
    assert feats.shape == (1, FEATURE_COUNT)
    assert np.array_equal(feats[:, :6], obs)
    # On the linear mode phi = A cos(psi), phi_dot = -2 omega A sin(psi): (cos psi, -sin psi).
    assert feats[0, 6:8] == pytest.approx([math.cos(roll_phase), -math.sin(roll_phase)], abs=1e-5)
    assert feats[0, 8] == pytest.approx(1.0, abs=1e-5)  # 0.2 rad -> 1
    assert feats[0, 9:11] == pytest.approx([math.cos(pitch_phase), -math.sin(pitch_phase)], abs=1e-4)
    assert feats[0, 11] == pytest.approx(0.0, abs=1e-4)  # the capture bound -> 0
    assert feats[0, 12] == pytest.approx(1.0, abs=1e-5)  # 100 m -> 1
    assert INTERFACE.feature_space.contains(feats[0])
    assert np.array_equal(INTERFACE.features(obs[0]), feats[0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("target_range", 0.0),
        ("tracking_rate", math.nan),
        ("cap_share", 1.5),
        ("cap_share", 0.0),
        ("accel_step_limit", -1e-4),
        ("accel_step_limit", math.inf),
    ],
)
def test_bad_settings_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        AgentInterface(PARAMS, **{field: value})


def test_limit_step_moves_the_acceleration_by_at_most_the_limit() -> None:
    limit = 2e-4
    interface = AgentInterface(PARAMS, accel_step_limit=limit)
    obs = _obs_of(np.array([[0.0, 0.0, 0.0, 0.0, 900.0, 0.0]] * 4))
    previous = np.array([[0.0], [0.5], [-0.01], [0.0]])
    wanted = np.array([[1.0], [0.5], [-1.0], [0.001]])
    out = interface.limit_step(wanted, previous, obs)
    gain = PARAMS.deploy_accel_gain * 900.0

    def accel(a: np.ndarray) -> np.ndarray:
        return np.where(a >= 0, a * gain, a * PARAMS.brake_accel_limit)

    assert out[0, 0] == pytest.approx(limit / gain)  # a rise from rest, cut to the limit
    assert out[1, 0] == 0.5  # no change asked
    assert accel(out[2:3])[0, 0] == pytest.approx(accel(previous[2:3])[0, 0] - limit)  # a brake step, cut
    assert out[3, 0] == 0.001  # within the limit: unchanged
    assert np.all(np.abs(accel(out) - accel(previous)) <= limit * (1 + 1e-12))
    assert np.array_equal(INTERFACE.limit_step(wanted, previous, obs), wanted)  # no limit: identity
    assert AgentInterface(PARAMS, accel_step_limit=limit).describe()["accel_step_limit"] == limit


def test_the_reel_command_kind_passes_the_output_under_the_deployment_cap() -> None:
    params = TetherParams()
    interface = AgentInterface(params, kind="reel_command", cap_share=0.9)
    obs = np.array([[0.0, 0.0, 0.5, 0.0, 0.0, 0.0], [0.1, -0.2, 0.3, 0.4, -1.0, 0.5]])
    cap = interface.deployment_cap(obs)
    out = np.array([[1.0], [-0.4]])
    np.testing.assert_array_equal(interface.command(out, obs), np.minimum(out, cap.reshape(out.shape)))
    assert interface.command(np.array([[-3.0]]), obs[:1])[0, 0] == -1.0
    assert interface.describe()["kind"] == "reel_command"
    with pytest.raises(ValueError, match=r"AgentInterface\.kind"):
        AgentInterface(params, kind="torque")


@pytest.mark.parametrize("start", [(1400.0, 0.8), (700.0, -0.5), (600.0, -0.2)])
def test_the_stop_guard_keeps_a_held_full_command_off_the_stops(start: tuple[float, float]) -> None:
    """A reel command held at +1 toward the upper stop, or -1 toward the lower one, from a fast approach: the
    guard stops the tether inside the stops (less its margin), where the raw command would hit them."""
    from tether_env import TetherLibrationEnv

    params = TetherParams()
    length, rate = start
    interface = AgentInterface(params, kind="reel_command", cap_share=0.9)
    env = TetherLibrationEnv(params=params)
    state = dict(zip(STATE_FIELDS, (0.0, 0.0, 0.0, 0.0, length, rate), strict=True))
    output = np.array([[1.0 if rate >= 0 else -1.0]])
    obs, _ = env.reset(options={"initial_state": state})
    for _ in range(300):
        obs, _, terminated, _, info = env.step(interface.command(output, obs[None, :])[0].astype(np.float32))
        assert not terminated, info["termination_reason"]
        margin = interface.stop_margin
        assert params.min_length + margin <= env.state.length <= params.max_length - margin
    raw = TetherLibrationEnv(params=params)
    raw.reset(options={"initial_state": state})
    reasons = []
    for _ in range(300):
        _, _, terminated, _, info = raw.step(np.array([output[0, 0]], dtype=np.float32))
        if terminated:
            reasons.append(info["termination_reason"])
            break
    assert reasons == ["length"]  # without the guard the same command runs into the stop
