"""The ``tether-rl`` command line."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from agents.app.commands import add_commands
from agents.app.commands.common import OneLineArgumentParser
from agents.errors import UserError


def build_parser() -> OneLineArgumentParser:
    """The ``tether-rl`` parser with every subcommand."""
    parser = OneLineArgumentParser(
        prog="tether-rl",
        description="Damp tethered-satellite librations by reeling: environment, yo-yo law and PPO.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = ["tether-rl", *(sys.argv[1:] if argv is None else argv)]
    try:
        code = int(args.func(args))
        # Output to a pipe is buffered: flush it here, so that a reader that went away before the end shows
        # as the closed pipe below (exit 141), not as Python's "Exception ignored" at exit (status 120).
        sys.stdout.flush()
        return code
    except UserError as exc:
        print(f"tether-rl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tether-rl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. `tether-rl evaluate | head -1` before the end): stop quietly
        # with 128 + SIGPIPE, as a shell tool killed by the signal would, and keep
        # Python from reporting the same error again when it flushes stdout at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
