"""Train one config over several seeds on Ray Tune: locally by default, on a Ray cluster given its address.

``tether-rl train --seeds 0-4 --out DIR`` (or :func:`run_seeds`) trains the config once per seed, each in its
own run directory ``DIR/seed_<s>/`` (the same layout as a single ``tether-rl train``), as one Ray Tune trial
per seed with one CPU each, as many at a time as there are CPUs (``max_concurrent``).  An interrupted sweep
resumes when the same command runs again: a seed whose run completed is not trained again, an interrupted one
continues from its latest checkpoint, one that never started starts.  Ray's own records go to
``DIR/ray/``.  :mod:`agents.learning.seeds_report` then reads the run directories.  :func:`run_trials` trains
any grid of (config, seed) runs the same way, on Ray or one after another in this process.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.errors import UserError
from agents.learning.config import TrainConfig
from agents.learning.training import train
from agents.learning.training.train import latest_checkpoint

SEED_DIR = "seed_{seed}"


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,3,7"`` -> [0, 3, 7]; ``"0-2,9"`` -> [0, 1, 2, 9].  ValueError if bad."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not match:
            raise ValueError(f"seeds must look like 0-4 or 0,3,7, got {text!r}")
        first, last = int(match.group(1)), int(match.group(2) or match.group(1))
        if last < first:
            raise ValueError(f"seed range {part!r} runs backwards")
        seeds.extend(range(first, last + 1))
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds repeat in {text!r}")
    return seeds


def seed_dir(out_dir: Path, seed: int) -> Path:
    """The run directory of one seed of a sweep."""
    return Path(out_dir) / SEED_DIR.format(seed=seed)


@dataclass
class SeedPlan:
    """What running one seed of a sweep means now: skip it, resume it, or start it."""

    seed: int
    run_dir: Path
    action: str
    """"done", "resume" or "start"."""
    checkpoint: Path | None = None


def plan_seed(out_dir: Path, seed: int) -> SeedPlan:
    """Read a seed's run directory: completed -> done; a checkpoint -> resume from the latest that loads; else start."""
    run_dir = seed_dir(out_dir, seed)
    record = run_dir / "run.json"
    if record.is_file():
        try:
            status = json.loads(record.read_text()).get("status")
        except (OSError, json.JSONDecodeError):
            status = None
        if status == "completed":
            return SeedPlan(seed, run_dir, "done")
    checkpoint, _ = latest_checkpoint(run_dir)  # checkpoints that do not load are passed over
    if checkpoint is not None:
        return SeedPlan(seed, run_dir, "resume", checkpoint)
    return SeedPlan(seed, run_dir, "start")


def train_seed(config: TrainConfig, out_dir: Path, seed: int, command: str) -> dict[str, Any]:
    """Train (or resume, or skip) one seed of a sweep; returns its run record (``run.json``)."""
    plan = plan_seed(out_dir, seed)
    if plan.action != "done":
        run_config = config.replace(seed=seed)
        if plan.action == "start" and plan.run_dir.exists():
            # A start that never reached a checkpoint: its partial files are replaced.
            for name in ("run.json", "config.yaml", "evaluations.jsonl", "evaluations.csv"):
                (plan.run_dir / name).unlink(missing_ok=True)
        train(run_config, plan.run_dir, resume=plan.checkpoint, progress=False, command=command, force=True)
    return json.loads((plan.run_dir / "run.json").read_text())


@dataclass(frozen=True)
class Trial:
    """One training run of a grid: ``config`` with ``seed``, in ``seed_dir(out_dir, seed)``."""

    config: TrainConfig
    out_dir: Path
    seed: int


