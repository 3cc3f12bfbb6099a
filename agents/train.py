"""Train PPO on the batched tether environment.

:func:`train` runs Stable-Baselines3's PPO on :class:`~agents.sb3_vec_env.TetherSB3VecEnv`
(every sub-env stepped in one compiled call), wrapped by ``VecNormalize`` as
the config asks, and keeps a run directory::

    RUN/
      run.json            config, seed, versions, git commit, command, timesteps, wall time, status
      config.yaml         the resolved TrainConfig (loadable with --config)
      evaluations.jsonl   one line per validation evaluation (also evaluations.csv)
      training_curve.png  the validation metrics against timesteps
      tensorboard/PPO_1/  TensorBoard event files (SB3 losses, rollout stats, eval/*)
      checkpoints/step_<timesteps>/   model directories (resumable)
      best_model/         the model directory with the best validation result
      model/              the final model directory

A model directory is ``model.zip`` + ``vecnormalize.pkl`` + ``model.json``
(see :mod:`agents.policies`).  Ctrl-C saves a checkpoint, records the run as
interrupted and returns; ``resume=CHECKPOINT`` continues the timestep count
with the saved normalization statistics.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ProgressBarCallback
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.config import TrainConfig
from agents.evaluation import evaluate_policy
from agents.plots import plot_training_curve
from agents.policies import (
    MODEL_FILE,
    VECNORMALIZE_FILE,
    LearnedPolicy,
    load_vecnormalize,
    model_metadata,
    read_model_meta,
    save_model_dir,
)
from agents.runinfo import command_line, git_commit, library_versions, now_iso, package_version
from agents.sb3_vec_env import TetherSB3VecEnv

RUN_FILE = "run.json"
EVAL_JSONL = "evaluations.jsonl"
EVAL_CSV = "evaluations.csv"
TRAINING_CURVE = "training_curve.png"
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
#: Config fields that may change when resuming (the rest fix the model and its env).
RESUMABLE_CHANGES = frozenset({"total_timesteps", "eval_every", "checkpoint_every", "torch_threads", "eval_episodes"})


@dataclass
class TrainResult:
    """What a call to :func:`train` produced."""

    run_dir: Path
    timesteps: int
    """Timesteps done (the model's ``num_timesteps``)."""
    interrupted: bool
    wall_time_s: float
    """Wall time of this call."""
    model_dir: Path | None
    """Final model directory (None when interrupted)."""
    checkpoint_dir: Path | None
    """Latest checkpoint (the Ctrl-C one when interrupted)."""
    best_model_dir: Path | None
    model: PPO
    vecnormalize: VecNormalize | None


# -- building blocks ---------------------------------------------------------------------------


def make_training_env(config: TrainConfig) -> VecEnv:
    """The batched SB3 env of the config, wrapped by VecNormalize if it normalizes anything."""
    venv: VecEnv = TetherSB3VecEnv(
        config.n_envs,
        params=config.params(),
        scenario=config.scenario,
        reward=config.reward_config(),
        action_map=config.action_map,
        obs_features=config.obs_features,
        shaping=config.shaping,
        gamma=config.gamma,
        base_policy=config.base_policy,
        residual_scale=config.residual_scale,
        violation_penalty=config.violation_penalty,
        action_repeat=config.action_repeat,
        roll_cost=config.roll_cost,
        pitch_cost=config.pitch_cost,
    )
    return wrap_normalization(venv, config)


def wrap_normalization(venv: VecEnv, config: TrainConfig) -> VecEnv:
    """VecNormalize as the config asks (or ``venv`` itself when it normalizes nothing)."""
    if not (config.normalize_obs or config.normalize_reward):
        return venv
    return VecNormalize(
        venv,
        norm_obs=config.normalize_obs,
        norm_reward=config.normalize_reward,
        gamma=config.gamma,
        clip_obs=10.0,
        clip_reward=config.clip_reward,
    )


def make_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None) -> PPO:
    """A fresh PPO model with the config's hyperparameters, on the CPU."""
    arch = list(config.net_arch)
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=config.learning_rate,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        clip_range=config.clip_range,
        ent_coef=config.ent_coef,
        vf_coef=config.vf_coef,
        max_grad_norm=config.max_grad_norm,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}, "log_std_init": config.log_std_init},
        tensorboard_log=tensorboard_log,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def _find_vecnormalize(env: VecEnv) -> VecNormalize | None:
    return env if isinstance(env, VecNormalize) else None


