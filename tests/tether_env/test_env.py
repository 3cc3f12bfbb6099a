"""Behaviour of the single TetherLibration-v0 environment."""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import tether_env
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
ENV_ID = "TetherLibration-v0"
INFO_KEYS = {
    "tension",
    "length_accel",
    "time",
    "roll_energy",
    "pitch_energy",
    "roll_amplitude",
    "pitch_amplitude",
    "length_error",
    "captured",
    "termination_reason",
}
EQUILIBRIUM = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": 1000.0, "length_dot": 0.0}


@pytest.fixture
def env() -> Iterator[gym.Env[Any, Any]]:
    e = gym.make(ENV_ID)
    yield e
    e.close()


@pytest.fixture
def short_params() -> TetherParams:
    """A horizon of 0.05 orbits: 33 control steps."""
    return TetherParams(horizon_orbits=0.05)


def act(a: float) -> np.ndarray:
    return np.array([a], dtype=np.float32)


def rollout(
    env: gym.Env[Any, Any], policy: Callable[[int, np.ndarray], float], **reset_kwargs: Any
) -> tuple[float, int, dict[str, Any], bool, bool]:
    obs, info = env.reset(**reset_kwargs)
    total, k = 0.0, 0
    while True:
        obs, r, terminated, truncated, info = env.step(act(policy(k, obs)))
        total += float(r)
        k += 1
        if terminated or truncated:
            return total, k, info, terminated, truncated


# ---------------------------------------------------------------------------
# API conformance
# ---------------------------------------------------------------------------


def test_gymnasium_check_env_passes_without_warnings() -> None:
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
    env.close()


def test_sb3_check_env_passes_without_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(TetherLibrationEnv(), warn=True)


def test_gym_make_with_passive_checker_emits_no_warnings(env: gym.Env[Any, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=1)
        for _ in range(5):
            env.step(env.action_space.sample())


def test_registration() -> None:
    spec = gym.spec(ENV_ID)
    assert spec.entry_point == "tether_env.envs.libration:TetherLibrationEnv"
    assert spec.vector_entry_point == "tether_env.envs.vector:TetherLibrationVectorEnv"
    assert spec.max_episode_steps == PARAMS.max_episode_steps == tether_env.DEFAULT_MAX_EPISODE_STEPS
    assert isinstance(gym.make(ENV_ID).unwrapped, TetherLibrationEnv)


def test_spaces(env: gym.Env[Any, Any]) -> None:
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.observation_space.shape == (6,) and env.observation_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space


def test_make_vec_with_vector_entry_point() -> None:
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, tether_env.TetherLibrationVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 6)
    obs, reward, terminated, truncated, _info = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert obs.shape == (3, 6) and reward.shape == (3,) and terminated.shape == truncated.shape == (3,)
    venv.close()


def test_horizon_change_requires_matching_max_episode_steps(short_params: TetherParams) -> None:
    # make_vec hands the registered max_episode_steps to the vector env, which rejects the mismatch
    with pytest.raises(ValueError, match="max_episode_steps"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", params=short_params)
    okv = gym.make_vec(
        ENV_ID,
        num_envs=2,
        vectorization_mode="vector_entry_point",
        params=short_params,
        max_episode_steps=short_params.max_episode_steps,
    )
    okv.reset(seed=0)
    ok = gym.make(ENV_ID, params=short_params, max_episode_steps=short_params.max_episode_steps)
    assert ok.spec is not None and ok.spec.max_episode_steps == short_params.max_episode_steps
    _, k, _, terminated, truncated = rollout(ok, lambda k, o: 0.0, seed=0)
    assert truncated and not terminated and k == short_params.max_episode_steps


def test_shorter_horizon_truncates_even_without_max_episode_steps(short_params: TetherParams) -> None:
    """gym.make gives the unwrapped env no view of its TimeLimit (gymnasium 1.x sets the unwrapped spec's
    max_episode_steps to None), so the env cannot check it; it truncates at its own horizon regardless."""
    env = gym.make(ENV_ID, params=short_params)
    env.reset(seed=0)
    _, k, _, terminated, truncated = rollout(env, lambda k, o: 0.0, seed=0)
    assert truncated and not terminated and k == short_params.max_episode_steps


def test_env_checks_a_spec_that_carries_max_episode_steps(short_params: TetherParams) -> None:
    env = TetherLibrationEnv(params=short_params)
    env.spec = gym.spec(ENV_ID)  # the registered spec: 7,741 steps, not 33
    with pytest.raises(ValueError, match=r"max_episode_steps=params\.max_episode_steps"):
        env.reset(seed=0)


# ---------------------------------------------------------------------------
# Determinism
# ---------------------------------------------------------------------------


def random_trajectory(seed: int, n: int = 300) -> list[tuple[Any, ...]]:
    env = gym.make(ENV_ID)
    rng = np.random.default_rng(1234)  # the same actions for every env seed
    obs, info = env.reset(seed=seed)
    out: list[tuple[Any, ...]] = [(obs, info)]
    for _ in range(n):
        obs, r, te, tr, info = env.step(rng.uniform(-0.05, 1.0, size=1).astype(np.float32))
        out.append((obs, r, te, tr, info))
        if te or tr:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def test_equal_seeds_give_identical_trajectories() -> None:
    a, b = random_trajectory(5), random_trajectory(5)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]


