"""The subcommands of ``tether-rl``, one module each; :func:`add_commands` registers them all.

Mistakes a user can make raise :class:`~agents.errors.UserError`, which the command line prints as
one line (exit status 2) before any episode or training step runs; Ctrl-C writes what is finished
and exits with status 130.
"""

from __future__ import annotations

from typing import Any

from agents.app.commands import algorithms, benchmark, evaluate, optimal, reproduce, robustness, simulate, train


def add_commands(sub: Any) -> None:
    """Register every subcommand on the main parser's subparsers."""
    for module in (simulate, reproduce, train, algorithms, evaluate, benchmark, robustness, optimal):
        module.register(sub)
    for parser in sub.choices.values():
        parser.set_defaults(argv=None)  # main() fills in the command line it parsed


__all__ = ["add_commands"]