class _Run:
    """The run directory and its record (``run.json``)."""

    def __init__(self, run_dir: Path, config: TrainConfig, command: str, resume_from: Path | None) -> None:
        self.dir = run_dir
        self.config = config
        self.start = time.perf_counter()
        self.segment: dict[str, Any] = {
            "started_at": now_iso(),
            "finished_at": None,
            "command": command,
            "resumed_from": str(resume_from) if resume_from is not None else None,
            "timesteps_start": 0,
            "timesteps_end": 0,
            "wall_time_s": 0.0,
            "status": "running",
        }
        previous = self._read()
        self.segments: list[dict[str, Any]] = list(previous.get("segments", [])) if previous else []
        self.best: dict[str, Any] | None = previous.get("best_eval") if previous else None
        self.last_eval: dict[str, Any] | None = previous.get("last_eval") if previous else None
        self.commit = git_commit()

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
            "package_version": package_version(),
            "git_commit": self.commit["commit"],
            "git_dirty": self.commit["dirty"],
            "command": self.segment["command"],
            "libraries": library_versions(),
            "config": self.config.to_dict(),
            "best_eval": self.best,
            "last_eval": self.last_eval,
            "segments": segments,
        }
        tmp = self.dir / (RUN_FILE + ".tmp")
        tmp.write_text(json.dumps(data, indent=2) + "\n")
        tmp.replace(self.dir / RUN_FILE)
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


def _save(run: _Run, path: Path, model: BaseAlgorithm, vecnorm: VecNormalize | None, kind: str) -> Path:
    config = run.config
    meta = model_metadata(
        action_map=config.action_map,
        obs_features=config.obs_features,
        base_policy=config.base_policy,
        residual_scale=config.residual_scale,
        action_repeat=config.action_repeat,
        params=config.params(),
        reward=config.reward_config(),
        scenario=config.scenario,
        normalize_obs=config.normalize_obs,
        normalize_reward=config.normalize_reward,
        training=run.training_record(model.num_timesteps, kind),
    )
    return save_model_dir(path, model, vecnorm, meta)


def _eval_key(summary: dict[str, Any]) -> tuple[float, float, float]:
    """Sort key of a validation result: success rate, then shorter median capture, then return."""
    median = summary["capture_time_orbits"]["median"]
    return (summary["success_rate"], -(median if median is not None else math.inf), summary["mean_return"])


