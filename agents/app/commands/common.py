"""What every ``tether-rl`` subcommand shares: the parser, argument types, env overrides, progress bars."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import fields
from typing import Any, NoReturn

from agents.app.commands.bounds import SENSOR_HISTORY
from agents.errors import UserError
from agents.sensing import Sensing
from agents.values import as_float, as_nonnegative_int, as_positive_float, as_positive_int
from tether_env import ESTIMATORS, OBSERVATION_MODES, SCENARIOS, SensorParams, TetherParams, get_scenario
from tether_env.task.models import tether_model_of


class _DefaultsHelpFormatter(argparse.HelpFormatter):
    """Help that names each option's default, where it has a meaningful one (not None or a flag's False);
    a list default is written as the command line takes it, comma-separated."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        if isinstance(action.default, (list, tuple)):
            listed = ",".join(str(item) for item in action.default).replace("%", "%%")
            return f"{text} (default: {listed})"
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
"""An integer >= 1 ('1000', '1e3' and '1_000' are accepted; read exactly, not through a float)."""
nonnegative_int = _arg_type(as_nonnegative_int)
"""An integer >= 0."""
positive_float = _arg_type(as_positive_float)
"""A finite number > 0."""
finite_float = _arg_type(as_float)
"""A finite number."""


def _as_nonnegative_float(name: str, value: Any) -> float:
    number = as_float(name, value)
    if number < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return number


nonnegative_float = _arg_type(_as_nonnegative_float)
"""A finite number >= 0."""

#: The sensor options: flag, SensorParams field, argument type, help.
SENSOR_OPTIONS = (
    ("--angle-noise", "angle_noise_std", nonnegative_float, "white noise std on each angle reading (rad)"),
    ("--angle-bias", "angle_bias", finite_float, "mean angle bias, known to the estimator (rad)"),
    ("--angle-bias-std", "angle_bias_std", nonnegative_float, "std of the per-episode angle bias (rad)"),
    ("--angle-quantization", "angle_quantization", nonnegative_float, "angle readout resolution (rad; 0: none)"),
    ("--length-noise", "length_noise_std", nonnegative_float, "white noise std on the encoder length (m)"),
    ("--reel-rate-noise", "reel_rate_noise_std", nonnegative_float, "white noise std on the reel rate (m/s)"),
    ("--sensor-history", "history", SENSOR_HISTORY,
     f"readings before t = 0 (s; default 300; {SENSOR_HISTORY.help})"),
)


def policy_names() -> str:
    """Every named policy, comma-separated, for help texts (from the registry of :mod:`agents.learning.policies`)."""
    from agents.learning.policies import POLICY_NAMES

    return ", ".join(POLICY_NAMES)


def spoken_list(items: Sequence[str]) -> str:
    """``a, b and c``."""
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} and {items[-1]}"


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
    where = f" {what}" if what else ""
    parser.add_argument(
        "--env", type=env_override, action="append", metavar="NAME=VALUE",
        help=f"override a TetherParams field{where}, e.g. --env control_interval=1 or --env tether_model=elastic "
        "(repeatable)",
    )  # fmt: skip


def add_sensor_arguments(parser: argparse.ArgumentParser, what: str, with_noise: bool = True) -> None:
    """The sensor options (``with_noise=False``: all but ``--angle-noise``, for a command that sweeps it)."""
    for flag, _, kind, text in SENSOR_OPTIONS:
        if with_noise or flag != "--angle-noise":
            parser.add_argument(flag, type=kind, default=None, help=f"{what}{text}")


def add_sensing_arguments(parser: argparse.ArgumentParser) -> None:
    """``--observation``, ``--estimator`` and the sensor options."""
    parser.add_argument(
        "--observation", choices=OBSERVATION_MODES, default="state",
        help="what the policies see: the exact state, or measured angles through --estimator",
    )  # fmt: skip
    parser.add_argument(
        "--estimator", choices=ESTIMATORS, default=None,
        help="with --observation measured: the state estimator every state policy runs through (default kalman)",
    )  # fmt: skip
    add_sensor_arguments(parser, "with --observation measured: ")


def sensor_fields(args: argparse.Namespace) -> dict[str, float]:
    """The SensorParams fields given on the command line."""
    return {field: value for flag, field, _, _ in SENSOR_OPTIONS
            if (value := getattr(args, flag[2:].replace("-", "_"), None)) is not None}  # fmt: skip


def sensor_params(fields_given: dict[str, float]) -> SensorParams:
    """SensorParams of the given fields; UserError naming the field if a value is impossible."""
    try:
        return SensorParams(**fields_given)
    except ValueError as exc:
        raise UserError(f"sensor: {exc}") from None


def sensing_of(args: argparse.Namespace, params: TetherParams) -> Sensing:
    """The :class:`~agents.sensing.Sensing` of ``--observation``, ``--estimator`` and the sensor options, for an
    env with ``params``; UserError for sensor options without ``--observation measured``, an impossible value
    or measured angles on the elastic tether."""
    given = sensor_fields(args)
    if args.observation != "measured":
        flags = [flag for flag, field, _, _ in SENSOR_OPTIONS if field in given]
        if args.estimator is not None:
            flags.insert(0, "--estimator")
        if flags:
            raise UserError(f"{', '.join(flags)} {'needs' if len(flags) == 1 else 'need'} --observation measured")
        return Sensing()
    check_rigid_tether(params)
    return Sensing("measured", sensor_params(given), args.estimator or "kalman")


def check_rigid_tether(params: TetherParams) -> None:
    """UserError for measured angles on the elastic tether (the sensors' history and the estimators model the
    rigid one)."""
    if not tether_model_of(params).measurable:
        raise UserError(
            "measured angles model the rigid tether only (the estimators integrate Eqs. (1)-(3)); "
            "leave out --env tether_model=elastic"
        )


def env_params(args: argparse.Namespace) -> TetherParams:
    """The TetherParams of ``--env`` overrides, checked against ``--scenario``; UserError if impossible."""
    from agents.learning.config import env_params as build

    try:
        params = build(dict(args.env or []))
        get_scenario(args.scenario).check_fits(params)
    except ValueError as exc:
        raise UserError(f"--env: {exc}") from None
    return params


def print_notes(label: str, notes: list[str]) -> None:
    """Print on stderr the notes on how a model's training env differs from this run's that a user can act on.

    Left out: differences in the fields that only score a run (``EVALUATION_ONLY_PARAMS`` of
    :mod:`agents.learning.model_dir`: the horizon, the capture bounds, the capture hold).  They change
    neither what the policy sees nor what it does, and they are expected: ppo_e2e, for one, was trained
    with a 1-orbit capture hold, and every evaluation with the env's defaults holds none.  Printed:
    differences in the tether model (a policy run on a tether it was not trained on) and in the sensor or
    estimator.  Every note, printed or not, stays in the results file of the run.
    """
    from agents.learning.model_dir import EVALUATION_ONLY_PARAMS

    for note in notes:
        if note.partition("=")[0] not in EVALUATION_ONLY_PARAMS:
            print(f"tether-rl: note: {label} was trained with {note}", file=sys.stderr)


def single_thread_torch() -> None:
    """The small MLP runs fastest on one torch thread (and other processes share the cores)."""
    import torch

    torch.set_num_threads(1)
