"""The yo-yo law against the note's claims, and its policy interface.

Thresholds are the note's / the issue's: roll 0.2 -> 0.01 rad within 8 orbits, no tension violation,
pitch and length end inside the environment's capture bounds, runs 180 deg of roll phase apart agree,
one pitch stroke removes >= 90 % of the pitch energy, 1,100 m -> 1,000 m within one orbit.
"""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import tether_env
from agents.app.reproduce.runs import (
    FIG4_CASE,
    FIG5_CASE,
    pitch_stroke_residuals,
    run_batch,
    sweep_states,
    symmetry,
)
from baselines import LengthStrokePolicy, YoYoParams, YoYoPolicy, ZeroPolicy
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS, linear_mode_state

PARAMS = TetherParams()
ORBIT = PARAMS.orbit_period


def _initial(state: np.ndarray) -> dict[str, np.ndarray]:
    return {name: state[..., i] for i, name in enumerate(STATE_FIELDS)}


@pytest.fixture(scope="module")
def fig5_sweep():
    """The note's phase sweep: Fig. 5 case, initial roll phase advanced 1/16 orbit per run."""
    return run_batch(sweep_states(FIG5_CASE, 16, PARAMS), PARAMS)


@pytest.fixture(scope="module")
def roll_runs():
    """Roll 0.2 rad (pitch zero, 1 km) at four roll phases, the first being the Fig. 4 case."""
    return run_batch(sweep_states(FIG4_CASE, 4, PARAMS, phase_step_orbits=1.0 / 32.0), PARAMS)


# -- the note's claims -------------------------------------------------------------------------------


def test_roll_damped_from_0_2_rad_within_8_orbits(roll_runs):
    assert np.all(roll_runs.roll_time <= 8 * ORBIT), roll_runs.roll_time / ORBIT
    assert roll_runs.reason == [""] * roll_runs.n  # no tension (or other) termination
    assert np.all(roll_runs.min_tension > 0)
    assert np.all(roll_runs.final["pitch_amplitude"] <= PARAMS.capture_pitch_amplitude)
    assert np.all(np.abs(roll_runs.final["length_error"]) <= PARAMS.capture_length_error)
    assert np.all(roll_runs.final["roll_amplitude"] <= PARAMS.capture_roll_amplitude)


def test_roll_damping_pumps_pitch_from_zero(roll_runs):
    # Fig. 4: the roll yo-yo pumps a pitch libration that started at zero.
    assert np.nanmax(roll_runs.series["pitch_amplitude"][:, 0]) > 0.02


def test_phase_sweep_has_no_tension_violation(fig5_sweep):
    assert fig5_sweep.reason == [""] * 16
    assert np.all(fig5_sweep.min_tension > 0)
    assert np.all(np.isfinite(fig5_sweep.capture_time))


def test_runs_180_deg_of_roll_phase_apart_agree(fig5_sweep):
    # 1/16 orbit is pi/4 of roll phase (roll frequency 2 omega): runs k and k + 4 start as mirror
    # images (phi, phi_dot) -> (-phi, -phi_dot); Eqs. (1)-(3) are symmetric under it.
    mirror = symmetry(fig5_sweep, 4, mirror=True)
    assert mirror["pairs"] == 12
    assert mirror["theta_rad"] < 1e-9
    assert mirror["phi_rad"] < 1e-9
    assert mirror["length_m"] < 1e-6
    same = symmetry(fig5_sweep, 8, mirror=False)  # 180 deg of orbit: the same initial state
    assert same["length_m"] < 1e-9
    np.testing.assert_allclose(fig5_sweep.capture_time[:12], fig5_sweep.capture_time[4:])


def test_pitch_only_libration_removed_in_one_stroke():
    for amplitude in (0.05, 0.1):
        result = pitch_stroke_residuals(PARAMS, amplitude, 8)
        assert result["deploy"]["runs"] > 0 and result["retract"]["runs"] > 0
        ratio = np.asarray(result["ratio"])
        assert np.all(np.isfinite(ratio))
        assert np.all(ratio <= 0.1), ratio  # >= 90 % of the pitch energy removed by one manoeuvre


@pytest.mark.parametrize("start", [1100.0, 900.0])
def test_length_control_reaches_nominal_within_one_orbit(start):
    state = linear_mode_state(0.0, 0.0, 0.0, 0.0, start, PARAMS.orbit_rate).reshape(1, 6)
    run = run_batch(state, replace(PARAMS, horizon_orbits=2.0))
    assert run.reason == [""]
    assert run.capture_time[0] < ORBIT
    assert abs(run.final["length_error"][0]) <= PARAMS.capture_length_error


