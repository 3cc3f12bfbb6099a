"""``tether-rl train``: PPO (or ``--algo`` SAC, TQC, CrossQ, RecurrentPPO) with its shipped config, a user's
config laid over it, or a resumed checkpoint."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import (
    CONCURRENT,
    EPISODES,
    MAX_SEED,
    MAX_SWEEP_SEEDS,
    N_ENVS,
    SEED,
    TIMESTEPS,
)
from agents.app.commands.common import single_thread_torch
from agents.errors import UserError
from agents.files import check_output_dir

DEFAULT_BENCHMARK_EPISODES = 1000
SWEEP_ONLY = (("--address", "address"), ("--max-concurrent", "max_concurrent"),
              ("--benchmark-episodes", "benchmark_episodes"))  # fmt: skip
"""The options that only a ``--seeds`` sweep uses, as (flag, attribute)."""


def _config(args: argparse.Namespace) -> tuple[Any, Path]:
    """The run's TrainConfig and run directory, from ``--config`` or ``--resume`` and the overrides."""
    from agents.learning.config import DEFAULT_CONFIG_PATH, SHIPPED_CONFIGS, run_config
    from agents.learning.training import default_run_dir_for, resume_config
    from agents.learning.training.train import resume_target

    if args.resume is not None:
        clashes = [flag for flag, value in (("--config", args.config), ("--algo", args.algo), ("--seed", args.seed),
                                            ("--n-envs", args.n_envs)) if value is not None]  # fmt: skip
        if clashes:
            raise UserError(
                f"{', '.join(clashes)} cannot be combined with --resume: the checkpoint's config is used "
                "(only --timesteps and --out may change)"
            )
        args.resume, notes = resume_target(args.resume)  # a run directory: its latest complete checkpoint
        for note in notes:
            print(f"tether-rl: note: {note}", file=sys.stderr)
        config, ckpt_dir, _ = resume_config(args.resume)
        out = args.out or default_run_dir_for(ckpt_dir)
        if out is None:
            raise UserError(f"cannot tell which run {ckpt_dir} belongs to; pass --out DIR for the continued run")
    else:
        try:
            config = run_config(args.config, args.algo)
        except ValueError as exc:
            shipped = DEFAULT_CONFIG_PATH.parent / SHIPPED_CONFIGS.get(args.algo or "PPO", DEFAULT_CONFIG_PATH.name)
            where = "" if args.config is not None else f" ({shipped})"
            raise UserError(f"{exc}{where}") from None
        out = args.out or Path("runs") / time.strftime(f"{config.algo.lower()}-%Y%m%d-%H%M%S")
    changes = {
        key: value
        for key, value in (("total_timesteps", args.timesteps), ("seed", args.seed), ("n_envs", args.n_envs))
        if value is not None
    }
    try:
        config = config.replace(**changes) if changes else config
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return config, Path(out)


def _check_resume_files(config: Any, resume_dir: Path | None) -> None:
    """Read the checkpoint's reward statistics now, so that a missing or broken file fails before any output."""
    if resume_dir is None or not config.normalize_reward:
        return
    from types import SimpleNamespace

    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from agents.learning.model_dir import restore_normalization

    restore_normalization(SimpleNamespace(ret_rms=RunningMeanStd(shape=())), resume_dir)  # type: ignore[arg-type]


