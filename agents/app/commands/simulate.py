"""``tether-rl simulate``: a free libration (no reeling), printed, and plotted on request."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import FloatRange
from agents.app.commands.common import finite_float, positive_float
from agents.errors import UserError
from agents.files import check_output_file


def cmd_simulate(args: argparse.Namespace) -> int:
    from agents.app.simulate import run_simulation

    if args.plot is not None:
        check_output_file(args.plot, "--plot")
    try:
        summary = run_simulation(roll=args.roll, pitch=args.pitch, length=args.length, orbits=args.orbits,
                                 plot=args.plot)  # fmt: skip
    except ValueError as exc:
        raise UserError(str(exc)) from None
    print(json.dumps(summary, indent=2))
    return 0


def register(sub: Any) -> None:
    """Add ``simulate`` to the ``tether-rl`` subparsers."""
    from agents.app.simulate import MAX_ORBITS

    orbits = FloatRange(0.0, MAX_ORBITS, "the trajectory is kept at every 1-s step, 0.4 MB per orbit", positive=True)
    sim = sub.add_parser(
        "simulate",
        help="free libration with no reeling: print a summary (and plot it with --plot)",
        description="Integrate a free libration from rest at the given angles (no reeling) and print a summary.",
    )
    sim.add_argument("--roll", type=finite_float, default=0.2, help="initial roll angle (rad)")
    sim.add_argument("--pitch", type=finite_float, default=0.1, help="initial pitch angle (rad)")
    sim.add_argument("--length", type=positive_float, default=1000.0, help="tether length (m)")
    sim.add_argument("--orbits", type=orbits, default=2.0, help=f"duration (orbits; {orbits.help})")
    sim.add_argument("--plot", type=Path, default=None, help="PNG to write (none unless given)")
    sim.set_defaults(func=cmd_simulate)
