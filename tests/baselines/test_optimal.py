"""The minimum-time capture reference on a small case, judged by the env.

Small case: a 0.015-rad roll, no pitch, at rest at 1,000 m, 2-minute decision intervals,
captures up to half an orbit considered, episodes of 3 orbits (the yo-yo law captures this state in
1.75; one search is a few seconds here).
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace as replace_options

import numpy as np
import pytest

pytest.importorskip("casadi")

from baselines import YoYoPolicy, ZeroPolicy
from baselines.optimal import OptimalParams, replay, rollout, solve_min_time
from baselines.optimal.model import StateScale, env_action, import_casadi, interval_function
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS, linear_mode_state

PARAMS = TetherParams(horizon_orbits=3.0)
OPTIONS = OptimalParams(decision_steps=12, horizon_orbits=0.5, hold_orbits=0.05, jit=False)
STATE = linear_mode_state(0.015, 0.5, 0.0, 0.0, 1000.0, PARAMS.orbit_rate)
#: Replay against the solver's node states, in units of the observation scales (0.2 rad, the 0.2-rad
#: libration's rates, 100 m, 1 m/s): 1e-3 is 0.2 mrad, 10 cm, 1 mm/s.
REPLAY_TOLERANCE = 1e-3


@pytest.fixture(scope="module")
def solved():
    solution = solve_min_time(STATE, PARAMS, options=OPTIONS)
    return solution, replay(solution, STATE, PARAMS)


def test_interval_function_is_the_env_step():
    """With the env's 1-s substeps the CasADi interval equals the env's own RK4 to round-off."""
    scale = StateScale.of(PARAMS)
    interval = interval_function(PARAMS, 2)
    state = np.array([0.05, 1e-5, 0.15, -2e-4, 980.0, 0.3])
    env = TetherLibrationEnv(params=PARAMS)
    env.reset(options={"initial_state": dict(zip(STATE_FIELDS, state, strict=True))})
    z = scale.to_scaled(state)
    for action in (1.0, -0.05, 0.4, 0.0):
        z = np.asarray(interval(z, [max(action, 0.0), max(-action, 0.0)])[0]).ravel()
        for _ in range(2):
            env.step(np.array([action]))
        np.testing.assert_allclose(scale.to_scaled(np.asarray(env.state)), z, atol=1e-12)


def test_env_action_inverts_the_shares():
    assert env_action(0.7, 0.0, 1000.0, PARAMS) == pytest.approx(0.7)
    assert env_action(0.0, 0.3, 1000.0, PARAMS) == pytest.approx(-0.3)


def test_optimum_is_no_later_than_the_scripted_policies(solved):
    solution, run = solved
    assert solution.success and solution.status == "optimal"
    assert run.termination_reason == "" and run.min_tension > 0.0
    assert run.capture_step is not None and run.capture_step <= solution.capture_step
    for policy in (YoYoPolicy(PARAMS), ZeroPolicy(PARAMS)):
        theirs = rollout(STATE, PARAMS, policy=policy)
        if theirs.capture_step is not None:
            assert run.capture_step <= theirs.capture_step
    # The yo-yo law does capture this state, so the comparison above was made.
    assert rollout(STATE, PARAMS, policy=YoYoPolicy(PARAMS)).capture_step is not None


def test_replay_reproduces_the_solver_trajectory(solved):
    solution, run = solved
    k = solution.decision_steps
    scale = StateScale.of(PARAMS)
    nodes = run.states[: solution.capture_step + 1 : k]
    error = np.abs(scale.to_scaled(nodes) - scale.to_scaled(solution.node_states))
    assert error.max() <= REPLAY_TOLERANCE
    # After the capture step the env holds (action 0) and the capture bounds hold to the horizon.
    assert run.states.shape[0] == PARAMS.max_episode_steps + 1
    assert run.captured[solution.capture_step :].all()


def test_infeasible_start_gives_a_clear_status_quickly():
    """Reeling in at 5 m/s one metre above the lower stop: the brake cannot stop it in time."""
    started = time.perf_counter()
    solution = solve_min_time([0.0, 0.0, 0.0, 0.0, 501.0, -5.0], PARAMS, options=OPTIONS)
    assert not solution.success
    assert solution.status == "infeasible"
    assert solution.actions.size == 0
    assert time.perf_counter() - started < OPTIONS.max_total_time_s


def test_a_capture_node_too_early_for_the_limits_is_not_an_infeasible_start():
    """Reeling in at 1 m/s: nulling it at the deployment limit takes 8 minutes, so IPOPT finds the first
    (3-node) problem infeasible; the start is not, and the search goes on (this retraction spins the pitch
    up to about 0.4 rad: no capture within half an orbit)."""
    state = np.array(linear_mode_state(0.005, 0.5, 0.0, 0.0, 1000.0, PARAMS.orbit_rate))
    state[5] = -1.0
    solution = solve_min_time(state, PARAMS, options=OPTIONS)
    assert solution.status == "not_captured_in_horizon"
    assert len(solution.solves) >= 2


def test_a_captured_start_at_rest_is_captured_at_step_0():
    state = linear_mode_state(0.005, 0.5, 0.004, 1.0, 1001.0, PARAMS.orbit_rate)
    solution = solve_min_time(state, PARAMS, options=OPTIONS)
    assert solution.success and solution.capture_step == 0 and solution.actions.size == 0
    assert replay(solution, state, PARAMS).capture_step == 0


def test_time_limit_stops_a_solve():
    options = OptimalParams(
        decision_steps=12, horizon_orbits=0.5, hold_orbits=0.05, jit=False, max_solve_time_s=0.2, max_total_time_s=0.5
    )
    solution = solve_min_time(linear_mode_state(0.1, 0.0, 0.0, 0.0, 1000.0, PARAMS.orbit_rate), PARAMS, options=options)
    assert all(r["solve_time_s"] < 5.0 for r in solution.solves)
    assert len(solution.solves) <= 2
    assert solution.status in ("time_limit", "search_incomplete", "not_captured_in_horizon", "solver_failed")


@pytest.mark.parametrize(
    "kwargs",
    [{"decision_steps": 0}, {"terminal_margin": 1.0}, {"max_solve_time_s": -1.0}, {"jit": 1}, {"tension_share": 1.0}],
)
def test_bad_options_are_one_value_error(kwargs):
    with pytest.raises(ValueError, match="OptimalParams"):
        OptimalParams(**kwargs)


def test_bad_state_is_one_value_error():
    with pytest.raises(ValueError, match="initial_state"):
        solve_min_time([0.0, 1.0], PARAMS, options=OPTIONS)
    with pytest.raises(ValueError, match="initial_state"):
        solve_min_time({"theta": 0.0}, PARAMS, options=OPTIONS)


def test_missing_casadi_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(ImportError, match=r"tether-rl\[optimal\]"):
        import_casadi()


@pytest.mark.slow
def test_mpc_captures_in_the_env(solved):
    """The MPC policy re-solving every 10 minutes from the float32 observation captures no later than the
    yo-yo law, within two decision intervals of the open-loop optimum, and stops solving once captured."""
    from baselines.optimal import MPCPolicy

    _, run = solved
    policy = MPCPolicy(PARAMS, OPTIONS, replan_every_s=600.0)
    mpc = rollout(STATE, PARAMS, policy=policy)
    assert mpc.termination_reason == "" and mpc.capture_step is not None
    assert mpc.capture_step <= rollout(STATE, PARAMS, policy=YoYoPolicy(PARAMS)).capture_step
    assert mpc.capture_step <= run.capture_step + 2 * OPTIONS.decision_steps
    replans_to_capture = mpc.capture_step * PARAMS.control_interval / 600.0 + 1
    assert 1 <= len(policy.decision_times_s) <= replans_to_capture + 1


@pytest.fixture(scope="module")
def flyable():
    options = OptimalParams.flyable(decision_steps=12, horizon_orbits=0.5, hold_orbits=0.05, jit=False)
    return options, solve_min_time(STATE, PARAMS, options=options)


def test_the_flyable_reference_keeps_its_margins(solved, flyable):
    """Tension at least the share of the static tension 3 omega^2 L at every env substep of the replay (less
    the solver's 10-s RK4 against the env's 1-s one), and the end inside the terminal set."""
    import gymnasium as gym

    options, solution = flyable
    limit, limit_run = solved
    assert solution.success and solution.capture_step >= limit.capture_step
    env = gym.make("TetherLibration-v0", params=PARAMS)
    env.reset(options={"initial_state": dict(zip(STATE_FIELDS, STATE, strict=True))})
    lowest = np.inf
    for k in range(PARAMS.max_episode_steps):
        action = solution.actions[k] if k < solution.actions.size else 0.0
        _, _, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
        state = env.unwrapped.state
        lowest = min(lowest, info["tension"] / (3.0 * PARAMS.orbit_rate**2 * state.length))
        assert not terminated
        if k + 1 == solution.capture_step:
            roll = np.hypot(state.phi, state.phi_dot / (2.0 * PARAMS.orbit_rate))
            assert roll**2 <= (1.0 - options.terminal_margin + 0.05) * PARAMS.capture_roll_amplitude**2
    assert truncated
    assert lowest >= 0.9 * options.tension_share  # the limit goes down to the slack bound
    assert limit_run.min_tension / (3.0 * PARAMS.orbit_rate**2 * 1000.0) < 0.5 * options.tension_share


def test_float32_actions_of_the_flyable_reference_capture_and_stay_captured(flyable):
    """The flyable solution's actions sent as the env's float32 actions through gym.make capture and stay
    captured to the horizon (the limit's need not: it rides the slack bound and ends on the capture bound)."""
    import gymnasium as gym

    solution = flyable[1]
    env = gym.make("TetherLibration-v0", params=PARAMS)
    env.reset(options={"initial_state": dict(zip(STATE_FIELDS, STATE, strict=True))})
    captured = []
    for k in range(PARAMS.max_episode_steps):
        action = solution.actions[k] if k < solution.actions.size else 0.0
        _, _, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
        assert not terminated
        captured.append(bool(info["captured"]))
    assert truncated and all(captured[solution.capture_step :])


def test_compiled_interval_equals_the_symbolic_one(tmp_path, monkeypatch):
    """The C-compiled interval function (and its Jacobian) gives CasADi's symbolic values to round-off, and
    the compiler leaves nothing in the current directory."""
    from baselines.optimal.problem import compiled_interval

    ca = import_casadi()
    monkeypatch.chdir(tmp_path)
    options = OptimalParams(decision_steps=1, tension_share=0.1)
    compiled = compiled_interval(PARAMS, options)
    compiled.jacobian()
    assert list(tmp_path.iterdir()) == []
    symbolic = compiled_interval(PARAMS, OptimalParams(decision_steps=1, tension_share=0.1, jit=False))
    assert compiled is compiled_interval(PARAMS, options)  # built once per process
    z = StateScale.of(PARAMS).to_scaled([0.05, 1e-5, 0.15, -2e-4, 980.0, 0.3])
    for f in (lambda g: g, lambda g: g.jacobian()):
        args = [z, [0.3, 0.0]] + ([] if f(compiled) is compiled else [np.zeros(6), np.zeros(3)])
        for a, b in zip(f(compiled).call(args), f(symbolic).call(args), strict=True):
            np.testing.assert_allclose(np.asarray(ca.DM(a)), np.asarray(ca.DM(b)), rtol=1e-12, atol=1e-12)


def test_tension_share_lowers_the_tension_outputs_by_that_share_of_the_static_tension():
    """At rest at 1 km with no reel command the tension is the static 3 omega^2 L: the share takes it off."""
    from baselines.optimal.model import tension_unit

    z = StateScale.of(PARAMS).to_scaled([0.0, 0.0, 0.0, 0.0, 1000.0, 0.0])
    plain = np.asarray(interval_function(PARAMS, 1, 1)(z, [0.0, 0.0])[1]).ravel()
    shared = np.asarray(interval_function(PARAMS, 1, 1, tension_share=0.25)(z, [0.0, 0.0])[1]).ravel()
    static = 3.0 * PARAMS.orbit_rate**2 * 1000.0 / tension_unit(PARAMS)
    np.testing.assert_allclose(plain[:2], static, rtol=1e-12)
    np.testing.assert_allclose(shared[:2], 0.75 * static, rtol=1e-12)


@pytest.mark.slow
def test_the_compiled_solver_finds_the_same_capture():
    solution = solve_min_time(STATE, PARAMS, options=replace_options(OPTIONS, jit=True))
    reference = solve_min_time(STATE, PARAMS, options=OPTIONS)
    assert solution.status == "optimal" and solution.capture_step == reference.capture_step