def test_works_at_one_second_control_interval():
    fine = replace(PARAMS, control_interval=1.0, horizon_orbits=9.0)
    run = run_batch(sweep_states(FIG5_CASE, 1, fine), fine, record_every=10)
    assert run.reason == [""]
    assert run.roll_time[0] <= 8 * ORBIT
    assert np.isfinite(run.capture_time[0])


# -- tension-safe strokes ------------------------------------------------------------------------------


def test_deploy_action_is_the_commanded_acceleration():
    policy = YoYoPolicy(PARAMS)
    c = PARAMS.deploy_accel_coeff
    assert policy.deploy_action == pytest.approx(1.5**2 / c)
    assert YoYoPolicy(replace(PARAMS, deploy_accel_coeff=2.5)).deploy_action == pytest.approx(2.25 / 2.5)
    with pytest.raises(ValueError, match="deployment limit"):
        YoYoPolicy(replace(PARAMS, deploy_accel_coeff=2.0))


@pytest.mark.parametrize("interval", [10.0, 1.0])
def test_strokes_end_at_target_at_rest(interval):
    params = replace(PARAMS, control_interval=interval, horizon_orbits=0.15)
    rng = np.random.default_rng(3)
    n = 40
    start = rng.uniform(900.0, 1150.0, n)
    target = start + rng.choice([-1.0, 1.0], n) * rng.uniform(1.0, 120.0, n)
    env = TetherLibrationVectorEnv(n, params=params)
    rest = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": start, "length_dot": 0.0}
    obs, _ = env.reset(options={"initial_state": rest})
    policy = LengthStrokePolicy(env, target)
    for _ in range(params.max_episode_steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated.any()
        # Positive accelerations never exceed the commanded (1.5 omega)^2 L.
        assert np.all(info["length_accel"] <= (1.5 * PARAMS.orbit_rate) ** 2 * env.state.length * 1.01 + 1e-12)
    state = env.state
    assert policy.done.all()
    # Deployments land exactly (planned brake); a retraction's last interval is a fraction of the
    # commanded acceleration, off by at most (1.5 omega)^2 L h^2 / 8 (3 cm at 10 s).
    assert np.max(np.abs(state.length - target)) < 0.05
    assert np.max(np.abs(state.length_dot)) < 1e-5


def test_100_m_deployment_takes_the_cosh_time():
    from agents.app.reproduce.runs import stroke_time

    cosh = math.acosh(1.1) / (1.5 * PARAMS.orbit_rate)
    for interval in (10.0, 1.0):
        result = stroke_time(replace(PARAMS, control_interval=interval), 1000.0, 1100.0)
        assert cosh <= result["time_s"] <= cosh + 2 * interval + 10.0
        assert abs(result["final_length"] - 1100.0) < 0.05


# -- one policy, single env and vector env -----------------------------------------------------------


def test_single_env_and_vector_env_give_identical_actions():
    rng = np.random.default_rng(11)
    states = np.vstack(
        [
            sweep_states(FIG5_CASE, 1, PARAMS),
            linear_mode_state(0.15, 1.0, 0.08, 2.0, 950.0, PARAMS.orbit_rate),
            linear_mode_state(0.05, 4.0, 0.02, 5.0, 1080.0, PARAMS.orbit_rate),
        ]
    )
    states[:, 4] += rng.uniform(-1, 1, 3)
    n = states.shape[0]
    venv = TetherLibrationVectorEnv(n, params=PARAMS)
    vobs, _ = venv.reset(options={"initial_state": _initial(states)})
    vpolicy = YoYoPolicy(venv)
    envs = [gym.make(tether_env.ENV_ID) for _ in range(n)]
    policies = [YoYoPolicy(env) for env in envs]
    sobs = [env.reset(options={"initial_state": _initial(states[i])})[0] for i, env in enumerate(envs)]
    for _ in range(PARAMS.max_episode_steps):
        vact, _ = vpolicy.predict(vobs)
        for i in range(n):
            sact, _ = policies[i].predict(sobs[i])
            assert sact.shape == (1,)
            assert sact[0] == vact[i, 0]
            sobs[i], *_ = envs[i].step(sact)
        vobs, _, terminated, truncated, _ = venv.step(vact)
        assert not terminated.any()
        if truncated.any():
            break
    for env in envs:
        env.close()


def test_zero_policy_never_reels():
    env = TetherLibrationVectorEnv(8, params=replace(PARAMS, horizon_orbits=0.5))
    obs, _ = env.reset(seed=5)
    start = env.state.length
    policy = ZeroPolicy(env)
    for _ in range(env.max_episode_steps - 1):
        action, _ = policy.predict(obs)
        assert action.shape == (8, 1) and not action.any()
        obs, _, terminated, _, info = env.step(action)
        assert not terminated.any()
        assert not info["length_accel"].any()
    assert np.array_equal(env.state.length, start)
    assert not env.state.length_dot.any()
    single, _ = ZeroPolicy(gym.make(tether_env.ENV_ID)).predict(obs[0])
    assert single.shape == (1,) and single[0] == 0.0


# -- predict interface -------------------------------------------------------------------------------


def test_predict_shapes_and_dtype():
    env = gym.make(tether_env.ENV_ID)
    obs, _ = env.reset(seed=0)
    policy = YoYoPolicy(env)
    action, state = policy.predict(obs)
    assert action.shape == (1,) and action.dtype == np.float32
    assert state is None
    assert env.action_space.contains(action)
    batch = np.tile(obs, (5, 1))
    actions, state = policy.predict(batch, state="kept", deterministic=False)
    assert actions.shape == (5, 1) and actions.dtype == np.float32
    assert state == "kept"
    assert np.all(np.abs(actions) <= 1)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros(5))
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros((3, 7)))
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(batch, episode_start=np.zeros(4, dtype=bool))


