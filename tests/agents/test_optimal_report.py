"""agents.app.optimal.reference: ratios to the optimum, failures counted, and the benchmark's comparison."""

from __future__ import annotations

import math
from typing import Any

import pytest

from agents.app.optimal.reference import check_reference, compare_with_optimal, optimal_note, summarize
from agents.errors import UserError
from agents.evaluation import EpisodeRecord


def episode(index: int, optimum: float | None, yoyo: float | None) -> dict[str, Any]:
    ratio = None if optimum is None else (math.inf if yoyo is None else yoyo / optimum)
    return {
        "index": index, "success": optimum is not None, "optimal_capture_time_orbits": optimum,
        "solver_status": "optimal" if optimum is not None else "time_limit", "solve_time_s": 10.0 * (index + 1),
        "solve_cpu_s": 5.0, "predicted_capture_time_orbits": optimum, "replay_min_tension": 1e-6 * (index + 1),
        "initial_state": {"theta": float(index)}, "policy_capture_time_orbits": {"yoyo": yoyo},
        "ratio_to_optimal": {"yoyo": ratio},
        "policy_beats_optimum": ["yoyo"] if optimum and yoyo and yoyo < optimum else [],
    }  # fmt: skip


EPISODES = [episode(0, 1.0, 6.0), episode(1, 2.0, 5.0), episode(2, None, 7.0), episode(3, 1.0, None)]


def test_summary_counts_failures_and_never_drops_an_episode() -> None:
    s = summarize(EPISODES, ["yoyo"])
    assert s["n_episodes"] == 4 and s["n_solved"] == 3 and s["failed_episodes"] == [2]
    assert s["statuses"] == {"optimal": 3, "time_limit": 1}
    y = s["policies"]["yoyo"]
    # Ratios 6, 2.5 and inf (the policy failure is the slowest); the unsolved episode has none.
    assert y["episodes_with_ratio"] == 3 and y["ratio_median"] == 6.0 and y["ratio_min"] == 2.5
    assert y["policy_failures"] == 1 and y["beats_optimum"] == 0
    assert s["solve_time_s_median"] == 20.0  # lower median of 10, 20, 30, 40: the unsolved one counts too
    assert s["replay_later_than_predicted"] == 0 and s["replay_min_tension"] == 1e-6


def record(index: int, capture: float | None) -> EpisodeRecord:
    return EpisodeRecord(
        index=index, initial_state={"theta": float(index)}, initial_roll_amplitude=0.1, initial_pitch_amplitude=0.0,
        success=capture is not None, capture_time_orbits=capture, termination_reason="", steps=1, min_tension=1.0,
        final_roll_amplitude=0.0, final_pitch_amplitude=0.0, final_length_error=0.0, tether_travel_m=0.0,
    )  # fmt: skip


def test_benchmark_comparison_uses_only_episodes_both_have() -> None:
    reference = {"episodes": EPISODES[:3]}  # episode 2 unsolved, episode 3 not in the optimal run
    records = [record(0, 3.0), record(1, 8.0), record(2, 1.0), record(3, 1.0), record(4, 1.0)]
    out = compare_with_optimal({"ppo": records}, reference)
    assert out["reference_episodes"] == 3 and out["reference_unsolved"] == 1
    assert out["policies"]["ppo"] == {
        "ratio_median": 3.0,
        "episodes": 2,
        "benchmark_episodes": 5,
        "starts_captured": 0,
        "failures": 0,
    }
    note = optimal_note(out)
    assert "2 of 5 benchmark episodes" in note and "3 episodes without an optimum" in note


def test_benchmark_comparison_refuses_other_states() -> None:
    moved = record(0, 3.0)
    moved.initial_state = {"theta": 0.5}
    with pytest.raises(ValueError, match="episode 0"):
        compare_with_optimal({"ppo": [moved]}, {"episodes": EPISODES[:1]})


def test_reference_must_match_seed_scenario_and_env() -> None:
    reference = {"seed": 7, "scenario": "paper", "params": {"orbit_rate": 1.0, "max_length": 1500.0}}
    check_reference(reference, 7, "paper", {"orbit_rate": 1.0, "max_length": 1500.0})
    with pytest.raises(UserError, match="seed 7"):
        check_reference(reference, 8, "paper", {"orbit_rate": 1.0, "max_length": 1500.0})
    with pytest.raises(UserError, match=r"max_length=1500.0 \(this env: 1400.0\)"):
        check_reference(reference, 7, "paper", {"orbit_rate": 1.0, "max_length": 1400.0})
