"""Train on the batched tether env, keeping a run directory.

:func:`train` runs the config's algorithm (Stable-Baselines3's PPO or SAC, sb3-contrib's TQC, CrossQ or
RecurrentPPO: :mod:`agents.learning.algorithms`) on the env stack of :mod:`agents.learning.training.envs`
and keeps a run directory::

    RUN/
      run.json            config, seed, versions, git commit, command, timesteps, wall time, status
      config.yaml         the resolved TrainConfig (loadable with --config)
      evaluations.jsonl   one line per validation evaluation (also evaluations.csv)
      training_curve.png  the validation metrics against timesteps
      tensorboard/PPO_1/  TensorBoard event files (SB3 losses, rollout stats, eval/*; SAC_1/ for SAC, ...)
      checkpoints/step_<timesteps>/   model directories (resumable; with the replay buffer, off-policy)
      best_model/         the model directory with the best validation result
      model/              the final model directory

A model directory is described in :mod:`agents.learning.model_dir`.  Ctrl-C saves a checkpoint, records
the run as interrupted and returns; ``resume=CHECKPOINT`` continues the timestep count with the
saved weights, optimizer states, reward statistics and (off-policy) the learned entropy coefficient and
the replay buffer (nothing is unpickled).  ``resume=RUN`` continues
from the run directory's latest complete checkpoint (:func:`resume_target`).

Every file of the run directory is written atomically (:mod:`agents.files`), and each model
directory appears whole, so a run killed at any moment (``kill -9``) leaves checkpoints that all
load; the checkpoint with all the timesteps is written after the final model and the completed
record, so that a run that did not complete always resumes.  A resumed run first clears what a
killed write left (hidden ``.NAME.tmp-*`` entries) and drops the validation rows past its
checkpoint (it redoes them).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.errors import UserError
from agents.files import atomic_write_text, remove_partial_writes
from agents.learning.algorithms import OPTIMIZERS, is_off_policy
from agents.learning.config import TrainConfig
from agents.learning.model_dir import (
    META_FILE,
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    read_model_meta,
    read_weights,
    resolve_model_dir,
    restore_normalization,
)
from agents.learning.replay_buffer import check_replay_buffer, restore_replay_buffer
from agents.learning.training.callbacks import (
    EVAL_JSONL,
    EvalCheckpointCallback,
    TrainingProgressCallback,
    save_model,
    trim_evaluations,
)
from agents.learning.training.envs import make_interface, make_model, make_training_env
from agents.learning.training.kickstart import kickstart, kickstart_work
from agents.learning.training.record import RUN_FILE, RunRecord
from agents.plots import plot_training_curve
from agents.progress import progress_bar
from agents.runinfo import command_line

TRAINING_CURVE = "training_curve.png"
TORCH_VARIABLES = "pytorch_variables.pth"
CHECKPOINTS = "checkpoints"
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
    model: BaseAlgorithm
    vecnormalize: VecNormalize | None


def rollout_size(config: TrainConfig) -> int:
    """Timesteps between two updates, which a run trains whole: ``n_steps * n_envs`` (PPO, RecurrentPPO),
    ``train_freq * n_envs`` (SAC, TQC, CrossQ)."""
    return (config.train_freq if is_off_policy(config.algo) else config.n_steps) * config.n_envs


def rollout_words(config: TrainConfig) -> str:
    """How :func:`rollout_size` is made, in the config's words (``n_steps x n_envs``)."""
    return f"{'train_freq' if is_off_policy(config.algo) else 'n_steps'} x n_envs"


def timesteps_trained(config: TrainConfig, start: int = 0) -> int:
    """The timesteps a run to ``config.total_timesteps`` actually reaches: whole rollouts from ``start``."""
    size = rollout_size(config)
    return start + max(1, math.ceil((config.total_timesteps - start) / size)) * size


def is_run_dir(path: Path) -> bool:
    """A training run directory (not a model directory): it has a run record, a config or checkpoints."""
    path = Path(path)
    return (
        path.is_dir()
        and not (path / META_FILE).exists()
        and not (path / MODEL_FILE).exists()
        and any((path / name).exists() for name in (RUN_FILE, "config.yaml", CHECKPOINTS))
    )


