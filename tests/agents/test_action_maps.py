"""Agent-side action maps and observation features of agents.sb3_vec_env."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.sb3_vec_env import (
    ACTION_MAPS,
    SAFE_TENSION_SHARE,
    TetherSB3VecEnv,
    deployment_cap,
    feature_space,
    map_action,
    observation_features,
)
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.dynamics import linear_mode_state, tension_per_mass

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate


def _obs_of(states: np.ndarray) -> np.ndarray:
    env = TetherLibrationVectorEnv(num_envs=len(states))
    names = ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot")
    obs, _ = env.reset(options={"initial_state": {n: states[:, i] for i, n in enumerate(names)}})
    return obs


def test_direct_and_symmetric_scales() -> None:
    u = np.array([[-1.0], [-0.5], [0.0], [0.7], [1.5]])
    assert np.array_equal(map_action(u, "direct", PARAMS), np.clip(u, -1, 1))
    sym = map_action(u, "symmetric", PARAMS)
    # -1 asks for the deployment limit's magnitude at the nominal length.
    assert sym[0, 0] * PARAMS.brake_accel_limit == pytest.approx(-PARAMS.deploy_accel_gain * PARAMS.nominal_length)
    assert sym[1, 0] == pytest.approx(sym[0, 0] / 2)
    assert list(sym[2:, 0]) == [0.0, 0.7, 1.0]


def test_safe_maps_cap_deployment_where_tension_is_low() -> None:
    # At rest the cap is 0.75 * 3 omega^2 L / (2.25 omega^2 L) = 1: no cap.
    rest = linear_mode_state(0.0, 0.0, 0.0, 0.0, 1000.0, OMEGA).reshape(1, 6)
    # A pitch rate against the orbit lowers the static tension.
    low = linear_mode_state(0.0, 0.0, 0.3, -math.pi / 2, 1000.0, OMEGA).reshape(1, 6)
    low[0, 1] = -0.4 * OMEGA
    states = np.concatenate([rest, low])
    obs = _obs_of(states)
    for name in ("safe_symmetric", "safe_cubic"):
        mapped = map_action(np.ones((2, 1)), name, PARAMS, obs)
        assert mapped[0, 0] == pytest.approx(1.0)
        static = tension_per_mass(*[states[1, i] for i in range(5)], 0.0, OMEGA)
        applied = mapped[1, 0] * PARAMS.deploy_accel_gain * states[1, 4]
        assert 0.0 <= mapped[1, 0] < 1.0
        assert applied == pytest.approx(SAFE_TENSION_SHARE * static, rel=1e-5)
        with pytest.raises(ValueError, match="observation"):
            map_action(np.ones((1, 1)), name, PARAMS)


def test_safe_cubic_negative_half() -> None:
    obs = _obs_of(linear_mode_state(0.0, 0.0, 0.0, 0.0, 1000.0, OMEGA).reshape(1, 6).repeat(3, 0))
    mapped = map_action(np.array([[-1.0], [-0.5], [-0.1]]), "safe_cubic", PARAMS, obs)
    assert mapped[:, 0] == pytest.approx([-1.0, -0.125, -0.001])


def test_unknown_map_is_refused() -> None:
    assert "direct" in ACTION_MAPS
    with pytest.raises(ValueError, match="unknown action_map"):
        map_action(np.zeros((1, 1)), "teleport", PARAMS)


def test_phase_features_read_phase_and_amplitude() -> None:
    roll_phase, pitch_phase = 1.1, -2.0
    state = linear_mode_state(0.2, roll_phase, 0.01, pitch_phase, 1100.0, OMEGA).reshape(1, 6)
    obs = _obs_of(state)
    feats = observation_features(obs, "phase", PARAMS)
    assert feats.shape == (1, 13)
    assert np.array_equal(feats[:, :6], obs)
    # On the linear mode phi = A cos(psi), phi_dot = -2 omega A sin(psi): (cos psi, -sin psi).
    assert feats[0, 6:8] == pytest.approx([math.cos(roll_phase), -math.sin(roll_phase)], abs=1e-5)
    assert feats[0, 8] == pytest.approx(1.0, abs=1e-5)  # 0.2 rad -> 1
    assert feats[0, 9:11] == pytest.approx([math.cos(pitch_phase), -math.sin(pitch_phase)], abs=1e-4)
    assert feats[0, 11] == pytest.approx(0.0, abs=1e-4)  # the capture bound -> 0
    assert feats[0, 12] == pytest.approx(1.0, abs=1e-5)  # 100 m -> 1
    assert feature_space("phase", PARAMS).contains(feats[0])
    assert np.array_equal(observation_features(obs, "raw", PARAMS), obs)


def test_adapter_serves_features_and_keeps_terminal_observation_consistent() -> None:
    venv = TetherSB3VecEnv(4, action_map="direct", obs_features="phase")
    assert venv.observation_space.shape == (13,)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (4, 13)
    # Full brake reaches the 500 m stop from 900-1,100 m in about 11 steps of 10 s.
    finished = 0
    for _ in range(20):
        obs, _, dones, infos = venv.step(np.full((4, 1), -1.0))
        for i in np.flatnonzero(dones):
            finished += 1
            assert infos[i]["termination_reason"] == "length"
            assert infos[i]["terminal_observation"].shape == (13,)
            assert not infos[i]["TimeLimit.truncated"]
        assert all(venv.observation_space.contains(o) for o in obs)
    assert finished >= 4


def test_target_length_map_tracks_the_asked_length() -> None:
    from agents.sb3_vec_env import TARGET_LENGTH_RANGE

    env = TetherLibrationVectorEnv(num_envs=3)
    obs, _ = env.reset(options={"initial_state": {"length": [1000.0, 1000.0, 900.0]}})
    # At the nominal length and at rest, u = 0 asks for nothing.
    zero = map_action(np.zeros((3, 1)), "target_length", PARAMS, obs)
    assert zero[0, 0] == 0.0 and zero[1, 0] == 0.0
    # Holding u: the length settles on L_nom + u * range without overshooting past it, and
    # never more than the deployment cap is asked.
    u = np.array([[0.5], [-0.5], [0.0]])
    targets = PARAMS.nominal_length + u[:, 0] * TARGET_LENGTH_RANGE
    start = env.state.length.copy()
    for _ in range(400):
        command = map_action(u, "target_length", PARAMS, obs)
        assert np.all(command <= deployment_cap(obs, PARAMS).reshape(-1, 1) + 1e-12)
        obs, _, terminated, _, _ = env.step(command)
        assert not terminated.any()
        length = env.state.length
        assert np.all((length - targets) * np.sign(start - targets) >= -0.5)
    assert env.state.length == pytest.approx(targets, abs=1.0)
    with pytest.raises(ValueError, match="needs the observation"):
        map_action(u, "target_length", PARAMS)
