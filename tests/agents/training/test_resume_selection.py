"""`--resume RUN`: the latest checkpoint that loads, incomplete ones passed over with a note; the optimal
cache treats a torn entry as missing."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.errors import UserError
from agents.learning.sweep import plan_seed
from agents.learning.training.train import latest_checkpoint, resume_config, resume_target


@pytest.fixture
def torn_run(smoke_run: Path, tmp_path: Path) -> Path:
    """A copy of the smoke run whose newest checkpoint is torn, as a non-atomic save killed half-way leaves it."""
    run = tmp_path / "run"
    shutil.copytree(smoke_run, run)
    newest = run / "checkpoints" / "step_0000004096" / "model.zip"
    newest.write_bytes(newest.read_bytes()[:1000])
    return run


def test_resume_of_a_run_directory_takes_the_latest_checkpoint_that_loads(torn_run: Path) -> None:
    checkpoint, notes = latest_checkpoint(torn_run)
    assert checkpoint == torn_run / "checkpoints" / "step_0000002048"
    assert len(notes) == 1 and "skipped the incomplete checkpoint" in notes[0] and "step_0000004096" in notes[0]
    assert resume_target(torn_run)[0] == checkpoint and resume_config(torn_run)[2] == 2048
    seeds = torn_run.parent / "sweep"
    shutil.copytree(torn_run, seeds / "seed_0")
    record = json.loads((seeds / "seed_0" / "run.json").read_text())
    (seeds / "seed_0" / "run.json").write_text(json.dumps({**record, "status": "running"}))
    plan = plan_seed(seeds, 0)  # a sweep resumes the seed from the same checkpoint
    assert plan.action == "resume" and plan.checkpoint == seeds / "seed_0" / "checkpoints" / "step_0000002048"


def test_the_cli_notes_the_skipped_checkpoint_and_resumes(cli: Any, torn_run: Path) -> None:
    result = cli("train", "--resume", torn_run, "--timesteps", "2560", "--no-progress")
    assert result.code == 0, result.err
    assert "note: skipped the incomplete checkpoint" in result.err and "Traceback" not in result.err
    record = json.loads((torn_run / "run.json").read_text())
    assert record["status"] == "completed" and record["segments"][-1]["timesteps_start"] == 2048
    assert record["segments"][-1]["resumed_from"] == str(torn_run / "checkpoints" / "step_0000002048")
    # The validation rows past the checkpoint were dropped, then redone: each step once, in order.
    rows = [json.loads(x)["timesteps"] for x in (torn_run / "evaluations.jsonl").read_text().splitlines()]
    assert rows == sorted(set(rows)) and rows[-1] == record["timesteps_done"]


def test_a_run_with_no_checkpoint_is_refused_in_one_line(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("seed: 1\n")
    (run / "checkpoints" / ".step_0000000512.tmp-0123abcd").mkdir(parents=True)  # a save killed half-way
    one_line_error(cli("train", "--resume", run), "has no complete checkpoint to resume from")
    with pytest.raises(UserError, match="no complete checkpoint"):
        resume_config(run)


def test_a_missing_normalization_file_is_refused_before_any_output(
    cli: Any, one_line_error: Any, smoke_run: Path, tmp_path: Path
) -> None:
    checkpoint = tmp_path / "ckpt"
    shutil.copytree(smoke_run / "checkpoints" / "step_0000002048", checkpoint)
    (checkpoint / "normalization.json").unlink()
    out = tmp_path / "new"
    one_line_error(cli("train", "--resume", checkpoint, "--out", out), "normalization.json is missing")
    assert not out.exists()


def test_the_optimal_cache_solves_a_torn_entry_again(tmp_path: Path) -> None:
    from agents.app.optimal.run import SolutionCache

    cache = SolutionCache(tmp_path / "cache")
    cache.put("k", {"status": "solved"}, np.arange(4.0))
    record, actions = cache.get("k")  # type: ignore[misc]
    assert record == {"status": "solved"} and actions.tolist() == [0.0, 1.0, 2.0, 3.0]
    npy = tmp_path / "cache" / "k.npy"
    npy.write_bytes(npy.read_bytes()[:70])  # as a non-atomic write killed half-way leaves it
    assert cache.get("k") is None
    (tmp_path / "cache" / "k.json").write_text('{"status": "sol')
    assert cache.get("k") is None
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["k.json", "k.npy"]
