"""``tether-rl algorithms``: the benchmark of algorithms from scratch (no teacher, no law), over seeds on Ray."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import CONCURRENT, EPISODES, MAX_SWEEP_SEEDS, SEED, TIMESTEPS, IntRange
from agents.app.commands.common import single_thread_torch
from agents.errors import UserError
from agents.files import check_output_dir

SEEDS = IntRange(1, MAX_SWEEP_SEEDS, "each is a whole training run per algorithm")
DEFAULT_EPISODES = 1000
DEFAULT_EPISODE_SEED = 10_000
"""The benchmark's episodes: ``tether-rl benchmark``'s defaults, so that the law's figures are the published ones."""


def algo_list(text: str) -> list[str]:
    """An argparse type: comma-separated algorithm names of any case, as TrainConfig spells them."""
    from agents.learning.algorithms import canonical_algo

    items = [item.strip() for item in text.split(",")]
    if any(not item for item in items):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of algorithms, got {text!r}")
    try:
        algos = [canonical_algo(item) for item in items]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if len(set(algos)) != len(algos):
        raise argparse.ArgumentTypeError(f"an algorithm repeats in {text!r}")
    return algos


def _say(line: str) -> None:
    print(f"tether-rl: {line}", file=sys.stderr)


def cmd_algorithms(args: argparse.Namespace) -> int:
    """Check everything, train what is not finished, then judge every run and write the results."""
    from agents.app.algorithms import plan
    from agents.app.algorithms.report import CURVES, RESULTS, TABLE, report
    from agents.runinfo import command_line

    wall_start, cpu_start = time.perf_counter(), time.process_time()
    check_output_dir(args.out, own=(plan.PLAN_FILE,), command="tether-rl algorithms", force=args.force)
    configs = plan.algorithm_configs(args.algos, args.config or [])
    budget = plan.budget_of(configs, args.timesteps)
    configs = plan.run_configs(configs, budget, args.eval_every)
    plan.check_plan(args.out, configs)
    in_process = args.workers == 1 and args.address is None
    if not in_process and importlib.util.find_spec("ray") is None:
        raise UserError("training on Ray needs Ray Tune: install the 'sweep' extra, pip install -e '.[sweep]' "
                        "(or --workers 1: one run after another in this process)")  # fmt: skip
    seeds = list(range(args.seeds))
    where = "in this process" if in_process else f"on Ray ({args.address or 'this machine'})"
    _say(f"benchmarking {', '.join(configs)} from scratch: {budget.describe()}, seeds {seeds[0]}-{seeds[-1]}, "
         f"{where} -> {args.out}")  # fmt: skip
    for line in plan.plan_lines(args.out, configs, seeds):
        _say(line)
    args.out.mkdir(parents=True, exist_ok=True)
    plan.write_plan(args.out, configs)
    command = command_line(args.argv)
    try:
        plan.train_all(args.out, configs, seeds, address=args.address, workers=args.workers, command=command)
    except KeyboardInterrupt:
        _say(f"interrupted; finished runs and checkpoints are kept in {args.out}: run the same command to continue")
        return 130
    single_thread_torch()  # one process evaluates; torch's own threads only contend with it
    data = report(args.out, configs, seeds, budget, episodes=args.episodes, episode_seed=args.episode_seed,
                  command=command, wall_start=wall_start, cpu_start=cpu_start, say=_say)  # fmt: skip
    print((args.out / TABLE).read_text(), end="")
    per_100k = ", ".join(f"{a} {s:,.0f} s" for a, s in data["training"]["cpu_time_s_per_100k_steps"].items())
    print(f"CPU time per 100k env steps (one run): {per_100k}")
    print(f"wrote {args.out / RESULTS}, {args.out / TABLE}, {args.out / CURVES}")
    return 0


def register(sub: Any) -> None:
    """Add ``algorithms`` to the ``tether-rl`` subparsers."""
    from agents.learning.algorithms import ALGOS

    p = sub.add_parser(
        "algorithms",
        help="benchmark the algorithms from scratch (no teacher, no law): seeds on Ray, rliable statistics",
        description="Train each algorithm from scratch (no kickstart, no yo-yo law) for the same budget of env "
        "steps, once per seed, on Ray (this machine, or --address); then judge every run's validation-best "
        "model and the yo-yo law on the same benchmark episodes and aggregate over seeds with rliable (IQMs with "
        "95 % bootstrap CIs of success, capture time and tension violations, and the probability of improvement "
        "over the law). Writes OUT/results.json, OUT/table.md and OUT/learning_curves.png; the runs are "
        "OUT/<algo>/seed_<s>/. Run the same command again after an interruption: finished runs are kept, "
        "interrupted ones resume from their latest checkpoint.",
    )
    p.add_argument("--out", type=Path, required=True, help="results folder (the runs go below it)")
    p.add_argument(
        "--algos", type=algo_list, default=list(ALGOS), metavar="LIST",
        help="comma-separated algorithms, any case",
    )  # fmt: skip
    p.add_argument(
        "--config", type=Path, action="append", metavar="FILE",
        help="a config laid over the from-scratch config of its algorithm (its algo key; default PPO; the "
        "defaults are agents/configs/ppo_scratch.yaml, sac.yaml, tqc.yaml, crossq.yaml, recurrent_ppo.yaml); "
        "repeatable, one per algorithm; one with a kickstart or a base_policy is refused",
    )  # fmt: skip
    p.add_argument("--seeds", type=SEEDS, default=5, help=f"seeds per algorithm, 0 to N-1 ({SEEDS.help})")
    p.add_argument(
        "--timesteps", type=TIMESTEPS, default=500_000,
        help="env steps per run, the same for every algorithm, rounded up to whole rollouts of every algorithm "
        f"(PPO's from-scratch rollout: 16,384) ({TIMESTEPS.help})",
    )  # fmt: skip
    p.add_argument(
        "--eval-every", type=TIMESTEPS, default=None,
        help="env steps between two validations of a run (the learning curves' points; default: a tenth of the "
        "budget)",
    )  # fmt: skip
    p.add_argument("--episodes", type=EPISODES, default=DEFAULT_EPISODES, help=f"benchmark episodes ({EPISODES.help})")
    p.add_argument("--episode-seed", type=SEED, default=DEFAULT_EPISODE_SEED, help="seed of the benchmark episodes")
    p.add_argument("--address", default=None, help="a Ray cluster address (default: this machine)")
    p.add_argument(
        "--workers", type=CONCURRENT, default=None,
        help="runs trained at a time (default: one per CPU of Ray); 1 without --address: one after another in "
        f"this process, no Ray ({CONCURRENT.help})",
    )  # fmt: skip
    p.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no benchmark")
    p.set_defaults(func=cmd_algorithms)
