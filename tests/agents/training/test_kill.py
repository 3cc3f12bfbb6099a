"""`kill -9` at random moments: a killed training run, seeds sweep or `tether-rl optimal` never leaves a
checkpoint or cache entry that a resumed run picks up and then fails on.

Kill moments are drawn with a seeded generator: either while a write is under way (the test polls the
run directory for the hidden temporary entry of an atomic write and kills the moment it sees one), or
at a random delay after the first checkpoint appears.  After each kill, every checkpoint in the run
directory must load as a resume source, and ``tether-rl train --resume RUN`` (the latest complete
checkpoint) carries the run on, and is itself killed at the next moment; the last resume runs to the end.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from agents.learning.training.train import latest_checkpoint, resume_config

#: Seconds; generous, for a loaded machine: only a hung child process reaches them.
PATIENCE = 300
#: The hidden name of a write under way (agents.files).
PARTIAL = re.compile(r"^\..+\.tmp-[0-9a-f]{8}$")
#: No kickstart and a 0.05-orbit validation episode: PPO and its writes, little else.  A checkpoint every
#: other 64-step rollout: 128, 256, ... 896, and then 1024 after the final model.
TINY = """
base_policy: none
kickstart: none
total_timesteps: 1024
n_envs: 2
n_steps: 32
batch_size: 64
n_epochs: 1
eval_every: 256
eval_episodes: 1
checkpoint_every: 128
env: {horizon_orbits: 0.05}
"""


def _cli(*args: str | Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "agents.app.cli", *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip


def _kill_session(proc: subprocess.Popen[str]) -> None:
    """SIGKILL the process and everything in its session (Ray's processes among them)."""
    sid = proc.pid
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getsid(int(entry.name)) == sid:
                    os.kill(int(entry.name), signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
    proc.wait(timeout=PATIENCE)


def _partial_writes(run_dir: Path) -> set[str]:
    names: set[str] = set()
    for folder in (run_dir, run_dir / "checkpoints"):
        with contextlib.suppress(FileNotFoundError):
            names.update(e.name for e in os.scandir(folder) if PARTIAL.match(e.name))
    return names


def _wait_until(proc: subprocess.Popen[str], ready: Callable[[], bool], poll_s: float) -> bool:
    """Poll ``ready`` until it holds (True) or the process ends (False)."""
    deadline = time.monotonic() + PATIENCE
    while time.monotonic() < deadline:
        if ready():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(poll_s)
    raise AssertionError("the child process neither reached the kill moment nor ended")


def _kill_at(proc: subprocess.Popen[str], run_dir: Path, moment: tuple[str, float]) -> bool:
    """Kill ``proc`` at ``moment``: ("write", n) at its n-th atomic write seen under way, ("after", s)
    s seconds after the run's first checkpoint appears.  False if the process ended first."""
    kind, value = moment
    if kind == "write":
        seen: set[str] = set()

        def writing() -> bool:
            seen.update(_partial_writes(run_dir))
            return len(seen) >= value

        reached = _wait_until(proc, writing, 0.001)
    else:
        reached = _wait_until(proc, lambda: any((run_dir / "checkpoints").glob("step_*")), 0.05)
        if reached:
            time.sleep(value)
    if proc.poll() is not None:
        return False
    _kill_session(proc)
    return reached


def _check_every_checkpoint_resumes(run_dir: Path) -> Path | None:
    """Each checkpoint in ``run_dir`` reads as a resume source; returns the latest (None: none yet)."""
    steps = sorted((run_dir / "checkpoints").glob("step_*")) if (run_dir / "checkpoints").is_dir() else []
    for step in steps:
        resume_config(step)  # UserError (the test fails) for a checkpoint that would not load
    latest, notes = latest_checkpoint(run_dir)
    assert notes == [] and latest == (steps[-1] if steps else None)
    return latest


def _assert_refused(proc: subprocess.Popen[str], *fragments: str) -> None:
    stdout, stderr = proc.communicate(timeout=PATIENCE)
    assert proc.returncode == 2, stderr
    assert "Traceback" not in stderr + stdout
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and all(f in lines[0] for f in fragments), stderr


def _assert_completed(run_dir: Path) -> None:
    record = json.loads((run_dir / "run.json").read_text())
    assert record["status"] == "completed" and record["timesteps_done"] == 1024
    steps = [json.loads(line)["timesteps"] for line in (run_dir / "evaluations.jsonl").read_text().splitlines()]
    assert steps == sorted(set(steps)) and steps[-1] == 1024  # no torn line, no row twice
    assert len((run_dir / "evaluations.csv").read_text().splitlines()) == len(steps) + 1
    assert resume_config(run_dir / "model")[2] == 1024
    assert _check_every_checkpoint_resumes(run_dir) == run_dir / "checkpoints" / "step_0000001024"
    assert not _partial_writes(run_dir)


def _kill_and_resume(
    tmp_path: Path, kills: int, seed: int, moments: list[tuple[str, float]] | None = None
) -> dict[str, int]:
    """``kills`` kills at seeded random moments (or at ``moments``), each followed by a resume."""
    rng = np.random.default_rng(seed)
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    counts = {"killed": 0, "resumed": 0, "refused": 0, "completed": 0}
    run_dir, fresh = tmp_path / "run_0", True
    for i in range(kills + 1):
        if fresh:
            proc = _cli("train", "--config", config, "--out", run_dir, "--no-progress")
        else:
            proc = _cli("train", "--resume", run_dir, "--no-progress")
            counts["resumed"] += 1
        try:
            if i < kills:
                write = rng.random() < 0.6
                moment = ("write", int(rng.integers(1, 12))) if write else ("after", float(rng.uniform(0.0, 4.0)))
                killed = _kill_at(proc, run_dir, moments[i] if moments else moment)
            else:
                killed = False
            if not killed:  # it ran to its end before the kill moment came
                _, stderr = proc.communicate(timeout=PATIENCE)
                assert proc.returncode == 0 and "Traceback" not in stderr, stderr
                _assert_completed(run_dir)
                counts["completed"] += 1
                run_dir, fresh = tmp_path / f"run_{i + 1}", True
                continue
        finally:
            if proc.poll() is None:
                _kill_session(proc)
        counts["killed"] += 1
        latest = _check_every_checkpoint_resumes(run_dir)
        if latest is not None and latest.name == "step_0000001024":
            # Killed after its last write (the final checkpoint comes last): the run is whole, nothing to resume.
            _assert_completed(run_dir)
            counts["completed"] += 1
            run_dir, fresh = tmp_path / f"run_{i + 1}", True
        elif latest is None:
            # Killed before its first checkpoint: resume refuses in one line, and the run starts anew.
            _assert_refused(_cli("train", "--resume", run_dir, "--no-progress"), str(run_dir))
            counts["refused"] += 1
            run_dir, fresh = tmp_path / f"run_{i + 1}", True
        else:
            fresh = False
    return counts


def test_kill_9_twice_then_resume_completes(tmp_path: Path) -> None:
    """Two kills, each followed by a resume of the latest checkpoint: the moment the first checkpoint appears
    (so that there is one to resume, however fast the machine), then during the resumed run's second atomic
    write.  The random moments are the slow test's."""
    counts = _kill_and_resume(tmp_path, kills=2, seed=0, moments=[("after", 0.0), ("write", 2)])
    assert counts["killed"] == 2 and counts["resumed"] >= 1 and counts["completed"] >= 1, counts


@pytest.mark.slow
def test_kill_9_at_ten_random_moments(tmp_path: Path) -> None:
    counts = _kill_and_resume(tmp_path, kills=10, seed=20)
    assert counts["killed"] == 10 and counts["resumed"] >= 5 and counts["completed"] >= 1, counts


@pytest.mark.slow
def test_a_killed_seeds_sweep_resumes(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    out = tmp_path / "sweep"
    args = ("train", "--seeds", "0-1", "--config", config, "--out", out, "--benchmark-episodes", "2",
            "--max-concurrent", "2")  # fmt: skip
    proc = _cli(*args)
    try:
        # Killed the moment seed 0 is writing its third file (its first checkpoints are under way).
        assert _kill_at(proc, out / "seed_0", ("write", 3)), proc.communicate()[1]
    finally:
        if proc.poll() is None:
            _kill_session(proc)
    for seed in (0, 1):
        _check_every_checkpoint_resumes(out / f"seed_{seed}")
    proc = _cli(*args)
    _, stderr = proc.communicate(timeout=PATIENCE)
    assert proc.returncode == 0, stderr
    assert "seeds: 0 resume" in stderr or "seeds: 0 start" in stderr
    for seed in (0, 1):
        _assert_completed(out / f"seed_{seed}")
    assert [e["seed"] for e in json.loads((out / "seeds.json").read_text())["seeds"]] == [0, 1]


@pytest.mark.slow
def test_a_killed_optimal_run_resumes_from_its_cache(tmp_path: Path) -> None:
    pytest.importorskip("casadi")
    out = tmp_path / "optimal"
    args = ("optimal", "--episodes", "3", "--policies", "zero", "--env", "horizon_orbits=0.3",
            "--decision-steps", "12", "--no-progress", "--out", out)  # fmt: skip
    proc = _cli(*args)
    cache = out / "cache"
    try:
        # Killed while the first solution is being stored (its .npy or .json under way), or just after.
        reached = _wait_until(proc, lambda: cache.is_dir() and any(PARTIAL.match(p.name) or p.suffix == ".json"
                                                                   for p in cache.iterdir()), 0.001)  # fmt: skip
        assert reached, proc.communicate()[1]
        _kill_session(proc)
    finally:
        if proc.poll() is None:
            _kill_session(proc)
    proc = _cli(*args)
    _, stderr = proc.communicate(timeout=PATIENCE)
    assert proc.returncode == 0, stderr
    results = json.loads((out / "results.json").read_text())
    assert not results["partial"] and len(results["episodes"]) == 3
    assert not [p for p in cache.iterdir() if PARTIAL.match(p.name)]
    assert {p.suffix for p in cache.iterdir()} == {".json", ".npy"}
    assert len(list(cache.glob("*.json"))) == len(list(cache.glob("*.npy")))
