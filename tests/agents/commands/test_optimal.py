"""`tether-rl optimal` and `tether-rl benchmark --optimal`: bad input before any solve, a real (tiny) solve,
the cache, Ctrl-C, progress lines, and the "x optimal" column."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("casadi")

import agents.app.optimal.pool as optimal_pool

SHORT = ["--env", "horizon_orbits=0.3"]
#: A tiny search: 2-minute decisions, captures up to 0.05 orbit considered (the default in a 0.3-orbit
#: episode; a paper state needs about one orbit: the search ends "not_captured_in_horizon" after a small solve).
TINY = ["--decision-steps", "12", "--no-progress", "--workers", "1", "--no-jit"]


@pytest.fixture
def no_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the solver ran before the input was checked")

    monkeypatch.setattr(optimal_pool, "solve_min_time", refuse)


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--policies", "yoyo,foo"], ["unknown policy 'foo'"]),
        (["--episodes", "0"], ["--episodes", "must be a positive integer"]),
        (["--max-capture-orbits", "0.2"], ["--max-capture-orbits 0.2: a capture and its 0.25-orbit hold", "(0.3"]),
        (["--decision-steps", "nan"], ["--decision-steps", "must be finite"]),
    ],
)
def test_bad_input_is_one_line(cli: Any, one_line_error: Any, tmp_path: Path, no_solver: None, extra: list[str],
                               fragments: list[str]) -> None:  # fmt: skip
    result = cli("optimal", *SHORT, "--out", tmp_path / "o", *extra)
    one_line_error(result, *fragments)
    assert not (tmp_path / "o").exists()


def test_unwritable_out_is_one_line(cli: Any, one_line_error: Any, tmp_path: Path, no_solver: None) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    one_line_error(cli("optimal", "--out", blocker / "o"), "--out", "is a file, not a directory")


def test_missing_casadi_names_the_extra(cli: Any, one_line_error: Any, tmp_path: Path, no_solver: None,
                                       monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    monkeypatch.setitem(sys.modules, "casadi", None)
    one_line_error(cli("optimal", "--out", tmp_path / "o"), "tether-rl[optimal]")


def test_a_tiny_real_run_counts_its_failure(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "o"
    result = cli("optimal", "--episodes", "1", "--policies", "zero", *SHORT, *TINY, "--out", out)
    assert result.code == 0, result.err
    data = json.loads((out / "results.json").read_text())
    (e,) = data["episodes"]
    assert e["solver_status"] == "not_captured_in_horizon" and e["optimal_capture_time_orbits"] is None
    assert data["summary"]["n_failed"] == 1 and data["options"]["decision_steps"] == 12
    assert "| optimal | 0 of 1 (1 failed) |" in result.out
    assert data["command"].startswith("tether-rl optimal --episodes 1")


def fake_solver(calls: list[int], interrupt_at: int | None = None) -> Any:
    """No capture found (status time_limit, zero actions); Ctrl-C at call ``interrupt_at``."""

    def solve(state: Any, params: Any, warm_start_actions: Any = None, options: Any = None) -> Any:
        if interrupt_at is not None and len(calls) == interrupt_at:
            raise KeyboardInterrupt
        calls.append(1)
        return SimpleNamespace(
            actions=np.zeros(3), success=False, capture_time_orbits=None,
            to_dict=lambda: {"status": "time_limit", "success": False, "solve_time_s": 1.0, "solve_cpu_s": 1.0},
        )  # fmt: skip

    return solve


def test_ctrl_c_keeps_finished_solutions_and_exits_130(cli: Any, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    calls: list[int] = []
    monkeypatch.setattr(optimal_pool, "solve_min_time", fake_solver(calls, interrupt_at=1))
    out = tmp_path / "o"
    args = ["optimal", "--episodes", "2", "--policies", "zero", *SHORT, "--workers", "1", "--out", out]
    result = cli(*args)
    assert result.code == 130 and "Traceback" not in result.err
    assert "1 of 2 episodes" in result.err and "1/2 done, episode 1: optimal - orbits (time_limit, 1 s)" in result.err
    assert json.loads((out / "results.json").read_text())["partial"] is True
    monkeypatch.setattr(optimal_pool, "solve_min_time", fake_solver(calls))
    result = cli(*args)
    assert result.code == 0 and len(calls) == 2  # episode 1 from the cache, episode 2 solved
    assert "1/2 done, episode 1: optimal - orbits (time_limit, cached)" in result.err


def test_benchmark_shows_x_optimal(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    """A hand-written optimal run of two episodes against a three-episode benchmark."""
    bench_env = ["--env", "horizon_orbits=8"]
    first = tmp_path / "plain"
    assert cli("benchmark", "--policies", "yoyo", "--episodes", "3", *bench_env, "--out", first,
               "--no-progress").code == 0  # fmt: skip
    bench = json.loads((first / "results.json").read_text())
    records = bench["policies"]["yoyo"]["episodes"]
    yoyo = [r["capture_time_orbits"] for r in records]
    assert yoyo[0] is not None and yoyo[1] is not None
    reference = {
        "seed": bench["benchmark"]["seed"], "scenario": "paper", "params": bench["benchmark"]["env_params"],
        "episodes": [
            {"index": 0, "success": True, "optimal_capture_time_orbits": yoyo[0] / 4,
             "initial_state": records[0]["initial_state"]},
            {"index": 1, "success": True, "optimal_capture_time_orbits": yoyo[1] / 2,
             "initial_state": records[1]["initial_state"]},
        ],
    }  # fmt: skip
    ref_dir = tmp_path / "opt"
    ref_dir.mkdir()
    (ref_dir / "results.json").write_text(json.dumps(reference))
    out = tmp_path / "b"
    result = cli("benchmark", "--policies", "yoyo", "--episodes", "3", *bench_env, "--optimal", ref_dir,
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "| median vs yo-yo | x optimal |" in result.out and "| 1.00x | 2.00x |" in result.out
    assert (
        "on the 2 of 3 benchmark episodes" in result.out
        and "not in this column: 1 episodes without an optimum" in result.out
    )
    vs = json.loads((out / "results.json").read_text())["comparison_vs_optimal"]
    assert vs["policies"]["yoyo"]["ratio_median"] == pytest.approx(2.0) and vs["policies"]["yoyo"]["episodes"] == 2
    assert "x optimal" in (out / "summary.md").read_text()
    # Measured angles and the optimum together: the same episodes, every policy through the estimator.
    measured = tmp_path / "m"
    result = cli("benchmark", "--policies", "yoyo", "--episodes", "3", *bench_env, "--optimal", ref_dir,
                 "--observation", "measured", "--angle-noise", "1e-4", "--out", measured, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert "| median vs yo-yo | x optimal |" in result.out
    data = json.loads((measured / "results.json").read_text())
    assert data["benchmark"]["sensing"]["estimator"] == "kalman" and data["comparison_vs_optimal"]["policies"]["yoyo"]
    assert "Observation: kalman, angle noise 0.0001 rad" in (measured / "summary.md").read_text()
    wrong = cli("benchmark", "--policies", "yoyo", "--episodes", "3", "--seed", "3", *bench_env, "--optimal",
                ref_dir, "--out", tmp_path / "c", "--no-progress")  # fmt: skip
    one_line_error(wrong, "--optimal: that run solved seed 10000")
    one_line_error(cli("benchmark", "--optimal", tmp_path, "--out", tmp_path / "d"), "no results.json")


@pytest.mark.slow
def test_ray_workers_give_the_results_of_one_process(cli: Any, tmp_path: Path) -> None:
    """Two Ray workers and the command's own process solve the same states to the same numbers."""
    args = ["optimal", "--episodes", "2", "--policies", "zero", *SHORT, "--decision-steps", "12", "--no-progress",
            "--no-jit"]  # fmt: skip
    one = cli(*args, "--workers", "1", "--out", tmp_path / "one")
    two = cli(*args, "--workers", "2", "--out", tmp_path / "two")
    assert one.code == 0 and two.code == 0, two.err
    fields = ("index", "initial_state", "optimal_capture_time_orbits", "solver_status", "attempts")
    a, b = (json.loads((tmp_path / d / "results.json").read_text())["episodes"] for d in ("one", "two"))
    strip = [{k: e[k] for k in fields} for e in a], [{k: e[k] for k in fields} for e in b]
    for x, y in zip(*strip, strict=True):
        for attempt in (*x["attempts"], *y["attempts"]):
            attempt.pop("solve_time_s"), attempt.pop("from_cache")
    assert strip[0] == strip[1]
