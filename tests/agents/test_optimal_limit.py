"""The shipped limit capture times: the record made from a run, its digest check, and the benchmark's
default "x optimal" column."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest

import agents.app.optimal.limit as limit
from agents.app.optimal.reference import compare_with_optimal, optimal_note
from agents.evaluation import evaluate_policy
from baselines import YoYoPolicy
from tether_env import TetherParams

PARAMS = TetherParams(horizon_orbits=8.0)


def fake_run(records: list[Any], factor: float) -> dict[str, Any]:
    """A finished optimal run whose optimum is the law's capture time over ``factor``."""
    return {
        "partial": False, "seed": 10_000, "scenario": "paper", "params": asdict(PARAMS), "options": {},
        "command": "tether-rl optimal", "git_commit": "0" * 40, "package_version": "0",
        "summary": {"n_episodes": len(records), "n_solved": len(records), "statuses": {"optimal": len(records)},
                    "optimal_capture_time_orbits_median": 1.0},
        "episodes": [
            {"index": r.index, "initial_state": r.initial_state, "success": True,
             "optimal_capture_time_orbits": r.capture_time_orbits / factor}
            for r in records
        ],
    }  # fmt: skip


@pytest.fixture(scope="module")
def law_records() -> list[Any]:
    result = evaluate_policy(YoYoPolicy(PARAMS), n_episodes=3, seed=10_000, params=PARAMS)
    assert all(e.success for e in result.episodes)
    return list(result.episodes)


def test_the_shipped_record_checks_states_by_digest(law_records: list[Any]) -> None:
    record = limit.capture_times(fake_run(law_records, 4.0))
    assert "initial_state" not in record["episodes"][0]
    out = compare_with_optimal({"yoyo": law_records}, record)
    assert out["policies"]["yoyo"]["ratio_median"] == pytest.approx(4.0)
    moved = json.loads(json.dumps(record))
    moved["episodes"][1]["initial_state_digest"] = "0" * 16
    with pytest.raises(ValueError, match="another state"):
        compare_with_optimal({"yoyo": law_records}, moved)


def test_a_start_already_captured_has_no_ratio_and_the_note_says_so(law_records: list[Any]) -> None:
    run = fake_run(law_records, 4.0)
    run["episodes"][1]["optimal_capture_time_orbits"] = 0.0  # a start inside the capture bounds
    out = compare_with_optimal({"yoyo": law_records}, limit.capture_times(run))
    yoyo = out["policies"]["yoyo"]
    assert yoyo["ratio_median"] == pytest.approx(4.0) and yoyo["episodes"] == 2 and yoyo["starts_captured"] == 1
    note = optimal_note(out)
    assert "1 episodes that start captured" in note and "without an optimum" not in note


def test_a_partial_run_is_shipped_only_when_asked_and_then_says_so(law_records: list[Any]) -> None:
    run = fake_run(law_records, 2.0)
    assert limit.capture_times(run)["partial"] is False
    run["partial"] = True
    run["episodes"] = [run["episodes"][2], run["episodes"][0]]  # an unfinished run solves out of order
    with pytest.raises(ValueError, match="partial"):
        limit.capture_times(run)
    record = limit.capture_times(run, partial=True)
    assert record["partial"] is True and [e["index"] for e in record["episodes"]] == [0, 2]
    out = compare_with_optimal({"yoyo": law_records}, record)
    assert out["policies"]["yoyo"]["episodes"] == 2 and out["policies"]["yoyo"]["benchmark_episodes"] == 3
    assert "it is unfinished" in optimal_note(out) and "1 episodes without an optimum" in optimal_note(out)
    run["episodes"].append(run["episodes"][0])
    with pytest.raises(ValueError, match="each once"):
        limit.capture_times(run, partial=True)


def test_the_shipped_record_applies_only_to_its_own_benchmark(
    law_records: list[Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    record = limit.capture_times(fake_run(law_records, 2.0))
    monkeypatch.setattr(limit, "shipped_limit", lambda: record)
    assert limit.shipped_limit_for(10_000, "paper", asdict(PARAMS)) is record
    assert limit.shipped_limit_for(10_001, "paper", asdict(PARAMS)) is None
    assert limit.shipped_limit_for(10_000, "hard", asdict(PARAMS)) is None
    assert limit.shipped_limit_for(10_000, "paper", asdict(TetherParams())) is None


def test_benchmark_prints_x_optimal_by_default(
    cli: Any, tmp_path: Path, law_records: list[Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    record = limit.capture_times(fake_run(law_records, 2.0))
    monkeypatch.setattr(limit, "shipped_limit", lambda: record)
    args = ["benchmark", "--policies", "yoyo", "--episodes", "3", "--env", "horizon_orbits=8", "--no-progress"]
    result = cli(*args, "--out", tmp_path / "a")
    assert result.code == 0, result.err
    assert "| x optimal |" in result.out and "| 2.00x |" in result.out
    assert "minimum-time capture under the env's limits" in result.out
    plain = cli(*args, "--no-optimal", "--out", tmp_path / "b")
    assert plain.code == 0 and "x optimal" not in plain.out


def test_the_package_file_if_present_covers_the_default_benchmark() -> None:
    record = limit.shipped_limit()
    if record is None:
        pytest.skip("no limit shipped in this tree")
    assert record["seed"] == 10_000 and record["scenario"] == "paper"
    indices = [e["index"] for e in record["episodes"]]
    assert indices == sorted(set(indices)) and set(indices) <= set(range(1000))
    assert record["partial"] or indices == list(range(1000))
    # 0 only for a start inside the capture bounds that zero control keeps there (the solver's own check).
    assert all(e["optimal_capture_time_orbits"] >= 0 for e in record["episodes"] if e["success"])
    assert limit.shipped_limit_for(10_000, "paper", asdict(TetherParams())) == record
