"""The ``train``, ``evaluate`` and ``benchmark`` subcommands of ``tether-rl``.

:func:`add_commands` registers them on the main parser's subparsers
(:mod:`agents.cli`).  Mistakes a user can make raise
:class:`~agents.errors.UserError`, which the command line prints as one line
(exit status 2); Ctrl-C writes what is finished and exits with status 130.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

from agents.errors import UserError

DEFAULT_EVAL_EPISODES = 100


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


# -- argument types ----------------------------------------------------------------------------


def _number(text: str) -> float:
    try:
        value = float(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 ('1000', '1e3' and '1_000' are accepted)."""
    value = _number(text)
    if not value.is_integer() or value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return int(value)


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    value = _number(text)
    if not value.is_integer() or value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return int(value)


def env_override(text: str) -> tuple[str, float]:
    """``NAME=VALUE``: a TetherParams field and its value."""
    from dataclasses import fields

    from tether_env import TetherParams

    name, sep, value = text.partition("=")
    names = [f.name for f in fields(TetherParams)]
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name not in names:
        raise argparse.ArgumentTypeError(f"unknown env parameter {name!r}; choose from {', '.join(names)}")
    return name, _number(value)


def _scenario_names() -> list[str]:
    from tether_env import SCENARIOS

    return sorted(SCENARIOS)


def _params(overrides: list[tuple[str, float]] | None) -> Any:
    from agents.config import env_params

    try:
        return env_params(dict(overrides or []))
    except ValueError as exc:
        raise UserError(f"--env: {exc}") from None


def _check_scenario(name: str, params: Any) -> None:
    from tether_env import get_scenario

    try:
        get_scenario(name).check_fits(params)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _set_threads() -> None:
    import torch

    torch.set_num_threads(1)  # the small MLP runs fastest on one thread (and others share the cores)


# -- train -------------------------------------------------------------------------------------


def cmd_train(args: argparse.Namespace) -> int:
    from agents.config import DEFAULT_CONFIG_PATH, default_config, load_config
    from agents.train import check_run, default_run_dir_for, resume_config, train

    if args.resume is not None:
        clashes = [flag for flag, value in (("--config", args.config), ("--seed", args.seed),
                                            ("--n-envs", args.n_envs)) if value is not None]  # fmt: skip
        if clashes:
            raise UserError(
                f"{', '.join(clashes)} cannot be combined with --resume: the checkpoint's config is used "
                "(only --timesteps and --out may change)"
            )
        try:
            config, ckpt_dir, _ = resume_config(args.resume)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        out = args.out or default_run_dir_for(ckpt_dir)
        if out is None:
            raise UserError(f"cannot tell which run {ckpt_dir} belongs to; pass --out DIR for the continued run")
    else:
        try:
            config = default_config() if args.config is None else load_config(args.config, base=default_config())
        except ValueError as exc:
            where = "" if args.config is not None else f" ({DEFAULT_CONFIG_PATH})"
            raise UserError(f"{exc}{where}") from None
        out = args.out or Path("runs") / time.strftime("ppo-%Y%m%d-%H%M%S")
    changes: dict[str, Any] = {}
    if args.timesteps is not None:
        changes["total_timesteps"] = args.timesteps
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.n_envs is not None:
        changes["n_envs"] = args.n_envs
    try:
        config = config.replace(**changes) if changes else config
        check_run(config, Path(out), args.resume)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    print(
        f"training PPO for {config.total_timesteps:,} timesteps on {config.n_envs} envs "
        f"(scenario {config.scenario!r}, seed {config.seed}) -> {out}",
        file=sys.stderr,
    )
    result = train(config, out, resume=args.resume, progress=not args.no_progress, command=args.argv)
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
        f"record: {Path(out) / 'run.json'}"
    )
    print(f"evaluate it with: tether-rl evaluate --policy {result.model_dir}")
    return 0


# -- evaluate ----------------------------------------------------------------------------------