def test_different_seeds_differ() -> None:
    a, b = random_trajectory(5, 5), random_trajectory(6, 5)
    assert not np.array_equal(a[0][0], b[0][0])
    assert not np.array_equal(a[-1][0], b[-1][0])


def test_unseeded_reset_continues_the_seeded_stream() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=3)
    second = env.reset()[0]
    env.reset(seed=3)
    np.testing.assert_array_equal(env.reset()[0], second)


# ---------------------------------------------------------------------------
# Initial states and the scenarios
# ---------------------------------------------------------------------------


def test_initial_state_option_is_exact(env: gym.Env[Any, Any]) -> None:
    spec = {"theta": 0.05, "theta_dot": -1.3e-4, "phi": -0.12, "phi_dot": 2.1e-4, "length": 1043.5, "length_dot": 0.25}
    obs, info = env.reset(seed=0, options={"initial_state": spec})
    state = env.unwrapped.state  # type: ignore[attr-defined]
    assert state._asdict() == spec
    assert set(state._fields) == set(STATE_FIELDS)
    assert info["length_error"] == pytest.approx(43.5)
    np.testing.assert_allclose(tether_env.observation_to_state(obs, PARAMS), tuple(spec.values()), rtol=1e-6)


def test_initial_state_needs_all_six_fields(env: gym.Env[Any, Any]) -> None:
    with pytest.raises(ValueError, match=r"initial_state lacks \['theta', 'theta_dot'"):
        env.reset(options={"initial_state": {"phi": 0.1, "phi_dot": 0.0, "length": 1000.0, "length_dot": 0.0}})


@pytest.mark.parametrize("value", ["0.1", True, None, 1j, [0.1]])
def test_initial_state_values_must_be_real_scalars(env: gym.Env[Any, Any], value: Any) -> None:
    with pytest.raises(ValueError, match=r"initial_state\['phi'\]"):
        env.reset(options={"initial_state": {**EQUILIBRIUM, "phi": value}})


def test_unknown_reset_option_is_refused(env: gym.Env[Any, Any]) -> None:
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['intial_state'\]"):
        env.reset(options={"intial_state": EQUILIBRIUM})


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"psi": 0.1}, "unknown initial_state keys"),
        ({"theta": math.nan}, "finite"),
        ({"phi_dot": math.inf}, "finite"),
        ({"length": 500.0}, "inside the stops"),
        ({"length": 1600.0}, "inside the stops"),
        ({"length": -1.0}, "inside the stops"),
        ({"phi": 1.2}, "angle limit"),
        ({"theta": -1.1}, "angle limit"),
        ({"theta": "zero"}, "must be a real number"),
        ({"theta": [0.1, 0.2]}, "scalar"),
        ([0.0] * 6, "must be a dict"),
    ],
)
def test_bad_initial_state_raises(env: gym.Env[Any, Any], spec: Any, message: str) -> None:
    full = {**EQUILIBRIUM, **spec} if isinstance(spec, dict) else spec
    with pytest.raises(ValueError, match=message):
        env.reset(options={"initial_state": full})


