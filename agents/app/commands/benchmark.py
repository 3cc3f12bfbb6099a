"""``tether-rl benchmark``: several policies on the same randomized initial conditions, compared."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import EPISODES, SEED
from agents.app.commands.common import (
    add_env_arguments,
    add_sensing_arguments,
    env_params,
    policy_names,
    print_notes,
    sensing_of,
    single_thread_torch,
    spoken_list,
)
from agents.files import check_output_dir

OWN_FILES = ("summary.md",)
"""The file that marks a folder as an earlier benchmark's output (written over without --force)."""


def policy_list(text: str) -> list[str]:
    """A comma-separated list of policy specs."""
    items = [p.strip() for p in text.split(",")]
    if not items or any(not p for p in items):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of policies, got {text!r}")
    return items


def cmd_benchmark(args: argparse.Namespace) -> int:
    from agents.app.benchmark.run import DEFAULT_POLICIES, BenchmarkInterrupted, run_benchmark
    from agents.app.benchmark.summary import summary_table, verdict

    check_output_dir(args.out, own=OWN_FILES, command="benchmark", force=args.force)
    params = env_params(args)
    sensing = sensing_of(args, params)
    single_thread_torch()
    policies = args.policies or list(DEFAULT_POLICIES)
    optimal = None
    if args.optimal is not None:
        from dataclasses import asdict

        from agents.app.optimal.reference import check_reference, read_reference

        optimal = read_reference(args.optimal)
        check_reference(optimal, args.seed, args.scenario, asdict(params))
    elif not args.no_optimal:
        from dataclasses import asdict

        from agents.app.optimal.limit import shipped_limit_for

        optimal = shipped_limit_for(args.seed, args.scenario, asdict(params))
    try:
        result = run_benchmark(
            policies, out_dir=args.out, episodes=args.episodes, seed=args.seed, scenario=args.scenario,
            params=params, progress=not args.no_progress, command=args.argv, sensing=sensing, optimal=optimal,
        )  # fmt: skip
    except BenchmarkInterrupted as exc:
        print(
            f"tether-rl: interrupted; partial results ({', '.join(exc.done) or 'no policy finished'}) "
            f"written to {exc.out_dir}",
            file=sys.stderr,
        )
        return 130
    for label, spec in result.specs.items():
        print_notes(spec, result.notes.get(label, []))
    print(summary_table(result.results, result.vs_optimal))
    if result.vs_optimal is not None:
        from agents.app.optimal.reference import optimal_note

        print(optimal_note(result.vs_optimal))
    print(verdict(result.results))
    print()
    print(f"{len(policies)} policies x {args.episodes} episodes in {result.wall_time_s:.1f} s; wrote "
          + ", ".join(str(p) for p in result.files))  # fmt: skip
    return 0


def register(sub: Any) -> None:
    """Add ``benchmark`` to the ``tether-rl`` subparsers."""
    from agents.app.benchmark.run import DEFAULT_EPISODES, DEFAULT_POLICIES, DEFAULT_SEED

    bm = sub.add_parser(
        "benchmark",
        help="compare policies on the same randomized initial conditions",
        description=f"Evaluate policies (default: {spoken_list(DEFAULT_POLICIES)}) on the same initial "
        "conditions; write results.json, summary.md and PNG plots.",
    )
    bm.add_argument(
        "--policies", type=policy_list, default=None, metavar="LIST",
        help=f"comma-separated policies: names ({policy_names()}) or model paths "
        f"(default: {','.join(DEFAULT_POLICIES)})",
    )  # fmt: skip
    bm.add_argument(
        "--episodes", type=EPISODES, default=DEFAULT_EPISODES, help=f"episodes per policy ({EPISODES.help})"
    )
    bm.add_argument(
        "--seed", type=SEED, default=DEFAULT_SEED, help=f"seed of episode 0 (episode i: seed + i; {SEED.help})"
    )
    add_env_arguments(bm, "for every policy")
    add_sensing_arguments(bm)
    bm.add_argument(
        "--optimal", type=Path, default=None, metavar="DIR",
        help="a `tether-rl optimal` run with the same seed, scenario and env: adds each policy's median "
        "capture time over the optimum ('x optimal') on the episodes both have (default: the limit shipped with "
        "the package, for the default seed, scenario and env)",
    )  # fmt: skip
    bm.add_argument("--no-optimal", action="store_true", help="no 'x optimal' column, not even the shipped one")
    bm.add_argument("--out", type=Path, default=Path("benchmark"), help="output directory")
    bm.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no benchmark output")
    bm.add_argument("--no-progress", action="store_true", help="no progress bars")
    bm.set_defaults(func=cmd_benchmark)