def _summary_lines(summary: dict[str, Any], label: str) -> list[str]:
    c = summary["capture_time_orbits"]

    def f(x: float | None, fmt: str = ".2f") -> str:
        return "-" if x is None else format(x, fmt)

    terminations = ", ".join(f"{k} {v}" for k, v in sorted(summary["terminations"].items())) or "none"
    rows = [
        ("policy", label),
        ("episodes", str(summary["n_episodes"])),
        ("success rate", f"{100 * summary['success_rate']:.1f}%"),
        ("capture time median (orbits)", f(c["median"])),
        ("capture time p90 (orbits)", f(c["p90"])),
        ("capture time mean (orbits)", f(c["mean"])),
        ("tension violations", str(summary["tension_violations"])),
        ("terminations", terminations),
        ("min tension (N/kg)", f"{summary['min_tension']:.3e}"),
        ("final roll amplitude (rad)", f"{summary['final_roll_amplitude']:.4f}"),
        ("final pitch amplitude (rad)", f"{summary['final_pitch_amplitude']:.4f}"),
        ("final length error (m)", f"{summary['final_length_error']:.2f}"),
        ("tether travel (m)", f"{summary['tether_travel_m']:.1f}"),
        ("mean return", f"{summary['mean_return']:.2f}"),
    ]
    width = max(len(k) for k, _ in rows)
    return [f"{k:<{width}}  {v}" for k, v in rows]


