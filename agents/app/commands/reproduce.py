"""``tether-rl reproduce``: the note's figures and claims, reproduced with the yo-yo law."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from agents.app.commands.bounds import FloatRange, IntRange
from agents.errors import UserError
from agents.files import check_output_dir


def cmd_reproduce(args: argparse.Namespace) -> int:
    from agents.app.reproduce import OUTPUT_FILES, reproduce

    check_output_dir(args.out, own=("results.md",), command="reproduce", force=args.force)
    start = time.perf_counter()

    def say(stage: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {stage}", file=sys.stderr)

    try:
        result = reproduce(args.out, n_phases=args.phases, horizon_orbits=args.orbits, fine=not args.no_fine,
                           progress=say)  # fmt: skip
    except (ValueError, OSError) as exc:
        raise UserError(str(exc)) from None
    print((args.out / "results.md").read_text())
    print(f"wrote {', '.join(OUTPUT_FILES)} to {args.out} in {result['wall_s']:.1f} s")
    return 0


def register(sub: Any) -> None:
    """Add ``reproduce`` to the ``tether-rl`` subparsers."""
    from agents.app.reproduce import MAX_HORIZON_ORBITS, MAX_PHASES

    phases = IntRange(1, MAX_PHASES, "each run keeps its trajectory, about 2.4 MB, also at a 1-s interval")
    orbits = FloatRange(0.0, MAX_HORIZON_ORBITS, "the memory grows with the horizon", positive=True)
    rep = sub.add_parser(
        "reproduce",
        help="reproduce the note's figures and claims with the yo-yo law",
        description="Run the note's cases with the yo-yo law in the env and write fig4.png, fig5.png, "
        "phase_sweep.png, results.md and results.json (measured: 36 s of CPU time, about as long on an idle "
        "core; longer on a busy machine, and a first run in a fresh install first compiles the kernels).",
    )
    rep.add_argument("--out", type=Path, default=Path("reproduce"), help="directory for the PNGs and tables")
    rep.add_argument(
        "--phases", type=phases, default=16, help=f"runs in the roll phase sweep, 1/16 orbit apart ({phases.help})"
    )
    rep.add_argument(
        "--orbits", type=orbits, default=None, help=f"horizon (orbits; default the env's 12; {orbits.help})"
    )
    rep.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no reproduce output")
    rep.add_argument("--no-fine", action="store_true", help="skip the runs at a 1-s control interval")
    rep.set_defaults(func=cmd_reproduce)
