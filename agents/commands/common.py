"""What every ``tether-rl`` subcommand shares: the parser, argument types, env overrides, progress bars."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import fields
from typing import Any, NoReturn

from agents.errors import UserError
from agents.values import as_float, as_nonnegative_int, as_positive_float, as_positive_int
from tether_env import SCENARIOS, TetherParams, get_scenario


class _DefaultsHelpFormatter(argparse.HelpFormatter):
    """Help that names each option's default, where it has a meaningful one (not None or a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return text + " (default: %(default)s)"


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit status 2) and whose help shows defaults."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _arg_type(convert: Callable[[str, Any], Any]) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        try:
            return convert("value", text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("value ", "", 1)) from None

    return parse


positive_int = _arg_type(as_positive_int)
"""An integer >= 1 ('1000', '1e3' and '1_000' are accepted)."""
nonnegative_int = _arg_type(as_nonnegative_int)
"""An integer >= 0."""
positive_float = _arg_type(as_positive_float)
"""A finite number > 0."""
finite_float = _arg_type(as_float)
"""A finite number."""


def env_override(text: str) -> tuple[str, float | str]:
    """``NAME=VALUE``: a TetherParams field and its value (a number, or the text of a string field such as
    ``tether_model``, which TetherParams checks)."""
    name, sep, value = text.partition("=")
    names = [f.name for f in fields(TetherParams)]
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name not in names:
        raise argparse.ArgumentTypeError(f"unknown env parameter {name!r}; choose from {', '.join(names)}")
    if isinstance(getattr(TetherParams, name, None), str):
        return name, value
    try:
        return name, as_float(name, value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_env_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """``--scenario`` and repeatable ``--env NAME=VALUE``."""
    parser.add_argument("--scenario", choices=sorted(SCENARIOS), default="paper", help="initial conditions")
    parser.add_argument(
        "--env", type=env_override, action="append", metavar="NAME=VALUE",
        help=f"override a TetherParams field {what}, e.g. --env control_interval=1 or --env tether_model=elastic "
        "(repeatable)",
    )  # fmt: skip


def env_params(args: argparse.Namespace) -> TetherParams:
    """The TetherParams of ``--env`` overrides, checked against ``--scenario``; UserError if impossible."""
    from agents.config import env_params as build

    try:
        params = build(dict(args.env or []))
        get_scenario(args.scenario).check_fits(params)
    except ValueError as exc:
        raise UserError(f"--env: {exc}") from None
    return params


def single_thread_torch() -> None:
    """The small MLP runs fastest on one torch thread (and other processes share the cores)."""
    import torch

    torch.set_num_threads(1)
