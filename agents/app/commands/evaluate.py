"""``tether-rl evaluate``: one policy on seeded random initial conditions; its metrics, JSON, plot or video."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import EPISODES, SEED
from agents.app.commands.common import (
    add_env_arguments,
    add_sensing_arguments,
    env_params,
    policy_names,
    positive_float,
    print_notes,
    sensing_of,
    single_thread_torch,
)
from agents.errors import UserError
from agents.files import check_output_file, dumps, write_text

DEFAULT_EVAL_EPISODES = 100


def summary_lines(summary: dict[str, Any], label: str) -> list[str]:
    """The metrics of one policy as aligned ``name  value`` lines."""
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


def _check_outputs(args: argparse.Namespace) -> None:
    for flag, path in (("--json", args.json), ("--plot", args.plot), ("--video", args.video)):
        if path is not None:
            check_output_file(path, flag)
    if args.video is not None:
        from agents.app.video import require_moviepy

        if args.video.suffix.lower() != ".mp4":
            raise UserError(f"--video {args.video}: give a file name ending in .mp4")
        require_moviepy()
    if args.video_angle_scale != 1.0:
        from agents.app.video import check_angle_scale

        if args.video is None:
            raise UserError("--video-angle-scale applies to --video; give --video FILE.mp4 too")
        try:
            check_angle_scale(args.video_angle_scale)
        except ValueError as exc:
            raise UserError(f"--video-angle-scale: {exc}") from None


def cmd_evaluate(args: argparse.Namespace) -> int:
    from agents.evaluation import PartialEvaluation, evaluate_policy
    from agents.learning.policies import load_policy, policy_label
    from agents.progress import progress_bar
    from agents.runinfo import command_line, git_commit, package_version

    _check_outputs(args)
    params = env_params(args)
    sensing = sensing_of(args, params)
    if sensing.measured and args.video is not None:
        raise UserError("--video records an exact-state episode; leave out --observation measured")
    single_thread_torch()
    policy = load_policy(args.policy, params, sensing)
    label = policy_label(args.policy)
    print_notes(label, getattr(policy, "notes", []))
    bar, update = progress_bar(not args.no_progress, total=args.episodes * params.max_episode_steps, desc=label)
    partial = False
    start = time.perf_counter()
    try:
        result = evaluate_policy(
            policy, n_episodes=args.episodes, seed=args.seed, scenario=args.scenario, params=params,
            policy_name=label, progress=update, sensing=sensing,
        )  # fmt: skip
    except PartialEvaluation as exc:
        partial = True
        result = exc.result
    finally:
        if bar is not None:
            bar.close()
    if partial and not result.episodes:
        print("tether-rl: interrupted before any episode finished; nothing written", file=sys.stderr)
        return 130
    print("\n".join(summary_lines(result.summary(), label)))
    if args.json is not None:
        data = {
            "policy_spec": str(args.policy),
            "partial": partial,
            "command": command_line(args.argv),
            "package_version": package_version(),
            "git_commit": git_commit()["commit"],
            "wall_time_s": round(time.perf_counter() - start, 3),
            "sensing": sensing.describe(),
            "notes": list(getattr(policy, "notes", [])),
            **result.to_dict(),
        }
        print(f"wrote {write_text(args.json, dumps(data))}")
    if args.plot is not None and result.trace:
        from agents.plots import plot_trajectories

        print(f"wrote {plot_trajectories({label: result}, args.plot)}")
    if partial:
        print(f"tether-rl: interrupted: results cover {len(result.episodes)} of {args.episodes} episodes",
              file=sys.stderr)  # fmt: skip
        return 130
    if args.video is not None:
        from agents.app.video import record_episode

        video = record_episode(policy, args.video, params=params, scenario=args.scenario, seed=args.seed,
                               angle_scale=args.video_angle_scale)  # fmt: skip
        print(f"wrote {video['path']} (episode 0: {video['steps']} steps, {video['frames']} frames)")
    return 0


def register(sub: Any) -> None:
    """Add ``evaluate`` to the ``tether-rl`` subparsers."""
    from agents.app.benchmark.run import DEFAULT_SEED

    ev = sub.add_parser(
        "evaluate",
        help="evaluate one policy on seeded random initial conditions",
        description="Run a policy on --episodes randomized initial librations and print its metrics.",
    )
    from agents.learning.policies import POLICY_NAMES

    ev.add_argument(
        "--policy", default="ppo", metavar="{" + ",".join((*POLICY_NAMES, "PATH")) + "}",
        help=f"a named policy ({policy_names()}; ppo is the shipped model) or a model directory / model.zip",
    )  # fmt: skip
    ev.add_argument("--episodes", type=EPISODES, default=DEFAULT_EVAL_EPISODES, help=f"episodes ({EPISODES.help})")
    ev.add_argument(
        "--seed", type=SEED, default=DEFAULT_SEED, help=f"seed of episode 0 (episode i: seed + i; {SEED.help})"
    )
    add_env_arguments(ev, "")
    add_sensing_arguments(ev)
    ev.add_argument("--json", type=Path, default=None, help="write the metrics and per-episode records here")
    ev.add_argument("--plot", type=Path, default=None, help="PNG of episode 0: roll, pitch, length, tension, action")
    ev.add_argument(
        "--video", type=Path, default=None, metavar="FILE.mp4",
        help="record episode 0 as an MP4 video (needs the 'video' extra: moviepy)",
    )  # fmt: skip
    ev.add_argument(
        "--video-angle-scale", type=positive_float, default=1.0, metavar="K",
        help="draw the tether's angles in the video K times larger (1 to 100), labelled 'angles x K' on the frame",
    )  # fmt: skip
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)
