"""The run directory's record, ``run.json``: config, seed, versions, commit, command, timesteps, wall and CPU time.

The CPU time is this process's (``time.process_time``: every thread of it, the numba kernels and torch's
included) from the segment's start; a segment killed before its last record keeps what it last recorded."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from agents.files import atomic_write_json
from agents.learning.config import TrainConfig
from agents.runinfo import git_commit, library_versions, now_iso, package_version

RUN_FILE = "run.json"


class RunRecord:
    """The run directory and its record (``run.json``)."""

    def __init__(self, run_dir: Path, config: TrainConfig, command: str, resume_from: Path | None) -> None:
        self.dir = run_dir
        self.config = config
        self.start = time.perf_counter()
        self.cpu_start = time.process_time()
        self.segment: dict[str, Any] = {
            "started_at": now_iso(),
            "finished_at": None,
            "command": command,
            "resumed_from": str(resume_from) if resume_from is not None else None,
            "timesteps_start": 0,
            "timesteps_end": 0,
            "wall_time_s": 0.0,
            "cpu_time_s": 0.0,
            "status": "running",
        }
        previous = self._read()
        self.segments: list[dict[str, Any]] = list(previous.get("segments", [])) if previous else []
        self.best: dict[str, Any] | None = previous.get("best_eval") if previous else None
        self.last_eval: dict[str, Any] | None = previous.get("last_eval") if previous else None
        self.commit = git_commit()
        #: What the kickstart did (agents.learning.training.kickstart), or None.
        self.kickstart: dict[str, Any] | None = previous.get("kickstart") if previous else None

    def _read(self) -> dict[str, Any] | None:
        path = self.dir / RUN_FILE
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return data if isinstance(data, dict) else None

    def elapsed(self) -> float:
        """Wall time of this segment (s)."""
        return time.perf_counter() - self.start

    def total_elapsed(self) -> float:
        """Wall time of the run over all its segments (s)."""
        return sum(float(s.get("wall_time_s", 0.0)) for s in self.segments) + self.elapsed()

    def record(self, timesteps: int, status: str | None = None) -> dict[str, Any]:
        self.segment["timesteps_end"] = int(timesteps)
        self.segment["wall_time_s"] = round(self.elapsed(), 3)
        self.segment["cpu_time_s"] = round(time.process_time() - self.cpu_start, 3)
        if status is not None:
            self.segment["status"] = status
            if status != "running":
                self.segment["finished_at"] = now_iso()
        segments = [*self.segments, self.segment]
        data = {
            "status": self.segment["status"],
            "seed": self.config.seed,
            "timesteps_done": int(timesteps),
            "total_timesteps": self.config.total_timesteps,
            "wall_time_s": round(sum(float(s.get("wall_time_s", 0.0)) for s in segments), 3),
            # Segments recorded before CPU time was kept have none: the total is then of the others.
            "cpu_time_s": round(sum(float(s.get("cpu_time_s", 0.0)) for s in segments), 3),
            "package_version": package_version(),
            "git_commit": self.commit["commit"],
            "git_dirty": self.commit["dirty"],
            "command": self.segment["command"],
            "libraries": library_versions(),
            "config": self.config.to_dict(),
            "best_eval": self.best,
            "last_eval": self.last_eval,
            "kickstart": self.kickstart,
            "segments": segments,
        }
        atomic_write_json(self.dir / RUN_FILE, data)
        return data

    def training_record(self, timesteps: int, kind: str) -> dict[str, Any]:
        """The ``training`` entry of a saved model's ``model.json``."""
        return {
            "kind": kind,
            "timesteps": int(timesteps),
            "seed": self.config.seed,
            "config": self.config.to_dict(),
            "git_commit": self.commit["commit"],
            "git_dirty": self.commit["dirty"],
            "command": self.segment["command"],
            "libraries": library_versions(),
            "wall_time_s": round(sum(float(s.get("wall_time_s", 0.0)) for s in self.segments) + self.elapsed(), 3),
            "saved_at": now_iso(),
            "best_eval": self.best,
            "last_eval": self.last_eval,
        }