def test_accepts_every_env_front():
    single = gym.make(tether_env.ENV_ID)
    vec = gym.make_vec(tether_env.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    for env in (single, single.unwrapped, vec, TetherLibrationVectorEnv(2), PARAMS):
        assert YoYoPolicy(env).env_params == PARAMS
    fine = replace(PARAMS, control_interval=1.0)
    made = gym.make(tether_env.ENV_ID, params=fine, max_episode_steps=fine.max_episode_steps)
    assert YoYoPolicy(made).env_params.control_interval == 1.0
    with pytest.raises(ValueError, match="TetherParams"):
        YoYoPolicy(object())


def test_episode_start_and_reset_forget_the_mode():
    # Start at the maximum roll angle: the law begins a retraction at once.
    state = linear_mode_state(0.2, 0.0, 0.0, 0.0, 1000.0, PARAMS.orbit_rate)
    venv = TetherLibrationVectorEnv(2, params=PARAMS)
    obs, _ = venv.reset(options={"initial_state": _initial(np.vstack([state, state]))})
    policy = YoYoPolicy(venv)
    first, _ = policy.predict(obs)
    assert first[0, 0] < 0 and np.array_equal(first[0], first[1])
    assert np.all(policy.stroke_kind == 1)
    action = first
    for _ in range(5):
        obs, *_ = venv.step(action)
        action, _ = policy.predict(obs)
    # Sub-env 1 "starts a new episode" with the original observation: it must act like a fresh policy.
    obs0, _ = TetherLibrationVectorEnv(1, params=PARAMS).reset(options={"initial_state": _initial(state)})
    obs, *_ = venv.step(action)
    obs[1] = obs0[0]
    actions, _ = policy.predict(obs, episode_start=np.array([False, True]))
    assert actions[1, 0] == first[1, 0]
    assert policy.stroke_kind[0] == 1
    policy.reset(np.array([True, False]))
    assert policy.stroke_kind[0] == 0 and policy.stroke_kind[1] == 1
    policy.reset()
    assert not policy.stroke_kind.any()
    with pytest.raises(ValueError, match="mask"):
        policy.reset(np.array([True]))


def test_law_parameters_are_validated():
    assert YoYoPolicy(PARAMS, lower_length=900.0).params.lower_length == 900.0
    assert YoYoPolicy(PARAMS, params=YoYoParams(residual_angle=0.02)).params.residual_angle == 0.02
    with pytest.raises(ValueError, match="unknown"):
        YoYoPolicy(PARAMS, no_such_parameter=1.0)
    with pytest.raises(ValueError, match="lower_length"):
        YoYoParams(lower_length=1100.0)
    with pytest.raises(ValueError, match="finite"):
        YoYoParams(residual_angle=math.nan)
    with pytest.raises(ValueError, match="residual_angle"):
        YoYoParams(residual_angle=0.0)
    with pytest.raises(ValueError, match="length stops"):
        YoYoPolicy(PARAMS, lower_length=400.0)


def test_predict_is_fast_for_a_thousand_envs():
    # Not a timing assertion on a shared machine; a generous bound that catches a Python loop.
    import time

    env = TetherLibrationVectorEnv(1000, params=PARAMS)
    obs, _ = env.reset(seed=0)
    policy = YoYoPolicy(env)
    policy.predict(obs)
    best = math.inf
    for _ in range(20):
        t0 = time.perf_counter()
        policy.predict(obs)
        best = min(best, time.perf_counter() - t0)
    assert best < 5e-3
