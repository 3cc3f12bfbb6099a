"""`tether-rl benchmark`: every policy on the same initial conditions, partial results on Ctrl-C."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from agents.app.benchmark import run as benchmark_module
from agents.evaluation import PartialEvaluation
from agents.learning import policies

H = "horizon_orbits=0.5"  # the smoke model's horizon


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


def test_benchmark_with_a_smoke_model(cli: Any, smoke_model: Path, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", f"yoyo,zero,{smoke_model}", "--episodes", "3", "--env", H,
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 0, result.err
    assert {p.name for p in out.iterdir()} == {
        "results.json", "summary.md", "capture_times.png", "success_vs_amplitude.png", "example_trajectory.png"
    }  # fmt: skip
    data = _read(out / "results.json")
    label = "smoke/model"
    assert list(data["policies"]) == ["yoyo", "zero", label]
    assert data["benchmark"]["episodes"] == 3 and data["benchmark"]["partial"] is False
    assert data["benchmark"]["command"].startswith("tether-rl benchmark --policies")
    keys = {"success_rate", "capture_time_orbits", "tension_violations", "min_tension", "final_roll_amplitude",
            "final_pitch_amplitude", "final_length_error", "tether_travel_m", "episodes"}  # fmt: skip
    initial = None
    for entry in data["policies"].values():
        assert keys <= set(entry)
        assert set(entry["capture_time_orbits"]) == {"median", "p90", "mean"}
        states = [e["initial_state"] for e in entry["episodes"]]
        assert len(states) == 3
        initial = initial or states
        assert states == initial  # every policy gets the same initial conditions
    assert data["policies"][label]["model"]["timesteps"] == 4096
    assert set(data["comparison_vs_yoyo"]) == {"yoyo", "zero", label}
    summary = (out / "summary.md").read_text()
    assert "| policy | success |" in summary and "median vs yo-yo" in summary
    assert f"**{label}** against the yo-yo law" in summary
    assert "Traceback" not in result.err
    for png in out.glob("*.png"):
        assert png.stat().st_size > 10_000


def test_benchmark_default_needs_the_shipped_model(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                   one_line_error: Any) -> None:  # fmt: skip
    monkeypatch.setattr(policies, "MODELS_DIR", tmp_path / "missing")
    result = cli("benchmark", "--episodes", "2", "--out", tmp_path / "b", "--no-progress")
    one_line_error(result, "shipped ppo model is missing", "tether-rl train", "--policies yoyo,zero")
    assert not (tmp_path / "b").exists()  # nothing ran


def test_benchmark_ctrl_c_writes_partial_results(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = benchmark_module.evaluate_policy

    def interrupted_second(policy: Any, **kwargs: Any) -> Any:
        if kwargs["policy_name"] == "zero":
            done = real(policy, **{**kwargs, "n_episodes": 1})
            raise PartialEvaluation(done)
        return real(policy, **kwargs)

    monkeypatch.setattr(benchmark_module, "evaluate_policy", interrupted_second)
    out = tmp_path / "b"
    result = cli("benchmark", "--policies", "yoyo,zero", "--episodes", "2", "--env", "horizon_orbits=0.2",
                 "--out", out, "--no-progress")  # fmt: skip
    assert result.code == 130
    assert "Traceback" not in result.err and "partial results" in result.err
    data = _read(out / "results.json")
    assert data["benchmark"]["partial"] is True
    assert data["policies"]["yoyo"]["n_episodes"] == 2 and data["policies"]["zero"]["n_episodes"] == 1
    assert "Partial results" in (out / "summary.md").read_text()


# -- the cost per decision ---------------------------------------------------------------------

TINY = ("--episodes", "2", "--env", "horizon_orbits=0.1", "--no-progress")


def _check_cost(cost: dict[str, Any], decisions: int, warmup: int) -> None:
    values = [cost["median_us"], cost["p95_us"], cost["max_us"]]
    assert all(math.isfinite(v) and v > 0 for v in values) and values == sorted(values)
    assert cost["decisions"] == decisions and cost["warmup_decisions"] == warmup
    assert cost["batch"] == 1 and cost["clock"] == "time.perf_counter" and cost["includes"]


def test_decision_cost_column_in_results_summary_and_output(cli: Any, smoke_model: Path, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", f"yoyo,zero,{smoke_model}", "--out", out, *TINY)
    assert result.code == 0, result.err
    data = _read(out / "results.json")
    for label, entry in data["policies"].items():
        # every decision of episode 0, after the warm-up
        _check_cost(entry["decision_cost"], decisions=entry["episodes"][0]["steps"], warmup=100)
        assert entry["decision_cost"]["episodes"] == 1, label
    assert any("network" in part for part in data["policies"]["smoke/model"]["decision_cost"]["includes"])
    assert data["benchmark"]["decision_cost_machine"]["cpu_count"] >= 1
    summary = (out / "summary.md").read_text()
    for text in (summary, result.out):
        header = next(line for line in text.splitlines() if line.startswith("| policy |"))
        assert header.endswith("| decision (us) |")
        assert "decision (us): the median wall-clock time of one decision" in text
        assert "one env, batch of 1, on this machine" in text
    row = next(line for line in summary.splitlines() if line.startswith("| zero |"))
    assert row.split("|")[-2].strip() != "-"


def test_decision_cost_episodes_zero_times_nothing(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", "yoyo,zero", "--decision-cost-episodes", "0", "--out", out, *TINY)
    assert result.code == 0, result.err
    data = _read(out / "results.json")
    assert all("decision_cost" not in entry for entry in data["policies"].values())
    assert "decision_cost_machine" not in data["benchmark"] and "mpc_decision_cost" not in data
    assert "decision (us)" not in (out / "summary.md").read_text() and "decision (us)" not in result.out


def test_decision_cost_over_two_episodes(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", "zero", "--decision-cost-episodes", "2", "--out", out, *TINY)
    assert result.code == 0, result.err
    entry = _read(out / "results.json")["policies"]["zero"]
    _check_cost(entry["decision_cost"], decisions=sum(e["steps"] for e in entry["episodes"]), warmup=100)
    assert "every decision of episodes 0-1" in (out / "summary.md").read_text()


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("--decision-cost-episodes", "3"), ("--decision-cost-episodes 3: at most --episodes (2)",)),
        (("--decision-cost-episodes", "-1"), ("--decision-cost-episodes", "non-negative integer")),
        (("--mpc-decisions", "101"), ("--mpc-decisions", "at most 100")),
        (("--mpc-decisions", "1", "--env", "tether_model=elastic"), ("the MPC's model is the rigid tether",)),
    ],
)
def test_decision_cost_bad_input_is_one_line(
    cli: Any, tmp_path: Path, one_line_error: Any, args: tuple[str, ...], fragments: tuple[str, ...]
) -> None:
    out = tmp_path / "b"
    one_line_error(cli("benchmark", "--policies", "zero", "--episodes", "2", *args, "--out", out), *fragments)
    assert not out.exists()


def test_mpc_decisions_without_casadi_is_one_line(
    cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, one_line_error: Any
) -> None:
    from baselines.optimal import model

    def missing() -> Any:
        raise ImportError(model.CASADI_MISSING)

    monkeypatch.setattr(model, "import_casadi", missing)
    out = tmp_path / "b"
    one_line_error(cli("benchmark", "--policies", "zero", "--mpc-decisions", "2", "--out", out, *TINY),
                   "needs CasADi", "tether-rl[optimal]")  # fmt: skip
    assert not out.exists()


def test_mpc_decisions_time_a_stand_in_mpc(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The MPC path with a stand-in for MPCPolicy (the real one's search takes minutes): its decisions are
    timed on episode 0 after one untimed, with a solve at every decision."""
    import baselines.optimal
    from agents.app.commands import optimal as optimal_command
    from baselines.policy import SB3Policy

    made: list[Any] = []

    class StandIn(SB3Policy):
        def __init__(self, params: Any, options: Any, replan_every_s: float) -> None:
            self.replan_every_s = replan_every_s
            self.solutions: list[Any] = []
            made.append(self)

        def act(self, observation: Any, state: Any, episode_start: Any, deterministic: bool) -> Any:
            self.solutions.append(SimpleNamespace(status="optimal"))
            return np.zeros(observation.shape[0]), state

    monkeypatch.setattr(baselines.optimal, "MPCPolicy", StandIn)
    monkeypatch.setattr(optimal_command, "require_casadi", lambda: None)
    out = tmp_path / "bench"
    result = cli("benchmark", "--policies", "zero", "--mpc-decisions", "3", "--out", out, *TINY)
    assert result.code == 0, result.err
    mpc = _read(out / "results.json")["mpc_decision_cost"]
    _check_cost(mpc, decisions=3, warmup=1)
    assert mpc["solves"] == 3 and mpc["solve_statuses"] == ["optimal"] * 3 and len(mpc["decision_times_s"]) == 3
    assert made[0].replan_every_s == 10.0 and len(made[0].solutions) == 4  # a solve at every decision
    for text in ((out / "summary.md").read_text(), result.out):
        assert "mpc (timed only, not benchmarked" in text and "over 3 decisions of episode 0" in text


def test_ctrl_c_while_timing_keeps_the_costs_finished(
    cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = benchmark_module.policy_costs

    def interrupted_after_the_first(loaded: dict[str, Any], **kwargs: Any) -> None:
        first = dict(list(loaded.items())[:1])
        real(first, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark_module, "policy_costs", interrupted_after_the_first)
    out = tmp_path / "b"
    result = cli("benchmark", "--policies", "yoyo,zero", "--out", out, *TINY)
    assert result.code == 130 and "Traceback" not in result.err and "partial results" in result.err
    data = _read(out / "results.json")
    assert data["benchmark"]["partial"] is True
    assert "decision_cost" in data["policies"]["yoyo"] and "decision_cost" not in data["policies"]["zero"]
    assert all(entry["n_episodes"] == 2 for entry in data["policies"].values())  # every evaluation finished
    zero = next(line for line in (out / "summary.md").read_text().splitlines() if line.startswith("| zero |"))
    assert zero.endswith("| - |")