class _Callback(BaseCallback):
    """Validation every ``eval_every`` and checkpoints every ``checkpoint_every`` timesteps."""

    def __init__(self, run: _Run, vecnorm: VecNormalize | None) -> None:
        super().__init__(verbose=0)
        self.run = run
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
        if n >= self.next_checkpoint:
            self.checkpoint()
            while self.next_checkpoint <= n:
                self.next_checkpoint += self.config.checkpoint_every
        return True

    def checkpoint(self, kind: str = "checkpoint") -> Path:
        # The model's count, not the callback's copy: after Ctrl-C the latter can lag one step.
        steps = int(self.model.num_timesteps)
        path = self.run.dir / "checkpoints" / f"step_{steps:010d}"
        self.last_checkpoint = _save(self.run, path, self.model, self.vecnorm, kind)
        self.run.record(steps)
        return path

    def evaluate(self) -> dict[str, Any]:
        config = self.config
        policy = LearnedPolicy(
            self.model,
            config.params(),
            config.action_map,
            self.vecnorm,
            obs_features=config.obs_features,
            base_policy=config.base_policy,
            residual_scale=config.residual_scale,
            action_repeat=config.action_repeat,
        )
        result = evaluate_policy(
            policy,
            n_episodes=config.eval_episodes,
            seed=config.eval_seed,
            scenario=config.scenario,
            params=config.params(),
            reward=config.reward_config(),
            policy_name="validation",
            batch_size=max(config.eval_episodes, 1),
        )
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
        with (self.run.dir / EVAL_JSONL).open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        csv_path = self.run.dir / EVAL_CSV
        new = not csv_path.exists()
        with csv_path.open("a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=EVAL_CSV_FIELDS)
            if new:
                writer.writeheader()
            writer.writerow({k: ("" if row[k] is None else row[k]) for k in EVAL_CSV_FIELDS})
        nan = float("nan")
        self.logger.record("eval/success_rate", row["success_rate"])
        self.logger.record("eval/capture_time_median_orbits", nan if capture["median"] is None else capture["median"])
        self.logger.record("eval/mean_return", row["mean_return"])
        self.logger.record("eval/tension_violations", row["tension_violations"])
        self.logger.record("eval/terminations", row["terminations"])
        self.run.last_eval = row
        if self.run.best is None or _eval_key(summary) > _row_key(self.run.best):
            self.run.best = row
            self.best_dir = _save(self.run, self.run.dir / "best_model", self.model, self.vecnorm, "best")
        self.last_eval_step = int(self.num_timesteps)
        self.run.record(self.num_timesteps)
        return row


def _row_key(row: dict[str, Any]) -> tuple[float, float, float]:
    median = row.get("capture_time_median_orbits")
    return (float(row["success_rate"]), -(median if median is not None else math.inf), float(row["mean_return"]))


# -- entry point ------------------------------------------------------------------------------


def resume_config(checkpoint: str | Path) -> tuple[TrainConfig, Path, int]:
    """The config, model directory and timesteps stored in a checkpoint (or model) directory."""
    from agents.errors import UserError
    from agents.policies import resolve_model_dir

    model_dir = resolve_model_dir(checkpoint)
    meta = read_model_meta(model_dir)
    training = meta.get("training")
    if not isinstance(training, dict) or not isinstance(training.get("config"), dict):
        raise UserError(f"{model_dir} has no training record in its model.json: cannot resume from it")
    try:
        config = TrainConfig.from_dict(training["config"])
    except ValueError as exc:
        raise UserError(f"{model_dir}: its stored config is invalid: {exc}") from None
    return config, model_dir, int(training.get("timesteps", 0))


def default_run_dir_for(checkpoint_dir: Path) -> Path | None:
    """The run directory a checkpoint belongs to (``RUN/checkpoints/step_N`` or ``RUN/model``)."""
    if checkpoint_dir.parent.name == "checkpoints":
        return checkpoint_dir.parent.parent
    if checkpoint_dir.name in ("model", "best_model") and (checkpoint_dir.parent / RUN_FILE).is_file():
        return checkpoint_dir.parent
    return None


def check_run(config: TrainConfig, out_dir: Path, resume: str | Path | None) -> Path | None:
    """Check a run can start (ValueError/UserError if not); returns the checkpoint directory to resume."""
    if resume is None:
        if (out_dir / RUN_FILE).exists():
            raise ValueError(
                f"{out_dir} already holds a run; choose another output directory, or resume one of its checkpoints"
            )
        if out_dir.exists() and not out_dir.is_dir():
            raise ValueError(f"{out_dir} exists and is not a directory")
        return None
    stored, resume_dir, done = resume_config(resume)
    diffs = sorted(k for k, v in config.to_dict().items() if k not in RESUMABLE_CHANGES and stored.to_dict()[k] != v)
    if diffs:
        raise ValueError(
            f"cannot change {diffs} when resuming from {resume_dir}; only {sorted(RESUMABLE_CHANGES)} may change"
        )
    if config.total_timesteps <= done:
        raise ValueError(
            f"the checkpoint {resume_dir} already has {done} timesteps; ask for more total timesteps than that"
        )
    return resume_dir


def train(
    config: TrainConfig,
    out_dir: str | Path,
    resume: str | Path | None = None,
    progress: bool = True,
    command: Sequence[str] | str | None = None,
    callbacks: Sequence[BaseCallback] = (),
) -> TrainResult:
    """Train PPO with ``config``, writing the run directory ``out_dir``.

    ``resume``: a checkpoint (or model) directory, or its ``model.zip``: the
    model, optimizer and VecNormalize statistics are loaded and training
    continues to ``config.total_timesteps`` (the count is not reset).  The
    config may differ from the checkpoint's only in
    :data:`RESUMABLE_CHANGES`.  ``command`` is recorded in ``run.json``
    (default: ``sys.argv``).  Ctrl-C saves a checkpoint and returns with
    ``interrupted=True``.
    """
    out_dir = Path(out_dir)
    resume_dir = check_run(config, out_dir, resume)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.yaml").write_text(config.to_yaml())
    cmd = command if isinstance(command, str) else command_line(command)
    run = _Run(out_dir, config, cmd, resume_dir)

    previous_threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    env = make_training_env(config)
    vecnorm = _find_vecnormalize(env)
    tb_dir = str(out_dir / "tensorboard")
    try:
        if resume_dir is not None:
            if vecnorm is not None:
                saved = load_vecnormalize(resume_dir / VECNORMALIZE_FILE)
                # An unpickled VecNormalize has no venv: read its statistics from __dict__
                # (obs_rms exists only when it normalized observations).
                for attr in ("obs_rms", "ret_rms"):
                    if attr in saved.__dict__:
                        setattr(vecnorm, attr, saved.__dict__[attr])
            model = PPO.load(resume_dir / MODEL_FILE, env=env, device="cpu")
            model.tensorboard_log = tb_dir
            # New initial conditions for the continued run, still a function of the seed.
            model.set_random_seed(int(np.random.SeedSequence([config.seed, model.num_timesteps]).generate_state(1)[0]))
            run.segment["timesteps_start"] = int(model.num_timesteps)
        else:
            model = make_model(config, env, tb_dir)
        cb = _Callback(run, vecnorm)
        bar = ProgressBarCallback() if progress else None
        cb_list = CallbackList([cb, *([bar] if bar else []), *callbacks])
        remaining = config.total_timesteps - model.num_timesteps
        run.record(model.num_timesteps, "running")
        interrupted = False
        try:
            model.learn(
                total_timesteps=remaining,
                callback=cb_list,
                reset_num_timesteps=resume_dir is None,
                tb_log_name="PPO",
                progress_bar=False,
            )
        except KeyboardInterrupt:
            interrupted = True
            if bar is not None and hasattr(bar, "pbar"):
                bar.pbar.close()
        model_dir: Path | None = None
        checkpoint: Path | None
        if interrupted:
            checkpoint = cb.checkpoint(kind="interrupted")
            run.record(model.num_timesteps, "interrupted")
        else:
            if config.eval_every > 0 and cb.last_eval_step != model.num_timesteps:
                cb.evaluate()
                model.logger.dump(model.num_timesteps)  # learn() has returned: write the eval scalars now
            model_dir = _save(run, out_dir / "model", model, vecnorm, "final")
            checkpoint = cb.last_checkpoint
            run.record(model.num_timesteps, "completed")
        if model.logger is not None:
            model.logger.close()
        plot_training_curve(out_dir / EVAL_JSONL, out_dir / TRAINING_CURVE)
    finally:
        torch.set_num_threads(previous_threads)
        env.close()
    return TrainResult(
        run_dir=out_dir,
        timesteps=int(model.num_timesteps),
        interrupted=interrupted,
        wall_time_s=run.elapsed(),
        model_dir=model_dir,
        checkpoint_dir=checkpoint,
        best_model_dir=cb.best_dir,
        model=model,
        vecnormalize=vecnorm,
    )


def policy_params_snapshot(model: PPO) -> dict[str, np.ndarray]:
    """The policy's weights as numpy arrays (for reproducibility checks)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in model.policy.state_dict().items()}
