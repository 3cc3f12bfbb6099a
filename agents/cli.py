"""The ``tether-rl`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from agents.errors import UserError


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def _cmd_simulate(args: argparse.Namespace) -> int:
    from agents.simulate import run_simulation

    try:
        summary = run_simulation(
            roll=args.roll, pitch=args.pitch, length=args.length, orbits=args.orbits, plot=args.plot
        )
    except ValueError as exc:
        raise UserError(str(exc)) from None
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """Reproduce the note's figures and claims with the yo-yo law (baselines.reproduce)."""
    from baselines.reproduce import reproduce

    if args.phases < 1:
        raise UserError(f"--phases must be a positive integer, got {args.phases}")
    try:
        result = reproduce(args.out, n_phases=args.phases, horizon_orbits=args.orbits, fine=not args.no_fine)
    except (ValueError, OSError) as exc:
        raise UserError(str(exc)) from None
    print((args.out / "results.md").read_text())
    print(
        f"wrote fig4.png, fig5.png, phase_sweep.png, results.md, results.json to {args.out} in {result['wall_s']:.1f} s"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    from agents.commands import OneLineArgumentParser, add_commands

    parser = OneLineArgumentParser(
        prog="tether-rl",
        description="Damp tethered-satellite librations by reeling: environment, yo-yo law and PPO.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="free libration with no reeling: print a summary, plot it")
    sim.add_argument("--roll", type=float, default=0.2, help="initial roll angle (rad)")
    sim.add_argument("--pitch", type=float, default=0.1, help="initial pitch angle (rad)")
    sim.add_argument("--length", type=_positive_float, default=1000.0, help="tether length (m)")
    sim.add_argument("--orbits", type=_positive_float, default=2.0, help="duration (orbits)")
    sim.add_argument("--plot", type=Path, default=Path("libration.png"), help="PNG to write")
    sim.set_defaults(func=_cmd_simulate)

    rep = sub.add_parser("reproduce", help="reproduce the note's figures and claims with the yo-yo law")
    rep.add_argument("--out", type=Path, default=Path("reproduce"), help="directory for the PNGs and tables")
    rep.add_argument("--phases", type=int, default=16, help="runs in the roll phase sweep (1/16 orbit apart)")
    rep.add_argument("--orbits", type=_positive_float, default=None, help="horizon (orbits; default the env's 12)")
    rep.add_argument("--no-fine", action="store_true", help="skip the runs at a 1-s control interval")
    rep.set_defaults(func=_cmd_reproduce)

    add_commands(sub)  # train, evaluate, benchmark
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = ["tether-rl", *(sys.argv[1:] if argv is None else argv)]
    try:
        return int(args.func(args))
    except UserError as exc:
        print(f"tether-rl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tether-rl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