def run_seeds(
    config: TrainConfig,
    seeds: Sequence[int],
    out_dir: Path,
    *,
    address: str | None = None,
    max_concurrent: int | None = None,
    command: str = "",
    say: Callable[[str], None] = lambda _: None,
) -> dict[int, dict[str, Any]]:
    """Train ``config`` once per seed on Ray Tune (see the module docs); returns each seed's run record."""
    out_dir = Path(out_dir).resolve()
    plans = [plan_seed(out_dir, s) for s in seeds]
    say("seeds: " + ", ".join(f"{p.seed} {p.action}" for p in plans))
    trials = [Trial(config, out_dir, p.seed) for p in plans if p.action != "done"]
    run_trials(trials, out_dir / "ray", address=address, max_concurrent=max_concurrent, command=command)
    return {p.seed: json.loads((p.run_dir / "run.json").read_text()) for p in plans}


def run_trials(
    trials: Sequence[Trial],
    ray_dir: Path,
    *,
    address: str | None = None,
    max_concurrent: int | None = None,
    command: str = "",
    in_process: bool = False,
) -> None:
    """Train (or resume) each trial: as one Ray Tune trial of one CPU each, as many at a time as
    ``max_concurrent`` (default: the cluster's CPUs), Ray's records in ``ray_dir``; or, ``in_process``, one
    after another in this process without Ray (the same run directories and resume rules).  A trial whose run
    completed is skipped.  Ctrl-C raises KeyboardInterrupt once the runs have stopped: in this process after
    the run it stopped saved a checkpoint; on Ray when Tune has stopped its trials (each resumes from its latest
    periodic checkpoint)."""
    pending = [t for t in trials if plan_seed(t.out_dir, t.seed).action != "done"]
    if not pending:
        return
    if in_process:
        for t in pending:
            if train_seed(t.config, t.out_dir, t.seed, command)["status"] != "completed":
                raise KeyboardInterrupt  # train() caught the Ctrl-C and saved a checkpoint: stop the grid here
        return
    try:
        import ray
        from ray import tune
    except ImportError:
        raise UserError(
            "training on Ray needs Ray Tune: install the 'sweep' extra, pip install -e '.[sweep]'"
        ) from None
    # Ray starts its workers at niceness 15, which hands the CPU to anything else on the machine and
    # makes a seed's wall time (its time to goal) a measure of the other load; run them at normal priority.
    os.environ.setdefault("RAY_worker_niceness", "0")
    init_kwargs: dict[str, Any] = {"address": address} if address else {"include_dashboard": False}
    ray.init(log_to_driver=False, ignore_reinit_error=True, **init_kwargs)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        trainable = tune.with_resources(_trial, {"cpu": 1})
        jobs = [{"config": t.config.to_dict(), "out_dir": str(Path(t.out_dir).resolve()), "seed": t.seed}
                for t in pending]  # fmt: skip
        tuner = tune.Tuner(
            trainable,
            param_space={"job": tune.grid_search(jobs), "command": command},
            tune_config=tune.TuneConfig(max_concurrent_trials=max_concurrent or cpus),
            run_config=tune.RunConfig(name="sweep", storage_path=str(Path(ray_dir).resolve()), verbose=0),
        )
        errors = [str(e) for e in tuner.fit().errors]
        if errors:
            raise UserError(f"{len(errors)} seed run(s) failed; first: {errors[0].splitlines()[-1]}")
        if any(plan_seed(t.out_dir, t.seed).action != "done" for t in pending):
            raise KeyboardInterrupt  # Tune stops its trials at a Ctrl-C and returns as if it had finished
    finally:
        ray.shutdown()


def _trial(space: dict[str, Any]) -> dict[str, Any]:
    """One Ray Tune trial: one seed of one config, trained in this worker process."""
    import torch

    job = space["job"]
    config = TrainConfig.from_dict(job["config"])
    torch.set_num_threads(config.torch_threads)
    record = train_seed(config, Path(job["out_dir"]), int(job["seed"]), space["command"])
    best = record.get("best_eval") or {}
    return {
        "seed": int(job["seed"]),
        "timesteps": int(record["timesteps_done"]),
        "wall_time_s": float(record["wall_time_s"]),
        "success_rate": float(best.get("success_rate", 0.0)),
    }