def cmd_train(args: argparse.Namespace) -> int:
    if args.seeds is not None:
        return _cmd_seeds(args)
    given = [flag for flag, name in SWEEP_ONLY if getattr(args, name) is not None]
    if given:
        raise UserError(f"{', '.join(given)} {'needs' if len(given) == 1 else 'need'} --seeds (a sweep on Ray Tune)")
    from agents.learning.training import check_run, train  # torch and SB3: after the checks of the options
    from agents.learning.training.train import rollout_size, rollout_words, timesteps_trained

    config, out = _config(args)
    check_output_dir(out)
    resume_dir = check_run(config, out, args.resume, force=args.force)
    _check_resume_files(config, resume_dir)
    start = 0 if resume_dir is None else int(_done(resume_dir))
    reached = timesteps_trained(config, start)
    rounding = (
        ""
        if reached == config.total_timesteps
        else f" (asked {config.total_timesteps:,}; rounded up to whole rollouts of {rollout_words(config)} = "
        f"{rollout_size(config):,})"
    )
    print(
        f"training {config.algo} to {reached:,} timesteps{rounding} on {config.n_envs} envs "
        f"(scenario {config.scenario!r}, seed {config.seed}) -> {out}",
        file=sys.stderr,
    )
    result = train(config, out, resume=args.resume, progress=not args.no_progress, command=args.argv, force=args.force)
    if result.interrupted:
        print(
            f"tether-rl: interrupted at {result.timesteps:,} timesteps; checkpoint saved to {result.checkpoint_dir}; "
            f"continue with: tether-rl train --resume {result.checkpoint_dir}",
            file=sys.stderr,
        )
        return 130
    best = f"; best validation model: {result.best_model_dir}" if result.best_model_dir else ""
    print(
        f"trained {result.timesteps:,} timesteps in {result.wall_time_s:.1f} s; model: {result.model_dir}{best}; "
        f"record: {out / 'run.json'}"
    )
    print(f"evaluate it with: tether-rl evaluate --policy {result.model_dir}")
    return 0


def _cmd_seeds(args: argparse.Namespace) -> int:
    """``train --seeds``: one run per seed on Ray Tune, then each on the benchmark and the rliable aggregate."""
    from agents.learning.seeds_report import report_seeds
    from agents.learning.sweep import parse_seeds, run_seeds
    from agents.runinfo import command_line

    if args.resume is not None or args.seed is not None:
        raise UserError("--seeds cannot be combined with --seed or --resume (rerun the same command to resume)")
    try:
        seeds = parse_seeds(_check_seed_ranges(args.seeds))
    except ValueError as exc:
        raise UserError(f"--seeds: {exc}") from None
    if args.out is None:
        raise UserError("--seeds needs --out DIR (one run directory per seed goes below it)")
    config, out = _config(args)
    check_output_dir(out)

    def say(line: str) -> None:
        print(f"tether-rl: {line}", file=sys.stderr)

    records = run_seeds(
        config,
        seeds,
        out,
        address=args.address,
        max_concurrent=args.max_concurrent,
        command=command_line(args.argv),
        say=say,
    )
    say(f"trained seeds {', '.join(str(s) for s in records)}; benchmarking each seed's validation-best model")
    single_thread_torch()  # one process evaluates; torch's own threads only contend with it
    episodes = DEFAULT_BENCHMARK_EPISODES if args.benchmark_episodes is None else args.benchmark_episodes
    data = report_seeds(out, seeds, episodes=episodes, params=config.params(), sensing=config.sensing(), say=say)
    from agents.learning.seeds_report import seeds_markdown

    print(seeds_markdown(data))
    print(f"wrote {out / 'seeds.json'}, {out / 'seeds.md'}, {out / 'learning_curves.png'}")
    return 0


def _check_seed_ranges(text: str) -> str:
    """``text`` if its seeds are at most :data:`MAX_SWEEP_SEEDS` and each within numpy's range (ValueError if not),
    counted before the list is built, so that ``0-1000000000`` is refused without building it."""
    import re

    count = 0
    for part in text.split(","):
        match = re.fullmatch(r"\s*(\d+)(?:-(\d+))?\s*", part)
        if match is None:
            continue  # parse_seeds names the malformed part
        first, last = int(match.group(1)), int(match.group(2) or match.group(1))
        if max(first, last) > MAX_SEED:
            raise ValueError(f"seed {max(first, last)} is above {MAX_SEED:,} (the range of numpy seeds)")
        count += max(0, last - first + 1)
    if count > MAX_SWEEP_SEEDS:
        raise ValueError(f"{count:,} seeds; at most {MAX_SWEEP_SEEDS} in one sweep (each is a whole training run)")
    return text


def _done(resume_dir: Path) -> int:
    from agents.learning.model_dir import read_model_meta

    return int(read_model_meta(resume_dir)["training"]["timesteps"])