def cmd_evaluate(args: argparse.Namespace) -> int:
    from agents.benchmark import _finite, _progress_bar
    from agents.evaluation import PartialEvaluation, evaluate_policy
    from agents.policies import load_policy, policy_label
    from agents.runinfo import command_line, git_commit, package_version

    _set_threads()
    params = _params(args.env)
    _check_scenario(args.scenario, params)
    policy = load_policy(args.policy, params)
    label = policy_label(args.policy)
    for note in getattr(policy, "notes", []):
        print(f"tether-rl: note: {label} was trained with {note}", file=sys.stderr)
    bar, update = _progress_bar(not args.no_progress, total=args.episodes * params.max_episode_steps, desc=label)
    partial = False
    start = time.perf_counter()
    try:
        result = evaluate_policy(
            policy, n_episodes=args.episodes, seed=args.seed, scenario=args.scenario, params=params,
            policy_name=label, progress=update,
        )  # fmt: skip
    except PartialEvaluation as exc:
        partial = True
        result = exc.result
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    if partial and not result.episodes:
        print("tether-rl: interrupted before any episode finished; nothing written", file=sys.stderr)
        return 130
    summary = result.summary()
    print("\n".join(_summary_lines(summary, label)))
    if args.json is not None:
        data = {
            "policy_spec": str(args.policy),
            "partial": partial,
            "command": command_line(args.argv),
            "package_version": package_version(),
            "git_commit": git_commit()["commit"],
            "wall_time_s": round(wall, 3),
            **result.to_dict(),
        }
        _write(args.json, json.dumps(_finite(data), indent=1, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    if args.plot is not None and result.trace:
        from agents.plots import plot_trajectories

        try:
            plot_trajectories({label: result}, args.plot)
        except OSError as exc:
            raise UserError(f"cannot write {args.plot}: {exc.strerror or exc}") from None
        print(f"wrote {args.plot}")
    if partial:
        print(f"tether-rl: interrupted: results cover {len(result.episodes)} of {args.episodes} episodes",
              file=sys.stderr)  # fmt: skip
        return 130
    return 0


def _write(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None


# -- benchmark ---------------------------------------------------------------------------------


def _policy_list(text: str) -> list[str]:
    items = [p.strip() for p in text.split(",")]
    if not items or any(not p for p in items):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of policies, got {text!r}")
    return items


def cmd_benchmark(args: argparse.Namespace) -> int:
    from agents.benchmark import DEFAULT_POLICIES, BenchmarkInterrupted, run_benchmark, summary_table, verdict

    _set_threads()
    params = _params(args.env)
    _check_scenario(args.scenario, params)
    policies = args.policies or list(DEFAULT_POLICIES)
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"--out {args.out} exists and is not a directory")
    try:
        result = run_benchmark(
            policies, out_dir=args.out, episodes=args.episodes, seed=args.seed, scenario=args.scenario,
            params=params, progress=not args.no_progress, command=args.argv,
        )  # fmt: skip
    except BenchmarkInterrupted as exc:
        print(
            f"tether-rl: interrupted; partial results ({', '.join(exc.done) or 'no policy finished'}) "
            f"written to {exc.out_dir}",
            file=sys.stderr,
        )
        return 130
    for label, spec in result.specs.items():
        for note in result.notes.get(label, []):
            print(f"tether-rl: note: {spec} was trained with {note}", file=sys.stderr)
    print(summary_table(result.results))
    print(verdict(result.results))
    print()
    print(f"{len(policies)} policies x {args.episodes} episodes in {result.wall_time_s:.1f} s; wrote "
          + ", ".join(str(p) for p in result.files))  # fmt: skip
    return 0


# -- registration ------------------------------------------------------------------------------


def add_commands(sub: Any) -> None:
    """Add ``train``, ``evaluate`` and ``benchmark`` to the ``tether-rl`` subparsers."""
    from agents.benchmark import DEFAULT_EPISODES, DEFAULT_POLICIES, DEFAULT_SEED

    tr = sub.add_parser(
        "train",
        help="train PPO (the defaults reproduce the shipped model)",
        description="Train PPO on the batched tether env. With no options this trains with the shipped "
        "config (agents/configs/ppo_default.yaml), which produced agents/models/ppo_default/.",
    )
    tr.add_argument("--config", type=Path, default=None, help="YAML config laid over the shipped defaults")
    tr.add_argument("--timesteps", type=positive_int, default=None, help="total timesteps (overrides the config)")
    tr.add_argument("--seed", type=nonnegative_int, default=None, help="seed (overrides the config)")
    tr.add_argument("--n-envs", type=positive_int, default=None, help="parallel sub-envs (overrides the config)")
    tr.add_argument("--out", type=Path, default=None, help="run directory (default runs/ppo-<date>-<time>)")
    tr.add_argument(
        "--resume", type=Path, default=None, metavar="CHECKPOINT",
        help="continue from a checkpoint directory (RUN/checkpoints/step_N) or model directory",
    )  # fmt: skip
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser(
        "evaluate",
        help="evaluate one policy on seeded random initial conditions",
        description="Run a policy on --episodes randomized initial librations and print its metrics.",
    )
    ev.add_argument(
        "--policy", default="ppo", metavar="{yoyo,zero,ppo,PATH}",
        help="yoyo, zero, ppo (the shipped model) or a model directory / model.zip (default ppo)",
    )  # fmt: skip
    ev.add_argument("--episodes", type=positive_int, default=DEFAULT_EVAL_EPISODES, help="episodes (default 100)")
    ev.add_argument("--seed", type=nonnegative_int, default=DEFAULT_SEED, help=f"seed (default {DEFAULT_SEED})")
    ev.add_argument("--scenario", choices=_scenario_names(), default="paper", help="initial conditions")
    ev.add_argument(
        "--env", type=env_override, action="append", metavar="NAME=VALUE",
        help="override a TetherParams field, e.g. --env control_interval=1 (repeatable)",
    )  # fmt: skip
    ev.add_argument("--json", type=Path, default=None, help="write the metrics and per-episode records here")
    ev.add_argument("--plot", type=Path, default=None, help="PNG of episode 0: roll, pitch, length, tension, action")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)

    bm = sub.add_parser(
        "benchmark",
        help="compare policies on the same randomized initial conditions",
        description="Evaluate policies (default: the yo-yo law, the shipped PPO model and zero control) on "
        "the same initial conditions; write results.json, summary.md and PNG plots.",
    )
    bm.add_argument(
        "--policies", type=_policy_list, default=None, metavar="LIST",
        help=f"comma-separated policies: yoyo, zero, ppo or model paths (default {','.join(DEFAULT_POLICIES)})",
    )  # fmt: skip
    bm.add_argument("--episodes", type=positive_int, default=DEFAULT_EPISODES, help=f"default {DEFAULT_EPISODES}")
    bm.add_argument("--seed", type=nonnegative_int, default=DEFAULT_SEED, help=f"default {DEFAULT_SEED}")
    bm.add_argument("--scenario", choices=_scenario_names(), default="paper", help="initial conditions")
    bm.add_argument(
        "--env", type=env_override, action="append", metavar="NAME=VALUE",
        help="override a TetherParams field for every policy (repeatable)",
    )  # fmt: skip
    bm.add_argument("--out", type=Path, default=Path("benchmark"), help="output directory (default benchmark/)")
    bm.add_argument("--no-progress", action="store_true", help="no progress bars")
    bm.set_defaults(func=cmd_benchmark)

    for p in (tr, ev, bm):
        p.set_defaults(argv=None)  # main() fills in the command line it parsed
