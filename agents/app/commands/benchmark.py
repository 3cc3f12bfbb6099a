"""``tether-rl benchmark``: several policies on the same randomized initial conditions, compared."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import DECISION_COST_EPISODES, EPISODES, MPC_DECISIONS, SEED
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
from agents.errors import UserError
from agents.files import check_output_dir

OWN_FILES = ("summary.md",)
"""The file that marks a folder as an earlier benchmark's output (written over without --force)."""


def policy_list(text: str) -> list[str]:
    """A comma-separated list of policy specs."""
    items = [p.strip() for p in text.split(",")]
    if not items or any(not p for p in items):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of policies, got {text!r}")
    return items


def check_decision_cost_args(args: argparse.Namespace, params: Any) -> None:
    """UserError for decision-cost options the benchmark cannot time (before any work)."""
    if args.decision_cost_episodes > args.episodes:
        raise UserError(
            f"--decision-cost-episodes {args.decision_cost_episodes:,}: at most --episodes ({args.episodes:,}); "
            "the decisions are timed on the benchmark's own episodes"
        )
    if args.mpc_decisions:
        from agents.app.commands.optimal import require_casadi
        from tether_env.task.models import tether_model_of

        if tether_model_of(params).has_reel:
            raise UserError("--mpc-decisions: the MPC's model is the rigid tether; drop it or the elastic tether")
        require_casadi()


def cmd_benchmark(args: argparse.Namespace) -> int:
    from agents.app.benchmark.run import DEFAULT_POLICIES, BenchmarkInterrupted, run_benchmark
    from agents.app.benchmark.summary import decision_cost_note, summary_table, verdict

    check_output_dir(args.out, own=OWN_FILES, command="benchmark", force=args.force)
    params = env_params(args)
    check_decision_cost_args(args, params)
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
            decision_cost_episodes=args.decision_cost_episodes, mpc_decisions=args.mpc_decisions,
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
    print(summary_table(result.results, result.vs_optimal, result.decision_costs))
    note = decision_cost_note(result.decision_costs, result.mpc_decision_cost)
    if note:
        print(note)
        print()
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
    bm.add_argument(
        "--decision-cost-episodes", type=DECISION_COST_EPISODES, default=1, metavar="N",
        help="time every decision of each policy on the first N episodes, in one env (batch of 1), for the "
        "'decision (us)' column: the median wall-clock time of one decision (0: no column; at most --episodes; "
        f"default 1; {DECISION_COST_EPISODES.help})",
    )  # fmt: skip
    bm.add_argument(
        "--mpc-decisions", type=MPC_DECISIONS, default=0, metavar="N",
        help="also time N decisions of episode 0 by the MPC (baselines.optimal.MPCPolicy, a whole minimum-time "
        "search at every decision; not benchmarked; needs the `optimal` extra and the rigid tether; "
        f"default 0: not timed; {MPC_DECISIONS.help})",
    )  # fmt: skip
    bm.add_argument("--out", type=Path, default=Path("benchmark"), help="output directory")
    bm.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no benchmark output")
    bm.add_argument("--no-progress", action="store_true", help="no progress bars")
    bm.set_defaults(func=cmd_benchmark)