def test_bad_options_raise(env: gym.Env[Any, Any]) -> None:
    with pytest.raises(ValueError, match="options"):
        env.reset(options=[("initial_state", {})])  # type: ignore[arg-type]


@pytest.mark.parametrize("scenario", ["paper", "hard"])
def test_random_initial_states_lie_in_the_scenario(scenario: str) -> None:
    sc = tether_env.get_scenario(scenario)
    env = gym.make(ENV_ID, scenario=scenario)
    roll, pitch, lengths = [], [], []
    for seed in range(200):
        _, info = env.reset(seed=seed)
        s = env.unwrapped.state  # type: ignore[attr-defined]
        assert s.length_dot == 0.0
        roll.append(info["roll_amplitude"])
        pitch.append(info["pitch_amplitude"])
        lengths.append(s.length)
    # linear-mode amplitudes recovered from the Eq. (12a) metrics
    assert max(roll) <= sc.roll_amplitude_max + 1e-12 and min(roll) >= sc.roll_amplitude_min
    assert max(pitch) <= sc.pitch_amplitude_max + 1e-12
    assert max(roll) > 0.9 * sc.roll_amplitude_max and max(pitch) > 0.9 * sc.pitch_amplitude_max
    assert sc.length_min <= min(lengths) < sc.length_min + 20 and sc.length_max - 20 < max(lengths) <= sc.length_max


# ---------------------------------------------------------------------------
# Actions
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("action", "expected"),
    [
        (1.0, "deploy"),
        (0.5, "deploy"),
        (3.0, "deploy-clipped"),
        (0.0, "zero"),
        (-0.5, "brake"),
        (-1.0, "brake"),
        (-7.0, "brake-clipped"),
    ],
)
def test_length_accel_follows_the_documented_action_map(env: gym.Env[Any, Any], action: float, expected: str) -> None:
    length = 1100.0
    env.reset(options={"initial_state": {**EQUILIBRIUM, "length": length}})
    _, _, terminated, _, info = env.step(act(action))
    assert not terminated
    deploy_limit = PARAMS.deploy_accel_coeff * OMEGA**2 * length
    a = max(-1.0, min(1.0, action))
    want = a * deploy_limit if a >= 0 else a * PARAMS.brake_accel_limit
    assert info["length_accel"] == pytest.approx(want, rel=1e-12, abs=1e-18)
    if expected == "deploy-clipped":
        assert info["length_accel"] == pytest.approx(deploy_limit, rel=1e-12)
    if expected == "brake-clipped":
        assert info["length_accel"] == pytest.approx(-PARAMS.brake_accel_limit, rel=1e-12)
    # The tether on the local vertical: T/m = 3 omega^2 L - Lddot (Eq. 3); the step moves it only a little.
    assert info["tension"] == pytest.approx(3 * OMEGA**2 * length - want, rel=2e-3)
    # and the length really accelerated as commanded: Ldot after 10 s is Lddot * 10 s (to first order)
    assert env.unwrapped.state.length_dot == pytest.approx(want * PARAMS.control_interval, rel=1e-3, abs=1e-15)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    "action",
    [
        np.array([np.nan], dtype=np.float32),
        np.array([np.inf]),
        np.array([-np.inf]),
        np.zeros(2, dtype=np.float32),
        np.zeros((1, 1), dtype=np.float32),
        np.zeros(0),
        "forward",
        None,
    ],
    ids=["nan", "inf", "-inf", "shape(2,)", "shape(1,1)", "empty", "str", "None"],
)
def test_bad_actions_raise(action: Any) -> None:
    env = TetherLibrationEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    env.step(act(0.0))  # the env is still usable after a rejected action


def test_none_action_is_named_as_such() -> None:
    env = TetherLibrationEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be a real number or an array of them, got None"):
        env.step(None)


def test_scalar_action_is_accepted() -> None:
    a, b = TetherLibrationEnv(), TetherLibrationEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    np.testing.assert_array_equal(a.step(0.3)[0], b.step(act(0.3))[0])  # type: ignore[arg-type]


def test_step_before_reset_raises() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        TetherLibrationEnv().step(act(0.0))
    with pytest.raises(ResetNeeded):
        gym.make(ENV_ID).step(act(0.0))


