"""TetherLibration-v0 on the elastic tether: parameters, reset, observation, info, events, vector env.

The model's physics (energy balances, the rigid limit, the split's accuracy) is tested in
test_elastic.py and test_elastic_integrator.py; here, that the env runs it as documented.  The
expectations come from the mechanics: the static equilibrium of the spring, and the 1-D stretch
model's step limit (a rise du of the reel acceleration from axial rest swings the tension down by
(1 + rho) du) and jerk limit (a ramp at j swings it by at most 2 j / wd).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from baselines.stretch_limits import step_trough_ratio, stretch_safe_limits
from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams, TetherState, observation_to_state
from tether_env.physics.elastic import ELASTIC_STATE_FIELDS, ElasticTetherState, axial_period, line_axial_stiffness
from tether_env.physics.rigid import tension_per_mass

ELASTIC = TetherParams(tether_model="elastic")
OMEGA = ELASTIC.orbit_rate
K = ELASTIC.axial_stiffness
RHO = step_trough_ratio(ELASTIC.axial_damping_ratio)
AT_REST = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": 1000.0, "length_dot": 0.0}
LIBRATING = {"theta": 0.08, "theta_dot": -0.1 * OMEGA, "phi": -0.15, "phi_dot": 0.2 * OMEGA, "length": 1040.0,
             "length_dot": 0.3}  # fmt: skip
RIGID_INFO_KEYS = {"tension", "length_accel", "time", "roll_energy", "pitch_energy", "roll_amplitude",
                   "pitch_amplitude", "length_error", "captured", "termination_reason", "cost"}  # fmt: skip


def elastic_env(**kwargs: Any) -> TetherLibrationEnv:
    return TetherLibrationEnv(params=TetherParams(tether_model="elastic", **kwargs))


# -- parameters ---------------------------------------------------------------------------------


def test_rigid_stays_the_default() -> None:
    params = TetherParams()
    assert params.tether_model == "rigid" and not params.is_elastic and params.reel_jerk_limit == 0
    env = TetherLibrationEnv()
    _, info = env.reset(seed=0)
    assert isinstance(env.state, TetherState) and "stretch" not in info


def test_defaults_are_the_documented_line() -> None:
    # k = EA/m of a 1-mm line of E = 100 GPa on 50 kg; the axial period about 5 s at 1 km.
    assert ELASTIC.axial_stiffness == pytest.approx(line_axial_stiffness(100e9, 1e-3, 50.0), 1e-3)
    assert axial_period(K, ELASTIC.axial_damping_ratio, 1000.0) == pytest.approx(5.0, abs=0.05)
    assert ELASTIC.axial_damping_ratio == 0.05


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tether_model": "stretchy"}, "tether_model must be one of"),
        ({"tether_model": 1}, "tether_model must be one of"),
        ({"tether_model": "elastic", "axial_stiffness": 0.0}, "axial_stiffness must be > 0"),
        ({"tether_model": "elastic", "axial_stiffness": 1e-4}, "too slow next to the orbit rate"),
        ({"tether_model": "elastic", "axial_damping_ratio": 1.0}, "axial_damping_ratio must be in [0, 1)"),
        ({"tether_model": "elastic", "axial_damping_ratio": -0.1}, "axial_damping_ratio must be in [0, 1)"),
        ({"tether_model": "elastic", "reel_jerk_limit": -1.0}, "reel_jerk_limit must be >= 0"),
        ({"reel_jerk_limit": 1e-3}, "applies to the elastic tether only"),
        ({"tether_model": "elastic", "axial_stiffness": math.inf}, "must be finite"),
    ],
)
def test_bad_elastic_parameters_raise(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        TetherParams(**kwargs)


# -- the env ------------------------------------------------------------------------------------


def test_gymnasium_and_sb3_check_env_pass_without_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(gym.make("TetherLibration-v0", params=ELASTIC).unwrapped)
        sb3_check_env(elastic_env(), warn=True)
        sb3_check_env(elastic_env(reel_jerk_limit=4e-4), warn=True)


def test_make_and_make_vec_build_the_elastic_env() -> None:
    env = gym.make("TetherLibration-v0", params=ELASTIC)
    env.reset(seed=1)
    assert isinstance(env.unwrapped.state, ElasticTetherState)
    envs = gym.make_vec("TetherLibration-v0", num_envs=3, vectorization_mode="vector_entry_point", params=ELASTIC)
    envs.reset(seed=1)
    assert isinstance(envs.unwrapped.state, ElasticTetherState) and envs.unwrapped.state.reel_length.shape == (3,)


def test_six_field_reset_is_static_equilibrium() -> None:
    env = elastic_env()
    _, info = env.reset(options={"initial_state": LIBRATING})
    s = env.state
    for name in ("theta", "theta_dot", "phi", "phi_dot", "length", "length_dot"):
        assert getattr(s, name) == LIBRATING[name]
    # The spring carries the Eq. (3) tension at Lddot = 0, with no damper force (reel rate = length rate).
    t_eq = tension_per_mass(s.theta, s.theta_dot, s.phi, s.phi_dot, s.length, 0.0, OMEGA)
    assert K / s.reel_length * (s.length - s.reel_length) == pytest.approx(t_eq, rel=1e-12)
    assert s.reel_rate == s.length_dot
    assert info["tension"] == pytest.approx(t_eq, rel=1e-12)
    assert info["stretch"] == s.length - s.reel_length


def test_at_rest_with_no_libration_the_start_is_a_fixed_point() -> None:
    env = elastic_env()
    env.reset(options={"initial_state": AT_REST})
    start = np.array(env.state)
    for _ in range(10):
        _, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert not terminated
    # Lddot = 3 omega^2 L - (k/l)(L - l) = 0 exactly at the start: nothing moves but round-off.
    np.testing.assert_allclose(np.array(env.state), start, rtol=0, atol=1e-9)
    assert info["tension"] == pytest.approx(3 * OMEGA**2 * 1000.0, rel=1e-9)


def test_eight_field_reset_is_taken_as_given() -> None:
    spec = {**LIBRATING, "reel_length": 1039.9, "reel_rate": 0.25}
    env = elastic_env()
    _, info = env.reset(options={"initial_state": spec})
    assert tuple(env.state) == tuple(spec[name] for name in ELASTIC_STATE_FIELDS)
    stretch, rate = 0.1, 0.05
    force = K / 1039.9 * stretch + 2 * 0.05 * math.sqrt(K / 1039.9) * rate
    assert info["tension"] == pytest.approx(force, rel=1e-12)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({**AT_REST, "reel_length": 999.9}, "lacks \\['reel_rate'\\]"),
        ({**AT_REST, "reel_length": 400.0, "reel_rate": 0.0}, "reel_length must lie inside the stops"),
        ({**AT_REST, "reel_lenght": 999.0}, "unknown initial_state keys"),
        ({**AT_REST, "phi": 1.0, "theta_dot": -OMEGA}, "no taut equilibrium"),
        ({**AT_REST, "reel_length": "long", "reel_rate": 0.0}, "must be a real number"),
    ],
)
def test_bad_elastic_initial_states_raise(spec: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        elastic_env().reset(options={"initial_state": spec})


def test_same_seeds_draw_the_same_librations_as_the_rigid_env() -> None:
    rigid, elastic = TetherLibrationEnv(), elastic_env()
    for seed in range(5):
        rigid.reset(seed=seed)
        elastic.reset(seed=seed)
        assert tuple(elastic.state)[:6] == tuple(rigid.state)
        assert 0 < elastic.state.length - elastic.state.reel_length < 0.003  # the static stretch, about 2 mm


def test_observation_and_capture_use_the_reel_encoder() -> None:
    env = elastic_env()
    obs, info = env.reset(options={"initial_state": {**LIBRATING, "reel_length": 1039.5, "reel_rate": 0.2}})
    seen = observation_to_state(obs, ELASTIC)
    assert seen.length == pytest.approx(1039.5, abs=1e-4) and seen.length_dot == pytest.approx(0.2, rel=1e-6)
    assert info["length_error"] == 1039.5 - ELASTIC.nominal_length


def test_info_keys_and_length_accel_is_the_reel_command() -> None:
    env = elastic_env()
    _, info = env.reset(options={"initial_state": AT_REST})
    assert set(info) == RIGID_INFO_KEYS | {"stretch"}
    reel = env.state.reel_length
    _, _, _, _, info = env.step(np.array([0.3], dtype=np.float32))
    assert set(info) == RIGID_INFO_KEYS | {"stretch"}
    # The action map applied to the reel, at the start of the step: +1 is c omega^2 l.
    assert info["length_accel"] == pytest.approx(0.3 * ELASTIC.deploy_accel_gain * reel, rel=1e-7)
    assert info["stretch"] == env.state.length - env.state.reel_length
    _, _, _, _, info = env.step(np.array([-0.5], dtype=np.float32))
    assert info["length_accel"] == -0.5 * ELASTIC.brake_accel_limit


def test_reel_slew_limit_ramps_the_reel_acceleration() -> None:
    jerk = 1e-3
    env = elastic_env(reel_jerk_limit=jerk)
    env.reset(options={"initial_state": AT_REST})
    _, _, _, _, info = env.step(np.array([-1.0], dtype=np.float32))
    # From rest the brake's 0.1 m/s^2 is reached only after 100 s: after one 10-s step the reel is at -10 j.
    assert info["length_accel"] == pytest.approx(-10 * jerk, rel=1e-12)
    assert env.state.reel_rate == pytest.approx(-0.5 * jerk * 10.0**2, rel=1e-9)


def test_a_step_past_the_stretch_limit_slackens_the_tether_and_one_below_does_not() -> None:
    """From axial rest at 1 km, a rise du of the reel acceleration swings the tension to 3 omega^2 L - (1 + rho) du."""
    static = 3 * OMEGA**2 * 1000.0
    limit_action = static / (1 + RHO) / (ELASTIC.deploy_accel_gain * 1000.0)  # 0.72 of the deployment limit
    below = elastic_env()
    below.reset(options={"initial_state": AT_REST})
    action = np.float32(0.95 * limit_action)
    _, _, terminated, _, info = below.step(np.array([action]))
    assert not terminated
    rise = float(action) * ELASTIC.deploy_accel_gain * below.state.reel_length
    assert info["tension"] == pytest.approx(static - (1 + RHO) * rise, abs=0.01 * rise)
    above = elastic_env()
    above.reset(options={"initial_state": AT_REST})
    _, reward, terminated, _, info = above.step(np.array([1.05 * limit_action], dtype=np.float32))
    assert terminated and info["termination_reason"] == "tension" and info["tension"] < 0
    assert reward == -float(ELASTIC.max_episode_steps)


def test_releasing_the_brake_slackens_the_tether_unless_the_reel_slews() -> None:
    """The 0.1 m/s^2 brake is 65 times the step limit: releasing it at once is a slack step; a reel slewing
    at the stretch-safe jerk releases it with the tension's swing inside its margin."""
    jerk = stretch_safe_limits(TetherParams(), 1000.0).max_jerk
    for slew, slack in ((0.0, True), (jerk, False)):
        env = elastic_env(reel_jerk_limit=slew)
        env.reset(options={"initial_state": AT_REST})
        _, _, terminated, _, info = env.step(np.array([-1.0], dtype=np.float32))
        assert not terminated and info["tension"] >= 3 * OMEGA**2 * 1000.0 * (1 - 1e-9)  # braking pulls harder
        lowest = math.inf
        for _ in range(30):
            _, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
            lowest = min(lowest, info["tension"])
            if terminated:
                break
        assert terminated == slack and (info["termination_reason"] == "tension") == slack
        if not slack:
            assert lowest > 0


