"""agents.app.optimal.run: the benchmark states, the cache (a rerun solves nothing), re-solves, Ctrl-C.

The solver is replaced by a stand-in that returns zero actions (the real solver is tested in
tests/baselines/test_optimal.py); the env still replays them and judges the capture.  A short horizon
keeps every episode cheap.
"""

from __future__ import annotations

import json
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("casadi")

import agents.app.optimal.pool as optimal_pool
import agents.app.optimal.run as optimal_run
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS

PARAMS = TetherParams(horizon_orbits=0.2)


def stand_in(calls: list[dict[str, Any]], interrupt_at: int | None = None, success: bool = False) -> Any:
    """A ``solve_min_time`` that records its calls and returns zero actions (or raises Ctrl-C at a call).

    ``success``: whether it claims a capture (the env's replay of zero actions never captures)."""

    def solve(state: Any, params: Any, warm_start_actions: Any = None, options: Any = None) -> Any:
        if interrupt_at is not None and len(calls) == interrupt_at:
            raise KeyboardInterrupt
        calls.append({"state": np.asarray(state).copy(), "warm_start_actions": warm_start_actions, "options": options})
        status = "optimal" if success else "time_limit"
        return SimpleNamespace(
            actions=np.zeros(5), success=success, capture_time_orbits=0.1 if success else None,
            to_dict=lambda: {"status": status, "success": success, "solve_time_s": 0.25, "solve_cpu_s": 0.2},
        )  # fmt: skip

    return solve


def test_benchmark_states_are_the_seeded_resets() -> None:
    states = optimal_run.benchmark_states(3, 77, PARAMS)
    env = TetherLibrationEnv(params=PARAMS)
    for i in range(3):
        env.reset(seed=77 + i)
        np.testing.assert_array_equal(states[i], np.asarray(env.state))


def test_results_layout_and_cache(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(optimal_pool, "solve_min_time", stand_in(calls))
    lines: list[str] = []
    first = optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=2, seed=5, params=PARAMS, policies=("zero",), progress=lines.append
    )
    assert len(calls) == 2
    # A line as each stage starts (the policies' episodes, the solves), and one as each state is done.
    assert lines[0].startswith("running zero on the 2 benchmark episode(s)")
    assert lines[1].startswith("solving 2 state(s) on 1 worker(s)")
    assert [line.split(":")[0] for line in lines[2:]] == ["1/2 done, episode 1", "2/2 done, episode 2"]
    assert "optimal" in lines[2]
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["partial"] is False and data["seed"] == 5 and data["policies"] == ["zero"]
    states = optimal_run.benchmark_states(2, 5, PARAMS)
    for i, e in enumerate(data["episodes"]):
        assert e["index"] == i
        assert e["initial_state"] == {name: float(states[i, j]) for j, name in enumerate(STATE_FIELDS)}
        np.testing.assert_array_equal(np.load(tmp_path / e["actions_file"]), np.zeros(5))
        # Zero control never captures a paper state: the env's replay says so, whatever the solver claimed.
        assert e["optimal_capture_time_orbits"] is None and e["success"] is False
        assert e["solve_time_s"] == 0.25 and e["solver_status"] == "time_limit"
        assert e["policy_capture_time_orbits"] == {"zero": None} and e["ratio_to_optimal"] == {"zero": None}
    assert data["summary"]["n_failed"] == 2 and data["summary"]["failed_episodes"] == [0, 1]
    assert "| optimal | 0 of 2 (2 failed) |" in (tmp_path / "optimal.md").read_text()
    assert (tmp_path / "optimal_ratios.png").stat().st_size > 0
    second = optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=2, seed=5, params=PARAMS, policies=("zero",))
    assert len(calls) == 2  # nothing solved again
    assert all(e["from_cache"] for e in second["episodes"])
    assert [e["initial_state"] for e in second["episodes"]] == [e["initial_state"] for e in first["episodes"]]


def test_a_policy_earlier_than_the_solution_starts_a_second_solve(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(optimal_pool, "solve_min_time", stand_in(calls))
    # The policy (zero control here) is said to capture: the stand-in's solution does not, so the solver
    # must be run again from the policy's own actions.
    monkeypatch.setattr(optimal_run, "policy_captures", lambda policies, n, *a: {k: [0.05] * n for k in policies})
    results = optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=1, seed=5, params=PARAMS, policies=("zero",))
    assert len(calls) == 2
    assert calls[0]["warm_start_actions"] is None
    np.testing.assert_array_equal(calls[1]["warm_start_actions"], np.zeros(PARAMS.max_episode_steps))
    e = results["episodes"][0]
    assert [a["warm_start"] for a in e["attempts"]] == ["yoyo", "zero"]
    assert e["solve_time_s"] == 0.5  # both attempts count
    assert results["summary"]["policies"]["zero"]["episodes_with_ratio"] == 0


def test_a_replay_the_env_rejects_is_solved_again_with_more_tension_margin(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(optimal_pool, "solve_min_time", stand_in(calls, success=True))
    results = optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=1, seed=5, params=PARAMS, policies=("yoyo",))
    base = optimal_run.OptimalParams().tension_margin
    margins = [c["options"].tension_margin for c in calls]
    assert margins == pytest.approx([base * f for f in optimal_run.MARGIN_FACTORS])
    e = results["episodes"][0]
    assert [a["tension_margin"] for a in e["attempts"]] == pytest.approx(margins)
    # The solver said "optimal" every time, but the env never saw a capture: a failure, counted.
    assert e["success"] is False and results["summary"]["n_failed"] == 1


def test_ctrl_c_keeps_the_finished_solutions(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(optimal_pool, "solve_min_time", stand_in(calls, interrupt_at=1))
    with pytest.raises(optimal_run.OptimalInterrupted) as info:
        optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=3, seed=5, params=PARAMS, policies=("zero",))
    assert info.value.done == 1
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["partial"] is True and len(data["episodes"]) == 1
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1
    monkeypatch.setattr(optimal_pool, "solve_min_time", stand_in(calls))
    optimal_run.run_optimal(
        tmp_path, workers=1, n_episodes=3, seed=5, params=PARAMS, policies=("zero",))
    assert len(calls) == 3  # the first episode came from the cache


def test_cache_key_depends_on_state_and_options() -> None:
    state = np.array([0.0, 0.0, 0.1, 0.0, 1000.0, 0.0])
    options = optimal_run.OptimalParams()
    key = optimal_run.cache_key(state, PARAMS, options, "yoyo")
    assert key == optimal_run.cache_key(state.copy(), PARAMS, options, "yoyo")
    assert key != optimal_run.cache_key(state + np.array([0, 0, 1e-12, 0, 0, 0]), PARAMS, options, "yoyo")
    assert key != optimal_run.cache_key(state, PARAMS, optimal_run.OptimalParams(decision_steps=3), "yoyo")
    assert key != optimal_run.cache_key(state, TetherParams(), options, "yoyo")
    assert key != optimal_run.cache_key(state, PARAMS, options, "ppo")
