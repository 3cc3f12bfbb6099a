"""Validation on the fixed set and checkpoints during training, as an SB3 callback."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from agents.evaluation import EvaluationResult, evaluate_policy
from agents.files import atomic_write_text
from agents.learning.algorithms import is_off_policy
from agents.learning.model_dir import MODEL_FILE, model_metadata, save_model_dir
from agents.learning.policies import LearnedPolicy
from agents.learning.training.envs import make_interface, policy_record
from agents.learning.training.record import RunRecord
from agents.progress import progress_bar
from tether_env import TetherParams

EVAL_JSONL = "evaluations.jsonl"
EVAL_CSV = "evaluations.csv"
EVAL_CSV_FIELDS = (
    "timesteps",
    "wall_time_s",
    "success_rate",
    "capture_time_median_orbits",
    "capture_time_p90_orbits",
    "capture_time_mean_orbits",
    "mean_return",
    "tension_violations",
    "terminations",
    "final_roll_amplitude",
    "final_pitch_amplitude",
    "final_length_error",
    "tether_travel_m",
)


def read_evaluations(run_dir: Path) -> list[dict[str, Any]]:
    """The validation rows of ``evaluations.jsonl`` (a line that does not parse, as a torn one would, is left out)."""
    path = Path(run_dir) / EVAL_JSONL
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("timesteps"), int):
            rows.append(row)
    return rows


def write_evaluations(run_dir: Path, rows: list[dict[str, Any]]) -> None:
    """Write ``evaluations.jsonl`` and ``evaluations.csv`` whole, each atomically (a few hundred rows at most)."""
    atomic_write_text(run_dir / EVAL_JSONL, "".join(json.dumps(r) + "\n" for r in rows))
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=EVAL_CSV_FIELDS, extrasaction="ignore", lineterminator="\r\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row[k]) for k in EVAL_CSV_FIELDS})
    atomic_write_text(run_dir / EVAL_CSV, text.getvalue())


def trim_evaluations(run_dir: Path, timesteps: int) -> None:
    """Keep the validation rows up to ``timesteps`` (a resumed run redoes the later ones)."""
    if (Path(run_dir) / EVAL_JSONL).is_file():
        write_evaluations(run_dir, [r for r in read_evaluations(run_dir) if r["timesteps"] <= timesteps])


RESUMABLE_KINDS = ("checkpoint", "interrupted")
"""The saves a run resumes from: an off-policy algorithm's keep its replay buffer (the final and best models,
which are for evaluating, do not)."""


def save_model(run: RunRecord, path: Path, model: BaseAlgorithm, vecnorm: VecNormalize | None, kind: str) -> Path:
    """Save ``model`` as a model directory with the run's record (``kind``: checkpoint, best, final...)."""
    config = run.config
    meta = model_metadata(
        env_id=config.env_id,
        interface=make_interface(config),
        base_policy=config.base_policy,
        policy=policy_record(config),
        reward=config.reward_config(),
        scenario=config.scenario,
        normalize_reward=config.normalize_reward,
        training=run.training_record(model.num_timesteps, kind),
        sensing=config.sensing().describe(),
        algorithm=config.algo,
        replay_buffer=is_off_policy(config.algo) and kind in RESUMABLE_KINDS,
    )
    return save_model_dir(path, model, vecnorm, meta)


def _eval_key(summary: dict[str, Any]) -> tuple[float, float, float]:
    """Sort key of a validation result: success rate, then shorter median capture, then return."""
    median = summary["capture_time_orbits"]["median"]
    return (summary["success_rate"], -(median if median is not None else math.inf), summary["mean_return"])


