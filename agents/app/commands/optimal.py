"""``tether-rl optimal``: the minimum-time capture of benchmark initial states, and each policy against it."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from agents.app.commands.benchmark import policy_list
from agents.app.commands.bounds import OPTIMAL_EPISODES, OPTIMAL_WORKERS, SEED, FloatRange
from agents.app.commands.common import add_env_arguments, env_params, policy_names, positive_float, positive_int
from agents.errors import UserError
from agents.files import check_output_dir

DEFAULT_EPISODES = 100
SOLVE_TIME = FloatRange(0.0, 86_400.0, "a day per state", positive=True)


def require_casadi() -> None:
    """UserError, naming the ``optimal`` extra, without CasADi."""
    from baselines.optimal.model import import_casadi

    try:
        import_casadi()
    except ImportError as exc:
        raise UserError(str(exc)) from None


def _require_ray() -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        raise UserError("tether-rl optimal runs its solves on Ray: install the 'sweep' extra, "
                        "pip install -e '.[sweep]', or give --workers 1 (one process, no Ray)") from None


def _options(args: argparse.Namespace, params: Any) -> Any:
    """The solver's options; the latest capture considered leaves the hold window inside the episode, and one
    decision interval fits in the capture window."""
    from baselines.optimal import OptimalParams

    episode_orbits = params.horizon_orbits
    room = episode_orbits - OptimalParams.hold_orbits
    latest = args.max_capture_orbits if args.max_capture_orbits is not None else min(OptimalParams.horizon_orbits, room)
    if latest > room or latest <= 0:
        raise UserError(
            f"--max-capture-orbits {latest:g}: a capture and its {OptimalParams.hold_orbits:g}-orbit hold must fit "
            f"in the episode ({episode_orbits:g} orbits)"
        )
    window_steps = math.floor(latest * params.orbit_period / params.control_interval + 1e-9)
    if args.decision_steps > window_steps:
        raise UserError(
            f"--decision-steps {args.decision_steps:,}: at most {window_steps:,}, the env's control steps in the "
            f"{latest:g}-orbit capture window"
        )
    make = OptimalParams.flyable if args.reference == "flyable" else OptimalParams
    try:
        return make(
            decision_steps=args.decision_steps,
            horizon_orbits=latest,
            max_total_time_s=args.max_solve_time,
            max_solve_time_s=min(args.max_solve_time, OptimalParams.max_solve_time_s),
            jit=not args.no_jit,
        )
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _require_compiler(options: Any) -> None:
    """One line when the solver's model is to be compiled and the compiler is missing."""
    import shutil

    from baselines.optimal.problem import JIT_COMPILER

    if options.jit and shutil.which(JIT_COMPILER) is None:
        raise UserError(f"the solver compiles its model with {JIT_COMPILER}, which is not on PATH: install it, "
                        "or give --no-jit (5-8x slower solves)")  # fmt: skip


def cmd_optimal(args: argparse.Namespace) -> int:
    from agents.app.commands.common import single_thread_torch
    from agents.app.optimal.run import OptimalInterrupted, load_policies, run_optimal

    out = check_output_dir(args.out, own=("optimal.md", "cache"), command="optimal", force=args.force)
    require_casadi()
    params = env_params(args)
    options = _options(args, params)
    _require_compiler(options)
    if args.workers != 1 or args.address is not None:
        _require_ray()
    if args.workers is not None and args.address is not None:
        raise UserError("--workers and --address: give one (a cluster's CPUs set its worker count)")
    single_thread_torch()
    policies = load_policies(args.policies, params)  # every policy checked before any solve
    started = time.perf_counter()

    def progress(line: str) -> None:
        if not args.no_progress:
            print(f"[{time.perf_counter() - started:6.0f} s] {line}", file=sys.stderr, flush=True)

    try:
        results = run_optimal(
            out, n_episodes=args.episodes, seed=args.seed, params=params, options=options, policies=policies,
            scenario=args.scenario, progress=progress, command=args.argv, bars=not args.no_progress,
            workers=args.workers, address=args.address,
        )  # fmt: skip
    except OptimalInterrupted as exc:
        print(f"tether-rl: interrupted; {exc.done} of {args.episodes} episodes (and every finished solve, in "
              f"{out / 'cache'}) written to {out}", file=sys.stderr)  # fmt: skip
        return 130
    from agents.app.optimal.run import summary_table

    print(summary_table(results))
    s = results["summary"]
    print(f"{s['n_episodes']} episodes, {s['n_solved']} solved, median solve time "
          f"{s['solve_time_s_median']:.1f} s; wrote {', '.join(results['files'])} in {out}")  # fmt: skip
    return 0


