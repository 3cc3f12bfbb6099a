"""`tether-rl algorithms`: the benchmark of algorithms from scratch, smoke-run whole (PPO and SAC, 2 seeds)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from agents.app.algorithms.table import results_markdown

HORIZON = "env: {horizon_orbits: 0.2}\n"  # 130 control steps: cheap validation and benchmark episodes
PPO = "algo: PPO\nn_envs: 4\nn_steps: 64\nbatch_size: 256\nn_epochs: 1\neval_episodes: 2\ncheckpoint_every: 256\n"
SAC = ("algo: SAC\nlearning_starts: 100\nbatch_size: 64\nnet_arch: [32, 32]\nbuffer_size: 10000\neval_episodes: 2\n"
       "checkpoint_every: 256\n")  # fmt: skip


def _configs(folder: Path) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "ppo.yaml").write_text(PPO + HORIZON)
    (folder / "sac.yaml").write_text(SAC + HORIZON)
    return ["--config", str(folder / "ppo.yaml"), "--config", str(folder / "sac.yaml")]


def _args(out: Path, configs: list[str], *extra: str) -> list[str]:
    return ["algorithms", "--out", str(out), "--algos", "PPO,SAC", *configs, "--seeds", "2", "--timesteps", "512",
            "--eval-every", "256", "--episodes", "4", "--workers", "1", *extra]  # fmt: skip


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str], Any]:
    from tests.agents.conftest import run_cli

    root = tmp_path_factory.mktemp("algorithms")
    configs = _configs(root / "configs")
    out = root / "out"
    result = run_cli(*_args(out, configs))
    assert result.code == 0, result.err
    return out, configs, result


def _rows(table: str) -> dict[str, list[str]]:
    rows = [line.strip("|").split("|") for line in table.splitlines() if line.startswith("| ")]
    return {cells[0].strip(): [c.strip() for c in cells[1:]] for cells in rows[1:]}


def _run_records(out: Path) -> dict[str, str]:
    return {str(p.relative_to(out)): p.read_text() for p in sorted(out.glob("*/seed_*/run.json"))}


def test_the_smoke_benchmark_writes_its_results(bench: tuple[Path, list[str], Any]) -> None:
    out, _, result = bench
    for name in ("results.json", "table.md", "learning_curves.png", "plan.json"):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text())
    assert data["budget"] == {"timesteps_asked": 512, "timesteps": 512, "common_rollout": 256}
    assert data["seeds"] == [0, 1] and data["benchmark"]["episodes"] == 4 and data["benchmark"]["seed"] == 10_000
    assert data["command"].startswith("tether-rl algorithms") and len(data["git_commit"]) >= 7
    for algo in ("PPO", "SAC"):
        entry = data["algorithms"][algo]
        assert entry["config"]["kickstart"] == "none" and entry["config"]["base_policy"] == "none"
        assert [r["seed"] for r in entry["runs"]] == [0, 1]
        assert all(r["timesteps"] == 512 and r["wall_time_s"] > 0 and r["cpu_time_s"] > 0 for r in entry["runs"])
        assert entry["aggregate"]["n_seeds"] == 2 and entry["aggregate"]["n_episodes"] == 4
        for key in ("success_rate_iqm", "capture_time_iqm_orbits", "tension_violations_per_episode_iqm",
                    "probability_of_improvement_over_yoyo"):  # fmt: skip
            low, high = entry["aggregate"][key]["ci95"]
            assert low <= entry["aggregate"][key]["point"] <= high
    assert set(data["training"]["cpu_time_s_per_100k_steps"]) == {"PPO", "SAC"}
    table = (out / "table.md").read_text()
    assert table == results_markdown(data)  # table.md is the generator's output from results.json
    assert "512 env steps per run" in table and "2 seeds each" in table and "4 benchmark episodes" in table
    assert list(_rows(table)) == ["yo-yo law", "PPO", "SAC"]
    assert "512 env steps per run" in result.err and table in result.out


def test_the_statistics_come_from_the_runs(bench: tuple[Path, list[str], Any], cli: Any) -> None:
    """One run's benchmark episodes turned into fast captures: its algorithm's row changes, the other's not;
    the rerun retrains nothing."""
    out, configs, _ = bench
    before = _rows((out / "table.md").read_text())
    records = _run_records(out)
    path = out / "PPO" / "seed_0" / "benchmark_episodes.json"
    original = path.read_text()
    stored = json.loads(original)
    for episode in stored["episodes"]:
        episode.update(success=True, capture_time_orbits=0.1, termination_reason="")
    path.write_text(json.dumps(stored))
    try:
        result = cli(*_args(out, configs))
        assert result.code == 0, result.err
        after = _rows((out / "table.md").read_text())
        assert after["SAC"] == before["SAC"] and after["yo-yo law"] == before["yo-yo law"]
        assert after["PPO"] != before["PPO"]
        # Seed 0 captures everything, seed 1 nothing: the IQM of two seeds is their mean.
        assert after["PPO"][1].startswith("50.0%")
        assert "PPO: seed 0 done, seed 1 done" in result.err and "SAC: seed 0 done, seed 1 done" in result.err
        assert _run_records(out) == records
    finally:
        path.write_text(original)


@pytest.mark.slow  # retrains a run of the smoke benchmark; the resume of each algorithm is tested in training
def test_a_rerun_trains_only_the_runs_not_finished(bench: tuple[Path, list[str], Any], cli: Any,
                                                   tmp_path: Path) -> None:  # fmt: skip
    out = tmp_path / "copy"
    shutil.copytree(bench[0], out, ignore=shutil.ignore_patterns("ray"))
    shutil.rmtree(out / "SAC" / "seed_1")
    records = _run_records(out)
    result = cli(*_args(out, bench[1]))
    assert result.code == 0, result.err
    assert "SAC: seed 0 done, seed 1 start" in result.err and "PPO: seed 0 done, seed 1 done" in result.err
    after = _run_records(out)
    assert {k: v for k, v in after.items() if k in records} == records
    assert json.loads(after["SAC/seed_1/run.json"])["status"] == "completed"


@pytest.mark.parametrize(
    ("extra", "config", "fragments"),
    [
        (["--algos", "PPO,DQN"], None, ["unknown algo 'DQN'"]),
        (["--seeds", "0"], None, ["--seeds", "must be a positive integer"]),
        (["--timesteps", "100"], None, ["less than one rollout of PPO", "256"]),
        ([], "kickstart: pump\n", ["kickstart 'pump' is a teacher"]),
        ([], "base_policy: yoyo_finish\nenv_id: TetherLibration-v0\n", ["base_policy 'yoyo_finish' flies a law"]),
        (["--algos", "SAC"], None, ["is a PPO config, and PPO is not in --algos SAC"]),
        ([], "learning_rate: -1\n", ["learning_rate"]),
    ],
)
def test_bad_input_is_one_line_before_any_work(cli: Any, one_line_error: Any, tmp_path: Path, extra: list[str],
                                               config: str | None, fragments: list[str]) -> None:  # fmt: skip
    configs = _configs(tmp_path / "configs")
    if config is not None:
        (tmp_path / "configs" / "ppo.yaml").write_text(PPO + HORIZON + config)
    out = tmp_path / "out"
    args = _args(out, configs)
    for flag, value in zip(extra[::2], extra[1::2], strict=True):
        args[args.index(flag) + 1] = value
    result = cli(*args)
    one_line_error(result, *fragments)
    assert not out.exists()


def test_a_rerun_with_another_budget_or_two_configs_of_one_algorithm_is_refused(
    bench: tuple[Path, list[str], Any], cli: Any, one_line_error: Any
) -> None:
    out, configs, _ = bench
    results = (out / "results.json").read_text()
    args = _args(out, configs)
    args[args.index("--timesteps") + 1] = "1024"
    one_line_error(cli(*args), "config differs in ['total_timesteps']", "same options to continue it")
    one_line_error(cli(*_args(out, [*configs, "--config", configs[1]])), "two PPO configs")
    assert (out / "results.json").read_text() == results