class EvalCheckpointCallback(BaseCallback):
    """Validation every ``eval_every`` and checkpoints every ``checkpoint_every`` timesteps."""

    def __init__(self, run: RunRecord, vecnorm: VecNormalize | None, progress: bool = False) -> None:
        super().__init__(verbose=0)
        self.run = run
        self.progress = progress
        self.vecnorm = vecnorm
        self.config = run.config
        self.next_eval = math.inf
        self.next_checkpoint = math.inf
        self.last_checkpoint: Path | None = None
        best = run.dir / "best_model"
        self.best_dir: Path | None = best if (best / MODEL_FILE).is_file() else None
        self.last_eval_step = -1

    def _on_training_start(self) -> None:
        n = self.num_timesteps
        if n == 0 and self.run.kickstart is not None and self.config.eval_every > 0:
            self.evaluate()  # the kickstarted start, before any update
        if self.config.eval_every > 0:
            self.next_eval = (n // self.config.eval_every + 1) * self.config.eval_every
        if self.config.checkpoint_every > 0:
            self.next_checkpoint = (n // self.config.checkpoint_every + 1) * self.config.checkpoint_every

    def _on_step(self) -> bool:
        n = self.num_timesteps
        if n >= self.next_eval:
            self.evaluate()
            while self.next_eval <= n:
                self.next_eval += self.config.eval_every
        # The checkpoint that ends the run is written after the final model (train._close_run): a
        # checkpoint with all the timesteps then means a completed run, and a killed one resumes.
        if n >= self.next_checkpoint and n < self.config.total_timesteps:
            self.checkpoint()
            while self.next_checkpoint <= n:
                self.next_checkpoint += self.config.checkpoint_every
        return True

    def checkpoint(self, kind: str = "checkpoint") -> Path:
        # The model's count, not the callback's copy: after Ctrl-C the latter can lag one step.
        steps = int(self.model.num_timesteps)
        path = self.run.dir / "checkpoints" / f"step_{steps:010d}"
        self.last_checkpoint = save_model(self.run, path, self.model, self.vecnorm, kind)
        self.run.record(steps)
        return path

    def evaluate(self) -> dict[str, Any]:
        config = self.config
        # Acting mode (CrossQ's batch renormalization uses its running statistics); training sets its own.
        self.model.policy.set_training_mode(False)
        policy = LearnedPolicy(self.model.policy, make_interface(config), base_policy=config.base_policy)
        # Validation judges as the benchmark does: to the horizon, with no early end at a held capture.
        params = replace(config.params(), capture_hold_orbits=0.0)
        bar, update = progress_bar(self.progress, config.eval_episodes * params.max_episode_steps, "validation",
                                   leave=False)  # fmt: skip
        try:
            result = self._validation_episodes(policy, params, update)
        finally:
            if bar is not None:
                bar.close()
        summary = result.summary()
        capture = summary["capture_time_orbits"]
        row = {
            "timesteps": int(self.num_timesteps),
            "wall_time_s": round(self.run.total_elapsed(), 3),
            "success_rate": summary["success_rate"],
            "capture_time_median_orbits": capture["median"],
            "capture_time_p90_orbits": capture["p90"],
            "capture_time_mean_orbits": capture["mean"],
            "mean_return": summary["mean_return"],
            "tension_violations": summary["tension_violations"],
            "terminations": sum(summary["terminations"].values()),
            "final_roll_amplitude": summary["final_roll_amplitude"],
            "final_pitch_amplitude": summary["final_pitch_amplitude"],
            "final_length_error": summary["final_length_error"],
            "tether_travel_m": summary["tether_travel_m"],
        }
        write_evaluations(self.run.dir, [*read_evaluations(self.run.dir), row])
        nan = float("nan")
        self.logger.record("eval/success_rate", row["success_rate"])
        self.logger.record("eval/capture_time_median_orbits", nan if capture["median"] is None else capture["median"])
        self.logger.record("eval/mean_return", row["mean_return"])
        self.logger.record("eval/tension_violations", row["tension_violations"])
        self.logger.record("eval/terminations", row["terminations"])
        self.run.last_eval = row
        if self.run.best is None or _eval_key(summary) > _row_key(self.run.best):
            self.run.best = row
            self.best_dir = save_model(self.run, self.run.dir / "best_model", self.model, self.vecnorm, "best")
        self.last_eval_step = int(self.num_timesteps)
        self.run.record(self.num_timesteps)
        return row

    def _validation_episodes(self, policy: LearnedPolicy, params: TetherParams,
                             update: Callable[[int], None] | None) -> EvaluationResult:  # fmt: skip
        config = self.config
        return evaluate_policy(
            policy,
            n_episodes=config.eval_episodes,
            seed=config.eval_seed,
            scenario=config.scenario,
            params=params,
            reward=config.reward_config(),
            policy_name="validation",
            batch_size=max(config.eval_episodes, 1),
            sensing=config.sensing(),
            progress=update,
        )


class TrainingProgressCallback(BaseCallback):
    """A bar of the run's timesteps, from the count it starts at to the whole-rollout target it reaches.

    ``target``: the timesteps the run ends at (the asked-for total rounded up to whole rollouts).
    """

    def __init__(self, target: int) -> None:
        super().__init__(verbose=0)
        self.target = target
        self.bar: Any = None
        self.update: Any = None

    def _on_training_start(self) -> None:
        start = int(self.model.num_timesteps)
        self.bar, self.update = progress_bar(True, self.target, "training", initial=start, unit_scale=False)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(int(self.model.num_timesteps) - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _row_key(row: dict[str, Any]) -> tuple[float, float, float]:
    median = row.get("capture_time_median_orbits")
    return (float(row["success_rate"]), -(median if median is not None else math.inf), float(row["mean_return"]))