def latest_checkpoint(run_dir: Path) -> tuple[Path | None, list[str]]:
    """The newest checkpoint of ``run_dir`` that resumes, and a note for each newer one it skipped."""
    notes: list[str] = []
    folder = Path(run_dir) / CHECKPOINTS
    candidates = sorted(folder.glob("step_*"), reverse=True) if folder.is_dir() else []
    for candidate in (c for c in candidates if c.is_dir()):
        try:
            resume_config(candidate)
        except UserError as exc:
            notes.append(f"skipped the incomplete checkpoint {candidate} ({exc})")
            continue
        return candidate, notes
    return None, notes


def resume_target(spec: str | Path) -> tuple[Path, list[str]]:
    """What ``resume=spec`` continues, and notes on checkpoints skipped on the way.

    A checkpoint or model directory (or its ``model.zip``) is itself; a run directory gives its
    latest complete checkpoint (UserError when it has none: the run stopped before its first).
    """
    path = Path(spec).expanduser()
    if not is_run_dir(path):
        return path, []
    checkpoint, notes = latest_checkpoint(path)
    if checkpoint is None:
        raise UserError(
            f"{path} has no complete checkpoint to resume from (the run stopped before its first one); "
            "start the run again with another --out"
        )
    return checkpoint, notes


def resume_config(checkpoint: str | Path) -> tuple[TrainConfig, Path, int]:
    """The config, model directory and timesteps stored in a checkpoint (or model) directory.

    A run directory stands for its latest complete checkpoint (:func:`resume_target`).  Everything the
    resumed run reads is checked here, before any output: the record, the weights and optimizer files, when
    the run normalized rewards ``normalization.json``, and an off-policy run's replay buffer.
    """
    model_dir = resolve_model_dir(resume_target(checkpoint)[0])
    meta = read_model_meta(model_dir)
    training = meta.get("training")
    if not isinstance(training, dict) or not isinstance(training.get("config"), dict):
        raise UserError(f"{model_dir} has no training record in its model.json: cannot resume from it")
    if meta.get("format_version") == 1 or "converted" in meta:
        raise UserError(f"{model_dir} was made by the first-round format; it can be evaluated but not resumed")
    try:
        config = TrainConfig.from_dict(training["config"])
    except ValueError as exc:
        raise UserError(f"{model_dir}: its stored config is invalid: {exc}") from None
    if meta["algorithm"] != config.algo:
        raise UserError(f"{model_dir}: its model.json says {meta['algorithm']}, its stored config {config.algo}")
    for name in ("policy", *OPTIMIZERS[config.algo]):
        read_weights(model_dir / MODEL_FILE, f"{name}.pth")  # a corrupt checkpoint fails here, before any output
    if is_off_policy(config.algo):
        if not (model_dir / REPLAY_BUFFER_FILE).exists():
            raise UserError(
                f"{model_dir} holds no replay buffer ({REPLAY_BUFFER_FILE}): a {config.algo} run resumes from a "
                "checkpoint (RUN/checkpoints/step_N, or the run directory RUN), which keeps its buffer"
            )
        check_replay_buffer(model_dir / REPLAY_BUFFER_FILE)
    if config.normalize_reward:
        # The same reading as the resumed run's, into a stand-in for its VecNormalize.
        restore_normalization(SimpleNamespace(ret_rms=SimpleNamespace()), model_dir)  # type: ignore[arg-type]
    return config, model_dir, int(training.get("timesteps", 0))


def default_run_dir_for(checkpoint_dir: Path) -> Path | None:
    """The run directory a checkpoint belongs to (``RUN/checkpoints/step_N`` or ``RUN/model``)."""
    if checkpoint_dir.parent.name == "checkpoints":
        return checkpoint_dir.parent.parent
    if checkpoint_dir.name in ("model", "best_model") and (checkpoint_dir.parent / RUN_FILE).is_file():
        return checkpoint_dir.parent
    return None