def _algo(text: str) -> str:
    """An argparse type: an algorithm name of any case, as TrainConfig spells it."""
    from agents.learning.algorithms import canonical_algo

    try:
        return canonical_algo(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub: Any) -> None:
    """Add ``train`` to the ``tether-rl`` subparsers."""
    from agents.learning.algorithms import ALGOS
    from agents.learning.config import DEFAULT_CONFIG_PATH, SHIPPED_CONFIGS, TrainConfig  # defaults: the PPO file

    shipped = "the shipped config's"
    tr = sub.add_parser(
        "train",
        help="train PPO, SAC, TQC, CrossQ or RecurrentPPO (the defaults reproduce the shipped PPO model)",
        description="Train on the batched tether env. With no options this trains PPO with the shipped "
        "config (agents/configs/ppo_default.yaml), which produced agents/models/ppo_default/; --algo NAME "
        "trains NAME with its own shipped config (agents/configs/sac.yaml, ...). A run trains whole rollouts: "
        "n_steps x n_envs timesteps for PPO and RecurrentPPO (16,384 with the shipped config), train_freq x "
        "n_envs for SAC, TQC and CrossQ: it stops at the first multiple of that at or above --timesteps.",
    )
    tr.add_argument(
        "--config", type=Path, default=None,
        help="YAML config laid over the shipped config of its algorithm (its algo key, or --algo; default: "
        f"the shipped {DEFAULT_CONFIG_PATH.name})",
    )  # fmt: skip
    tr.add_argument(
        "--algo", type=_algo, default=None, metavar="NAME",
        help=f"the algorithm, one of {', '.join(ALGOS)} (any case; it overrides the config's algo key; "
        f"default: the config's, PPO for the shipped one); without --config, its shipped config "
        f"({', '.join(SHIPPED_CONFIGS.values())})",
    )  # fmt: skip
    tr.add_argument(
        "--timesteps", type=TIMESTEPS, default=None,
        help="total timesteps, rounded up to whole rollouts (n_steps x n_envs; train_freq x n_envs off-policy) "
        "(default: the config's; "
        f"{shipped} {TrainConfig.total_timesteps:,}; {TIMESTEPS.help})",
    )  # fmt: skip
    tr.add_argument(
        "--seed", type=SEED, default=None,
        help=f"seed (default: the config's; {shipped} {TrainConfig.seed}; {SEED.help})",
    )  # fmt: skip
    tr.add_argument(
        "--n-envs", type=N_ENVS, default=None,
        help=f"parallel sub-envs (default: the config's; {shipped} {TrainConfig.n_envs}; {N_ENVS.help})",
    )  # fmt: skip
    tr.add_argument("--out", type=Path, default=None, help="run directory (default runs/<algo>-<date>-<time>)")
    tr.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no run")
    tr.add_argument(
        "--resume", type=Path, default=None, metavar="CHECKPOINT",
        help="continue from a checkpoint directory (RUN/checkpoints/step_N), a model directory, or a run "
        "directory RUN (its latest complete checkpoint)",
    )  # fmt: skip
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.add_argument(
        "--seeds", default=None, metavar="LIST",
        help="train once per seed (e.g. 0-4 or 0,3,7) on Ray Tune, then report each on the benchmark and the "
        f"aggregate over seeds (rliable); needs --out; the same command resumes an interrupted sweep (at most "
        f"{MAX_SWEEP_SEEDS} seeds: each is a whole training run)",
    )  # fmt: skip
    tr.add_argument("--address", default=None, help="with --seeds: a Ray cluster address (default: this machine)")
    tr.add_argument(
        "--max-concurrent", type=CONCURRENT, default=None,
        help=f"with --seeds: seeds trained at a time (default: one per CPU; {CONCURRENT.help})",
    )  # fmt: skip
    tr.add_argument(
        "--benchmark-episodes", type=EPISODES, default=None,
        help=f"with --seeds: benchmark episodes per seed (default {DEFAULT_BENCHMARK_EPISODES}; {EPISODES.help})",
    )  # fmt: skip
    tr.set_defaults(func=cmd_train)