def register(sub: Any) -> None:
    """Add ``optimal`` to the ``tether-rl`` subparsers."""
    from agents.app.benchmark.run import DEFAULT_SEED
    from baselines.optimal import OptimalParams

    op = sub.add_parser(
        "optimal",
        help="minimum-time capture of benchmark initial states (CasADi + IPOPT), each policy against it",
        description="Solve the minimum-time capture of the first N initial states of `tether-rl benchmark "
        "--seed S` (same states, same order) on the env's model and limits, replay each solution in the env, "
        "and compare each policy's capture time with it. Writes results.json, optimal.md, optimal_ratios.png "
        "and actions/episode_NNNN.npy; solutions are cached in OUT/cache/, so a rerun solves nothing twice. "
        "Needs the `optimal` extra (CasADi).",
    )
    op.add_argument(
        "--episodes", type=OPTIMAL_EPISODES, default=DEFAULT_EPISODES,
        help=f"initial states to solve ({OPTIMAL_EPISODES.help})",
    )  # fmt: skip
    op.add_argument(
        "--seed", type=SEED, default=DEFAULT_SEED,
        help=f"benchmark seed of episode 0 (episode i: seed + i; {SEED.help})",
    )
    op.add_argument(
        "--policies", type=policy_list, default=["yoyo", "ppo", "ppo_e2e"], metavar="LIST",
        help=f"comma-separated policies compared with the optimum: names ({policy_names()}) or model paths",
    )  # fmt: skip
    add_env_arguments(op, "for the solver and every policy")
    op.add_argument(
        "--decision-steps", type=positive_int, default=OptimalParams.decision_steps,
        help="env control steps (10 s) per decision interval of the solver (at most the control steps in the "
        "capture window)",
    )  # fmt: skip
    op.add_argument(
        "--max-capture-orbits", type=positive_float, default=None,
        help=f"latest capture the solver considers (orbits); a state needing longer is a failure (default "
        f"{OptimalParams.horizon_orbits:g}, or less where the episode is too short for it and its hold window)",
    )  # fmt: skip
    op.add_argument(
        "--max-solve-time", type=SOLVE_TIME, default=OptimalParams.max_total_time_s,
        help=f"time limit of the search for one state (s; {SOLVE_TIME.help}); a state without a capture by then is "
        "a failure",
    )  # fmt: skip
    op.add_argument(
        "--reference", choices=("limit", "flyable"), default="limit",
        help="limit: the minimum time under the env's limits alone (tension down to the slack bound, the end on "
        "the capture bounds); flyable: keeps 10 %% of the static tension and half of each squared capture bound "
        "free (OptimalParams.flyable), a trajectory a feedback policy can follow (default limit)",
    )  # fmt: skip
    op.add_argument(
        "--workers", type=OPTIMAL_WORKERS, default=None,
        help=f"solver processes on this machine (default: one per core, on Ray; 1: in this process, no Ray; "
        f"{OPTIMAL_WORKERS.help})",
    )  # fmt: skip
    op.add_argument("--address", default=None, help="a Ray cluster address to solve on (default: this machine)")
    op.add_argument("--no-jit", action="store_true",
                    help="evaluate the solver's model symbolically instead of compiling it with gcc (5-8x slower)")
    op.add_argument("--out", type=Path, default=Path("optimal"), help="output directory")
    op.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no optimal output")
    op.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    op.set_defaults(func=cmd_optimal)