def check_run(config: TrainConfig, out_dir: Path, resume: str | Path | None, force: bool = False) -> Path | None:
    """Check a run can start (UserError if not); returns the checkpoint directory to resume."""
    reference = Path(config.kickstart_reference) / "results.json"
    if resume is None and config.kickstart == "optimal" and not reference.is_file():
        raise UserError(f"kickstart_reference: {reference} does not exist (make it with tether-rl optimal "
                        "--reference flyable on training seeds)")  # fmt: skip
    if resume is None:
        if (out_dir / RUN_FILE).exists():
            raise UserError(
                f"{out_dir} already holds a run; choose another output directory, or resume one of its checkpoints"
            )
        if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
            raise UserError(
                f"{out_dir} is not empty and holds no run; choose an empty or new directory, or pass --force"
            )
        return None
    stored, resume_dir, done = resume_config(resume)
    diffs = sorted(k for k, v in config.to_dict().items() if k not in RESUMABLE_CHANGES and stored.to_dict()[k] != v)
    if diffs:
        raise UserError(
            f"cannot change {diffs} when resuming from {resume_dir}; only {sorted(RESUMABLE_CHANGES)} may change"
        )
    if config.total_timesteps <= done:
        raise UserError(
            f"the checkpoint {resume_dir} already has {done} timesteps; ask for more total timesteps than that"
        )
    return resume_dir


def _resumed_model(config: TrainConfig, env: object, resume_dir: Path, vecnorm: VecNormalize | None,
                   tb_dir: str) -> BaseAlgorithm:  # fmt: skip
    """A model with the checkpoint's weights, optimizer states, learned entropy coefficient (off-policy),
    timestep count, reward statistics and replay buffer (off-policy)."""
    model = make_model(config, env, tb_dir)  # type: ignore[arg-type]
    zip_path = resume_dir / MODEL_FILE
    # Every state dict the zip holds; SB3 checks they are exactly the model's (exact_match).
    states: Any = {name: read_weights(zip_path, f"{name}.pth") for name in saved_state_names(zip_path)}
    try:
        model.set_parameters(states, exact_match=True, device="cpu")
    except (ValueError, RuntimeError) as exc:
        raise UserError(
            f"cannot resume from {resume_dir}: its weights do not fit this {config.algo} model ({exc})"
        ) from None
    _restore_torch_variables(model, zip_path)
    meta = read_model_meta(resume_dir)
    model.num_timesteps = int(meta["training"]["timesteps"])
    if vecnorm is not None:
        restore_normalization(vecnorm, resume_dir)
    if is_off_policy(config.algo):
        restore_replay_buffer(model.replay_buffer, resume_dir / REPLAY_BUFFER_FILE)  # type: ignore[attr-defined]
    # New initial conditions for the continued run, still a function of the seed.
    model.set_random_seed(int(np.random.SeedSequence([config.seed, model.num_timesteps]).generate_state(1)[0]))
    return model


def saved_state_names(zip_path: Path) -> list[str]:
    """The state dicts an SB3 zip holds (``policy``, ``policy.optimizer``, ``actor.optimizer``, ...)."""
    with zipfile.ZipFile(zip_path) as archive:
        members = archive.namelist()
    return [m[: -len(".pth")] for m in members if m.endswith(".pth") and m != TORCH_VARIABLES]


def _restore_torch_variables(model: BaseAlgorithm, zip_path: Path) -> None:
    """The tensors SB3 saves outside the state dicts (the off-policy ``log_ent_coef``), copied in place."""
    with zipfile.ZipFile(zip_path) as archive:
        if TORCH_VARIABLES not in archive.namelist():
            return
    for name, value in read_weights(zip_path, TORCH_VARIABLES).items():
        target = getattr(model, str(name), None)
        if not isinstance(target, torch.Tensor) or target.shape != value.shape:
            raise UserError(f"cannot resume from {zip_path}: its {name} does not fit this model")
        with torch.no_grad():
            target.copy_(value)