def test_step_after_termination_raises(env: gym.Env[Any, Any]) -> None:
    rollout(env, lambda k, o: -1.0, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(act(0.0))


# ---------------------------------------------------------------------------
# Episode end
# ---------------------------------------------------------------------------


def test_full_brake_ends_at_the_lower_length_stop(env: gym.Env[Any, Any]) -> None:
    env.reset(seed=0)
    length0 = env.unwrapped.state.length  # type: ignore[attr-defined]
    _, k, info, terminated, truncated = rollout(env, lambda k, o: -1.0, seed=0)
    assert terminated and not truncated and info["termination_reason"] == "length"
    # L = L0 - 1/2 b t^2 (RK4 is exact for it) and the episode ends at the first substep below the stop
    t = info["time"]
    b = PARAMS.brake_accel_limit
    length = env.unwrapped.state.length  # type: ignore[attr-defined]
    assert length == pytest.approx(length0 - 0.5 * b * t**2, abs=1e-9)
    assert length < PARAMS.min_length <= length0 - 0.5 * b * (t - PARAMS.physics_substep) ** 2
    assert k == math.ceil(t / PARAMS.control_interval)


def test_full_deployment_against_a_backward_pitch_rate_slackens_the_tether(env: gym.Env[Any, Any]) -> None:
    """theta_dot = -omega on the vertical: T/m = L (0 + 2 omega^2) - c omega^2 L < 0 at full deployment."""
    env.reset(options={"initial_state": {**EQUILIBRIUM, "theta_dot": -OMEGA}})
    _, _reward, terminated, truncated, info = env.step(act(1.0))
    assert terminated and not truncated and info["termination_reason"] == "tension"
    assert info["tension"] < 0
    assert info["tension"] == pytest.approx((2.0 - PARAMS.deploy_accel_coeff) * OMEGA**2 * 1000.0, rel=1e-9)
    # the same state with no command keeps the tether taut (2 omega^2 L > 0)
    env.reset(options={"initial_state": {**EQUILIBRIUM, "theta_dot": -OMEGA}})
    _, _, terminated, _, info = env.step(act(0.0))
    assert not terminated and info["tension"] > 0


def test_continued_full_deployment_goes_slack() -> None:
    """Deploying at the +1 limit from a libration keeps slowing the inertial pitch rate (L^2 (omega + theta_dot)
    is roughly conserved), until (omega + theta_dot)^2 < (c - 2) omega^2 and the tether goes slack."""
    env = gym.make(ENV_ID)
    for seed in range(3):
        _, _, info, terminated, _ = rollout(env, lambda k, o: 1.0, seed=seed)
        assert terminated and info["termination_reason"] == "tension"
        s = env.unwrapped.state  # type: ignore[attr-defined]
        assert (OMEGA + s.theta_dot) ** 2 < 0.5 * OMEGA**2 and s.length > 1000.0


def test_angle_limit_ends_the_episode(env: gym.Env[Any, Any]) -> None:
    phi0, phi_dot0 = 1.0, 0.01  # 0.047 rad from the limit, moving out at 0.01 rad/s
    env.reset(options={"initial_state": {**EQUILIBRIUM, "phi": phi0, "phi_dot": phi_dot0}})
    _, _, terminated, truncated, info = env.step(act(0.0))
    assert terminated and not truncated and info["termination_reason"] == "angle"
    assert abs(env.unwrapped.state.phi) > PARAMS.angle_limit  # type: ignore[attr-defined]
    assert info["time"] == pytest.approx(math.ceil((PARAMS.angle_limit - phi0) / phi_dot0), abs=1.0)
    env.reset(options={"initial_state": {**EQUILIBRIUM, "theta": -1.04, "theta_dot": -0.01}})
    _, _, terminated, _, info = env.step(act(0.0))
    assert terminated and info["termination_reason"] == "angle"


def test_horizon_truncates(short_params: TetherParams) -> None:
    env = gym.make(ENV_ID, params=short_params, max_episode_steps=short_params.max_episode_steps)
    _, k, info, terminated, truncated = rollout(env, lambda k, o: 0.0, seed=0)
    assert truncated and not terminated
    assert info["termination_reason"] == ""
    assert k == short_params.max_episode_steps == math.ceil(0.05 * short_params.orbit_period / 10.0)
    assert info["time"] == pytest.approx(k * short_params.control_interval)
    # the unwrapped env truncates by itself too (not only gymnasium's TimeLimit)
    raw = TetherLibrationEnv(params=short_params)
    _, k_raw, _, terminated, truncated = rollout(raw, lambda k, o: 0.0, seed=0)  # type: ignore[arg-type]
    assert truncated and not terminated and k_raw == k


def test_termination_on_the_last_step_is_terminated_not_truncated(short_params: TetherParams) -> None:
    env = TetherLibrationEnv(params=short_params)
    n = short_params.max_episode_steps
    crossing = (n - 0.5) * short_params.control_interval  # the middle of the last step
    env.reset(options={"initial_state": {**EQUILIBRIUM, "length": 600.0, "length_dot": -100.0 / crossing}})
    steps = 0
    while True:
        _, reward, terminated, truncated, info = env.step(act(0.0))
        steps += 1
        if terminated or truncated:
            break
    assert steps == n
    assert terminated and not truncated and info["termination_reason"] == "length"
    assert reward == -1.0  # the largest step cost, and no steps left to charge


# ---------------------------------------------------------------------------
# Reward: terminating never pays
# ---------------------------------------------------------------------------

TERMINATING_POLICIES: dict[str, Callable[[int, np.ndarray], float]] = {
    "brake to the lower stop": lambda k, o: -1.0,
    "deploy until slack": lambda k, o: 1.0,
    "brake after 3 orbits": lambda k, o: -1.0 if k > 1935 else 0.0,
    "brake near the end": lambda k, o: -1.0 if k > PARAMS.max_episode_steps - 40 else 0.0,
}


@pytest.mark.parametrize("name", sorted(TERMINATING_POLICIES))
def test_terminating_on_purpose_scores_worse_than_doing_nothing(name: str) -> None:
    env = TetherLibrationEnv()
    for seed in (0, 1, 2):
        zero_return, _, _, terminated, truncated = rollout(env, lambda k, o: 0.0, seed=seed)  # type: ignore[arg-type]
        assert truncated and not terminated  # zero action survives the paper scenario's librations
        quit_return, _, _info, terminated, _ = rollout(env, TERMINATING_POLICIES[name], seed=seed)  # type: ignore[arg-type]
        assert terminated
        assert quit_return < zero_return


def test_slackening_on_purpose_scores_worse_than_doing_nothing() -> None:
    env = TetherLibrationEnv()
    options = {"initial_state": {**EQUILIBRIUM, "theta_dot": -OMEGA}}
    zero_return, _, _, terminated, _ = rollout(env, lambda k, o: 0.0, options=options)  # type: ignore[arg-type]
    assert not terminated
    quit_return, k, info, terminated, _ = rollout(env, lambda k, o: 1.0, options=options)  # type: ignore[arg-type]
    assert terminated and k == 1 and info["termination_reason"] == "tension"
    assert quit_return < zero_return


def test_per_step_reward_is_bounded_and_zero_at_capture(env: gym.Env[Any, Any]) -> None:
    env.reset(options={"initial_state": EQUILIBRIUM})
    _, reward, _terminated, _truncated, info = env.step(act(0.0))
    assert reward == 0.0 and info["captured"]
    # the equilibrium is an equilibrium: nothing moved
    assert env.unwrapped.state._asdict() == EQUILIBRIUM  # type: ignore[attr-defined]
    env.reset(seed=0, options={"initial_state": {**EQUILIBRIUM, "phi": 0.5, "theta": 0.5, "length": 1400.0}})
    _, reward, *_ = env.step(act(0.0))
    assert -1.0 <= float(reward) < 0.0


def test_reward_falls_as_the_libration_grows() -> None:
    env = TetherLibrationEnv()
    rewards = []
    for amplitude in (0.0, 0.02, 0.05, 0.1, 0.2):
        env.reset(options={"initial_state": {**EQUILIBRIUM, "phi": amplitude}})
        rewards.append(float(env.step(act(0.0))[1]))
    assert all(a > b for a, b in itertools.pairwise(rewards))


# ---------------------------------------------------------------------------
# Info
# ---------------------------------------------------------------------------


def test_info_keys_and_physics_on_every_step(env: gym.Env[Any, Any]) -> None:
    _, info = env.reset(seed=4)
    assert set(info) >= INFO_KEYS
    rng = np.random.default_rng(0)
    raw = env.unwrapped
    prev_time = info["time"]
    assert prev_time == 0.0 and info["length_accel"] == 0.0
    s = raw.state  # type: ignore[attr-defined]
    assert info["tension"] == pytest.approx(
        s.length * (s.phi_dot**2 + (OMEGA + s.theta_dot) ** 2 * math.cos(s.phi) ** 2
                    + OMEGA**2 * (3 * math.cos(s.theta) ** 2 * math.cos(s.phi) ** 2 - 1)),
        rel=1e-12,
    )  # fmt: skip
    for _ in range(200):
        _, _reward, terminated, truncated, info = env.step(rng.uniform(-0.01, 0.1, 1).astype(np.float32))
        assert not terminated and not truncated
        assert set(info) >= INFO_KEYS
        s = raw.state  # type: ignore[attr-defined]
        assert info["time"] == pytest.approx(prev_time + PARAMS.control_interval)
        prev_time = info["time"]
        assert info["roll_energy"] == pytest.approx(s.phi_dot**2 + 4 * OMEGA**2 * s.phi**2, rel=1e-12)
        assert info["pitch_energy"] == pytest.approx(s.theta_dot**2 + 3 * OMEGA**2 * s.theta**2, rel=1e-12)
        assert info["roll_amplitude"] == pytest.approx(math.sqrt(info["roll_energy"]) / (2 * OMEGA), rel=1e-12)
        assert info["length_error"] == pytest.approx(s.length - PARAMS.nominal_length, abs=1e-9)
        captured = (
            info["roll_amplitude"] <= PARAMS.capture_roll_amplitude
            and info["pitch_amplitude"] <= PARAMS.capture_pitch_amplitude
            and abs(info["length_error"]) <= PARAMS.capture_length_error
        )
        assert info["captured"] == captured
        assert info["tension"] > 0 and info["termination_reason"] == ""
        assert isinstance(info["captured"], bool)


def test_tension_is_the_minimum_over_the_substeps() -> None:
    """info["tension"] is the lowest Eq. (3) value over the step: never above its start and end values."""
    from tether_env.physics.rigid import tension_per_mass

    env = TetherLibrationEnv()
    env.reset(options={"initial_state": {**EQUILIBRIUM, "theta": 0.1, "phi": 0.1, "theta_dot": -0.5 * OMEGA}})
    for _ in range(30):
        s0 = env.state
        _, _, _, _, info = env.step(act(0.8))
        s1 = env.state
        gain = 0.8 * PARAMS.deploy_accel_gain
        start = tension_per_mass(s0.theta, s0.theta_dot, s0.phi, s0.phi_dot, s0.length, gain * s0.length, OMEGA)
        end = tension_per_mass(s1.theta, s1.theta_dot, s1.phi, s1.phi_dot, s1.length, gain * s1.length, OMEGA)
        assert info["tension"] <= min(start, end) + 1e-15
        assert info["tension"] > min(start, end) - 0.05 * abs(end - start) - 1e-9  # ...and not far below them


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------


def test_rgb_array_render() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    assert env.metadata["render_fps"] > 0 and "rgb_array" in env.metadata["render_modes"]
    env.reset(seed=0)
    for _ in range(3):
        env.step(act(0.0))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 100 and frame.shape[1] > 100
    assert frame.std() > 0  # not a blank image


def test_render_without_mode_warns_and_returns_none() -> None:
    env = TetherLibrationEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        TetherLibrationEnv(render_mode="human")
    with pytest.raises(ValueError, match="params"):
        TetherLibrationEnv(params={"altitude": 1e6})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="reward"):
        TetherLibrationEnv(reward=1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown scenario"):
        TetherLibrationEnv(scenario="easy")
    with pytest.raises(ValueError, match="length stops"):
        TetherLibrationEnv(params=TetherParams(min_length=950.0))
