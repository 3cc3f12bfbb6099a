"""agents.optimal_run: the benchmark states, the cache (a rerun solves nothing) and the results layout.

The solver is replaced by a stand-in that returns the yo-yo law's actions (the real solver is tested in
tests/baselines/test_optimal.py); the env still replays them and judges the capture.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("casadi")

import agents.optimal_run as optimal_run
from baselines import YoYoPolicy
from baselines.optimal import rollout
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.dynamics import STATE_FIELDS

PARAMS = TetherParams()


@pytest.fixture
def fake_solver(monkeypatch):
    calls = []

    def solve(state, params, warm_start_actions=None, options=None):
        calls.append(np.asarray(state).copy())
        run = rollout(state, params, policy=YoYoPolicy(params))
        return SimpleNamespace(
            actions=run.actions, success=run.capture_step is not None, status="optimal", solves=[],
            capture_time_orbits=run.capture_time_orbits, solve_time_s=0.01,
            to_dict=lambda: {"status": "optimal", "success": True, "solve_time_s": 0.01},
        )  # fmt: skip

    monkeypatch.setattr(optimal_run, "solve_min_time", solve)
    return calls


def test_benchmark_states_are_the_seeded_resets():
    states = optimal_run.benchmark_states(3, 77, PARAMS)
    env = TetherLibrationEnv(params=PARAMS)
    for i in range(3):
        env.reset(seed=77 + i)
        np.testing.assert_array_equal(states[i], np.asarray(env.state))


def test_results_layout_and_cache(tmp_path, fake_solver):
    first = optimal_run.run_optimal(tmp_path, n_episodes=2, seed=5, params=PARAMS, policies=("yoyo", "zero"))
    assert len(fake_solver) == 2
    data = json.loads((tmp_path / "results.json").read_text())
    assert [e["index"] for e in data["episodes"]] == [0, 1]
    for e in data["episodes"]:
        assert set(e["initial_state"]) == set(STATE_FIELDS)
        actions = np.load(tmp_path / e["actions_file"])
        assert actions.ndim == 1 and actions.size > 0
        for key in ("optimal_capture_time_orbits", "solve_time_s", "solver_status", "policy_capture_time_orbits"):
            assert key in e
        assert set(e["policy_capture_time_orbits"]) == {"yoyo", "zero"}
        # The stand-in is the yo-yo law itself: the env measures the same capture time for both.
        if e["optimal_capture_time_orbits"] is not None:
            assert e["policy_capture_time_orbits"]["yoyo"] == pytest.approx(e["optimal_capture_time_orbits"])
    assert sum(e["optimal_capture_time_orbits"] is not None for e in data["episodes"]) >= 1
    table = (tmp_path / "optimal.md").read_text()
    assert table.count("\n| yoyo | ") == 1 and table.count("\n| optimal | ") == 1
    assert (tmp_path / "optimal_ratios.png").stat().st_size > 0
    second = optimal_run.run_optimal(tmp_path, n_episodes=2, seed=5, params=PARAMS, policies=("yoyo", "zero"))
    assert len(fake_solver) == 2  # nothing solved again
    assert [e["optimal_capture_time_orbits"] for e in second["episodes"]] == [
        e["optimal_capture_time_orbits"] for e in first["episodes"]
    ]
    assert all(a["from_cache"] for e in second["episodes"] for a in e["attempts"])


def test_unsolved_episode_is_counted_not_dropped(tmp_path, monkeypatch):
    def fail(state, params, warm_start_actions=None, options=None):
        return SimpleNamespace(
            actions=np.zeros(0), success=False, status="time_limit", solves=[], capture_time_orbits=None,
            solve_time_s=0.01, to_dict=lambda: {"status": "time_limit", "success": False, "solve_time_s": 0.01},
        )  # fmt: skip

    monkeypatch.setattr(optimal_run, "solve_min_time", fail)
    results = optimal_run.run_optimal(tmp_path, n_episodes=2, seed=5, params=PARAMS, policies=("yoyo",))
    assert results["summary"]["n_failed"] == 2 and len(results["episodes"]) == 2
    assert all(e["ratio_to_optimal"]["yoyo"] is None for e in results["episodes"])


def test_cache_key_depends_on_state_and_options():
    state = np.array([0.0, 0.0, 0.1, 0.0, 1000.0, 0.0])
    options = optimal_run.OptimalParams()
    key = optimal_run.cache_key(state, PARAMS, options, "yoyo")
    assert key == optimal_run.cache_key(state.copy(), PARAMS, options, "yoyo")
    assert key != optimal_run.cache_key(state + np.array([0, 0, 1e-12, 0, 0, 0]), PARAMS, options, "yoyo")
    assert key != optimal_run.cache_key(state, PARAMS, optimal_run.OptimalParams(decision_steps=3), "yoyo")
    assert key != optimal_run.cache_key(state, PARAMS, options, "ppo")
