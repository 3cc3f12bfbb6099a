"""``tether-rl robustness``: every policy under angle noise, through each estimator."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agents.app.commands.benchmark import policy_list
from agents.app.commands.bounds import EPISODES, SEED
from agents.app.commands.common import (
    add_env_arguments,
    add_sensor_arguments,
    check_rigid_tether,
    env_params,
    policy_names,
    print_notes,
    sensor_fields,
    sensor_params,
    single_thread_torch,
)
from agents.files import check_output_dir
from agents.values import as_float
from tether_env import ESTIMATORS


def noise_list(text: str) -> list[float]:
    """A comma-separated list of noise levels (rad), each finite and >= 0."""
    try:
        values = [as_float("noise", part.strip()) for part in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"noise levels must be >= 0, got {text!r}")
    return values


def estimator_list(text: str) -> list[str]:
    """A comma-separated list of estimators."""
    items = [p.strip() for p in text.split(",")]
    bad = [p for p in items if p not in ESTIMATORS]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown estimators {bad}; choose from {', '.join(ESTIMATORS)}")
    return items


def cmd_robustness(args: argparse.Namespace) -> int:
    from agents.app.robustness.run import RobustnessInterrupted, run_robustness

    check_output_dir(args.out, own=("robustness.md",), command="robustness", force=args.force)
    given = sensor_fields(args)
    sensor = sensor_params(given)
    single_thread_torch()
    params = env_params(args)
    check_rigid_tether(params)
    try:
        sweep = run_robustness(
            args.policies, out_dir=args.out, episodes=args.episodes, seed=args.seed, noises=args.noise,
            estimators=args.estimators, sensor=sensor, scenario=args.scenario, params=params,
            progress=not args.no_progress, command=args.argv,
        )  # fmt: skip
    except RobustnessInterrupted as exc:
        print(f"tether-rl: interrupted; {exc.runs} finished runs written to {exc.out_dir}", file=sys.stderr)
        return 130
    for label, notes in sweep.notes.items():
        print_notes(label, notes)
    print((args.out / "robustness.md").read_text())
    print(f"{len(sweep.runs)} runs of {args.episodes} episodes; wrote {args.out / 'results.json'}, "
          f"{args.out / 'robustness.md'}, {args.out / 'robustness.png'}")  # fmt: skip
    return 0


def register(sub: Any) -> None:
    """Add ``robustness`` to the ``tether-rl`` subparsers."""
    from agents.app.benchmark.run import DEFAULT_SEED
    from agents.app.robustness.run import DEFAULT_NOISES, DEFAULT_POLICIES

    rb = sub.add_parser(
        "robustness",
        help="sweep the angle noise for each policy and estimator",
        description="Evaluate each policy on the exact state and on measured angles through each estimator at "
        "each noise level, on the same episodes; write results.json, robustness.md and robustness.png.",
    )
    rb.add_argument(
        "--policies", type=policy_list, default=list(DEFAULT_POLICIES), metavar="LIST",
        help=f"comma-separated policies: names ({policy_names()}) or model paths",
    )  # fmt: skip
    rb.add_argument(
        "--noise", type=noise_list, default=list(DEFAULT_NOISES), metavar="LIST",
        help="comma-separated white angle-noise levels (rad)",
    )  # fmt: skip
    rb.add_argument(
        "--estimators", type=estimator_list, default=list(ESTIMATORS), metavar="LIST",
        help=f"comma-separated estimators ({', '.join(ESTIMATORS)})",
    )  # fmt: skip
    rb.add_argument("--episodes", type=EPISODES, default=1000, help=f"episodes per run ({EPISODES.help})")
    rb.add_argument(
        "--seed", type=SEED, default=DEFAULT_SEED, help=f"seed of episode 0 (episode i: seed + i; {SEED.help})"
    )
    add_env_arguments(rb, "for every run")
    add_sensor_arguments(rb, "the other sensor fields: ", with_noise=False)
    rb.add_argument("--out", type=Path, default=Path("robustness"), help="output directory")
    rb.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no robustness output")
    rb.add_argument("--no-progress", action="store_true", help="no progress bars")
    rb.set_defaults(func=cmd_robustness)
