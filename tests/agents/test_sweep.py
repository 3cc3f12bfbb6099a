"""Seeds on Ray Tune (agents.learning.sweep) and the statistics over them (agents.learning.seeds_report)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.learning.config import TrainConfig
from agents.learning.seeds_report import meets_goal, report_seeds, time_to_goal
from agents.learning.sweep import parse_seeds, plan_seed, run_seeds, seed_dir

TINY = TrainConfig(
    base_policy="none", total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1,
    eval_every=512, eval_episodes=2, checkpoint_every=512, env={"horizon_orbits": 0.2},
)  # fmt: skip


@pytest.mark.parametrize(("text", "seeds"), [("0-4", [0, 1, 2, 3, 4]), ("3", [3]), ("0-1,7", [0, 1, 7])])
def test_parse_seeds(text: str, seeds: list[int]) -> None:
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "a-b", "4-1", "1,1", "-3"])
def test_parse_seeds_refuses(text: str) -> None:
    with pytest.raises(ValueError, match="seed"):
        parse_seeds(text)


def test_goal_and_time_to_goal(tmp_path: Path) -> None:
    ref = {"success_rate": 0.98, "capture_time_orbits": {"median": 6.0}}
    assert meets_goal(0.99, 4.1, 0, 0.98, 6.0) and not meets_goal(0.99, 4.3, 0, 0.98, 6.0)
    assert not meets_goal(0.97, 3.0, 0, 0.98, 6.0) and not meets_goal(1.0, 3.0, 1, 0.98, 6.0)
    rows = [
        {"timesteps": 1000, "wall_time_s": 10.0, "success_rate": 1.0, "capture_time_median_orbits": 5.0,
         "tension_violations": 0},
        {"timesteps": 2000, "wall_time_s": 20.0, "success_rate": 1.0, "capture_time_median_orbits": 4.0,
         "tension_violations": 0},
    ]  # fmt: skip
    (tmp_path / "evaluations.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    assert time_to_goal(tmp_path, ref) == (20.0, 2000)
    assert time_to_goal(tmp_path / "nothing", ref) == (None, None)


def test_sweep_trains_each_seed_resumes_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    records = run_seeds(TINY, [0, 1], out, max_concurrent=2)
    assert sorted(records) == [0, 1]
    assert all(r["status"] == "completed" and r["timesteps_done"] == 1024 for r in records.values())
    assert records[0]["seed"] == 0 and records[1]["seed"] == 1
    assert plan_seed(out, 0).action == "done"
    # An interrupted seed resumes from its latest checkpoint when the sweep runs again.
    run_json = seed_dir(out, 1) / "run.json"
    record = json.loads(run_json.read_text())
    run_json.write_text(json.dumps({**record, "status": "interrupted"}))
    plan = plan_seed(out, 1)
    assert plan.action == "resume" and plan.checkpoint is not None and plan.checkpoint.name == "step_0000001024"
    assert plan_seed(out, 2).action == "start"
    data = report_seeds(out, [0, 1], episodes=3, params=TINY.params())
    assert [e["seed"] for e in data["seeds"]] == [0, 1]
    # On the run's own tether: in 0.2 orbits the yo-yo law captures nothing (on the default 12 it takes all 3).
    assert data["benchmark"]["env_params"]["horizon_orbits"] == 0.2
    assert data["yoyo"]["success_rate"] == 0.0 and data["aggregate"]["failure_score_orbits"] == 0.2
    assert set(data["aggregate"]) >= {"capture_time_iqm_orbits", "success_rate_iqm",
                                      "probability_of_improvement_over_yoyo"}  # fmt: skip
    low, high = data["aggregate"]["capture_time_iqm_orbits"]["ci95"]
    assert low <= data["aggregate"]["capture_time_iqm_orbits"]["point"] <= high
    assert (out / "seeds.md").read_text().startswith("| seed |")
    assert (out / "learning_curves.png").stat().st_size > 10_000


@pytest.mark.slow  # about a minute; the in-process path trains SAC in the algorithms smoke run
def test_sweep_of_an_off_policy_algorithm_trains_resumes_and_reports(tmp_path: Path) -> None:
    """SAC through the seeds path: each seed's run (its checkpoints keep the replay buffer), an interrupted seed
    continued by the sweep's own per-seed step, and the report of the validation-best models."""
    from agents.learning.config import run_config
    from agents.learning.model_dir import REPLAY_BUFFER_FILE
    from agents.learning.sweep import train_seed

    config = run_config(None, "SAC").replace(
        total_timesteps=256, n_envs=2, eval_every=128, eval_episodes=2, checkpoint_every=128, net_arch=(16, 16),
        batch_size=32, learning_starts=64, buffer_size=1024, env={"horizon_orbits": 0.2},
    )  # fmt: skip
    out = tmp_path / "sweep"
    records = run_seeds(config, [0, 1], out, max_concurrent=2)
    assert all(r["status"] == "completed" and r["config"]["algo"] == "SAC" for r in records.values())
    assert (seed_dir(out, 1) / "checkpoints" / "step_0000000128" / REPLAY_BUFFER_FILE).is_file()
    run_json = seed_dir(out, 1) / "run.json"
    run_json.write_text(json.dumps({**json.loads(run_json.read_text()), "status": "interrupted"}))
    record = train_seed(config.replace(total_timesteps=384), out, 1, "test")
    assert record["status"] == "completed" and record["timesteps_done"] == 384
    assert record["segments"][-1]["timesteps_start"] == 256
    data = report_seeds(out, [0, 1], episodes=2, params=config.params())
    assert [e["seed"] for e in data["seeds"]] == [0, 1]