def train(
    config: TrainConfig,
    out_dir: str | Path,
    resume: str | Path | None = None,
    progress: bool = True,
    command: Sequence[str] | str | None = None,
    callbacks: Sequence[BaseCallback] = (),
    force: bool = False,
) -> TrainResult:
    """Train the config's algorithm with ``config``, writing the run directory ``out_dir``.

    ``resume``: a checkpoint (or model) directory, or its ``model.zip``: training continues to
    ``config.total_timesteps`` (the count is not reset).  The config may differ from the
    checkpoint's only in :data:`RESUMABLE_CHANGES`.  ``command`` is recorded in ``run.json``
    (default: ``sys.argv``).  Ctrl-C saves a checkpoint and returns with ``interrupted=True``.
    """
    out_dir = Path(out_dir)
    resume_dir = check_run(config, out_dir, resume, force)
    out_dir.mkdir(parents=True, exist_ok=True)
    for folder in (out_dir, out_dir / CHECKPOINTS):
        remove_partial_writes(folder)  # what a killed run's writes left (a model directory half-replaced: put back)
    if resume_dir is not None:
        trim_evaluations(out_dir, int(read_model_meta(resume_dir)["training"]["timesteps"]))
    atomic_write_text(out_dir / "config.yaml", config.to_yaml())
    run = RunRecord(out_dir, config, command if isinstance(command, str) else command_line(command), resume_dir)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    env = make_training_env(config)
    vecnorm = env if isinstance(env, VecNormalize) else None
    tb_dir = str(out_dir / "tensorboard")
    try:
        if resume_dir is not None:
            model = _resumed_model(config, env, resume_dir, vecnorm, tb_dir)
            run.segment["timesteps_start"] = int(model.num_timesteps)
        else:
            model = make_model(config, env, tb_dir)
            if config.kickstart != "none":
                run.kickstart = _kickstart(model, env, config, progress, run)
        cb = EvalCheckpointCallback(run, vecnorm, progress)
        bar = TrainingProgressCallback(timesteps_trained(config, int(model.num_timesteps))) if progress else None
        run.record(model.num_timesteps, "running")
        interrupted = _learn(model, CallbackList([cb, *([bar] if bar else []), *callbacks]), config, resume_dir, bar)
        model_dir, checkpoint = _close_run(run, cb, model, vecnorm, interrupted)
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


def _kickstart(model: BaseAlgorithm, env: VecEnv, config: TrainConfig, progress: bool,
               run: RunRecord) -> dict[str, object]:  # fmt: skip
    """The kickstart (with its progress bar), as the run records it."""
    bar, update = progress_bar(progress, kickstart_work(config.kickstart_steps, config.kickstart_epochs), "kickstart",
                               unit="it", unit_scale=False)  # fmt: skip
    try:
        record = kickstart(model, env, make_interface(config), config.kickstart, config.kickstart_steps,
                           config.kickstart_epochs, config.seed, progress=update,
                           reference=config.kickstart_reference or None)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    return {**record.to_dict(), "wall_time_s": round(run.elapsed(), 3)}


def _learn(model: BaseAlgorithm, callbacks: CallbackList, config: TrainConfig, resume_dir: Path | None,
           bar: TrainingProgressCallback | None) -> bool:  # fmt: skip
    """Train to the config's timesteps; True if Ctrl-C stopped it."""
    try:
        model.learn(
            total_timesteps=config.total_timesteps - model.num_timesteps,
            callback=callbacks,
            reset_num_timesteps=resume_dir is None,
            tb_log_name=config.algo,
            progress_bar=False,
        )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        return True
    return False


def _close_run(run: RunRecord, cb: EvalCheckpointCallback, model: BaseAlgorithm, vecnorm: VecNormalize | None,
               interrupted: bool) -> tuple[Path | None, Path | None]:  # fmt: skip
    """Final evaluation and model (or the Ctrl-C checkpoint); returns (model dir, latest checkpoint)."""
    model_dir: Path | None = None
    checkpoint: Path | None
    if interrupted:
        checkpoint = cb.checkpoint(kind="interrupted")
        run.record(model.num_timesteps, "interrupted")
    else:
        if run.config.eval_every > 0 and cb.last_eval_step != model.num_timesteps:
            cb.evaluate()
            model.logger.dump(model.num_timesteps)  # learn() has returned: write the eval scalars now
        model_dir = save_model(run, run.dir / "model", model, vecnorm, "final")
        run.record(model.num_timesteps, "completed")
        if run.config.checkpoint_every > 0 and model.num_timesteps >= cb.next_checkpoint:
            cb.checkpoint()  # the one the callback leaves for last (see EvalCheckpointCallback._on_step)
        checkpoint = cb.last_checkpoint
    if model.logger is not None:
        model.logger.close()
    return model_dir, checkpoint


def policy_params_snapshot(model: BaseAlgorithm) -> dict[str, np.ndarray]:
    """The policy's weights as numpy arrays (for reproducibility checks)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in model.policy.state_dict().items()}


__all__ = [
    "RESUMABLE_CHANGES", "TRAINING_CURVE", "TrainResult", "check_run", "latest_checkpoint", "resume_config",
    "resume_target", "train",
]  # fmt: skip