def test_full_brake_ends_at_the_reel_stop() -> None:
    env = elastic_env()
    env.reset(options={"initial_state": {**AT_REST, "length": 600.0}})
    for _ in range(100):
        _, _, terminated, _, info = env.step(np.array([-1.0], dtype=np.float32))
        if terminated:
            break
    assert terminated and info["termination_reason"] == "length"
    assert env.state.reel_length < ELASTIC.min_length


# -- the vector env -----------------------------------------------------------------------------

N = 5
SHORT = TetherParams(tether_model="elastic", horizon_orbits=0.05)  # 33 steps: truncations too


def mixed_actions(rng: np.random.Generator) -> np.ndarray:
    """Per sub-env: gentle random (taut), bang-bang (slack), full brake (length stop), small, random."""
    return np.array(
        [[rng.uniform(-0.01, 0.3)], [rng.choice([-1.0, 1.0])], [-1.0], [rng.uniform(0.0, 0.1)], [rng.uniform(-1, 1)]],
        dtype=np.float32,
    )


@pytest.mark.parametrize("params", [SHORT, TetherParams(tether_model="elastic", horizon_orbits=0.05,
                                                        reel_jerk_limit=1e-2)], ids=["steps", "slew"])  # fmt: skip
def test_vector_env_equals_single_envs_through_autoresets(params: TetherParams) -> None:
    venv = TetherLibrationVectorEnv(N, params=params)
    singles = [TetherLibrationEnv(params=params) for _ in range(N)]
    vobs, _ = venv.reset(seed=7)
    for i, env in enumerate(singles):
        obs, _ = env.reset(seed=7 + i)
        np.testing.assert_array_equal(vobs[i], obs)
    rng = np.random.default_rng(3)
    needs_reset = [False] * N
    reasons: set[str] = set()
    n_autoreset = 0
    for _ in range(120):
        actions = mixed_actions(rng)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(singles):
            if needs_reset[i]:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
                n_autoreset += 1
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            np.testing.assert_array_equal(vobs[i], obs)
            assert vrew[i] == reward and vterm[i] == terminated and vtrunc[i] == truncated
            for key in ("length_accel", "stretch", "time", "captured", "termination_reason"):
                assert vinfo[key][i] == info[key], key
            if not needs_reset[i]:
                assert vinfo["tension"][i] == info["tension"]
            np.testing.assert_array_equal(np.array(venv.state)[:, i], np.array(env.state))
            needs_reset[i] = terminated or truncated
            if terminated:
                reasons.add(info["termination_reason"])
    assert n_autoreset >= 8 and reasons >= {"tension", "length"}


def test_same_step_autoreset_reports_the_final_stretch() -> None:
    venv = TetherLibrationVectorEnv(2, params=SHORT, autoreset_mode=AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    _, _, terminated, _, info = venv.step(np.array([[0.0], [1.0]], dtype=np.float32))
    assert terminated[1] and not terminated[0]  # +1 from rest is past the step limit
    assert info["final_info"]["termination_reason"][1] == "tension"
    # The new episode starts in equilibrium: the reel's acceleration is reset with it.
    assert venv.reel_accel[1] == 0.0 and 0 < info["stretch"][1] < 0.003
