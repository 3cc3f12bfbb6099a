"""What ``model.json`` may hold: each field's type, range and allowed values, checked before anything is built.

:func:`check_model_meta` walks a parsed ``model.json`` (format version 3, or an older file after
its translation to version 3's names) against the table below and raises ``ValueError`` with one line that
names the field, e.g.
``interface.tracking_rate must be a finite number in (0, 0.1], got 1e+300``.  Nothing is allocated
from the file's numbers before they pass, so a hostile or broken ``model.json`` cannot ask for a huge network.

The rules:

* types are exact: integers are JSON integers (not ``64.9``, ``64.0`` or ``"64"``), booleans are
  ``true``/``false``, numbers are finite (no ``NaN``/``Infinity``); a number field takes an integer too;
* unknown keys are refused everywhere except inside ``training`` (the free-form record of how the model
  was made: only its ``kind``, ``timesteps``, ``seed`` and ``config`` are typed), and nesting is at most
  :data:`MAX_JSON_DEPTH` deep;
* known values only: ``algorithm`` ``"PPO"``, ``env_id`` a registered env, ``scenario`` a registered
  scenario, ``base_policy`` ``"none"`` or ``"yoyo_finish"``, ``policy.activation`` ``"tanh"`` (the only
  activation the network builder makes), ``interface.kind`` ``"target_length"`` or ``"reel_command"``,
  ``interface.features`` exactly the interface's 13 feature names in order, ``files.model`` exactly
  ``"model.zip"`` (the weights are always read from the directory's own zip: no path redirection),
  ``normalization.file`` ``"normalization.json"`` or null;
* ranges, one definition shared with :class:`agents.learning.config.TrainConfig`: ``policy.net_arch`` 1 to
  :data:`NET_ARCH_MAX_LAYERS` hidden layers of 1 to :data:`NET_ARCH_MAX_WIDTH` units (the shipped models:
  64, 64), ``policy.log_std_init`` in :data:`LOG_STD_INIT_RANGE`; the interface's numbers in
  :data:`INTERFACE_RANGES` (see there why); ``action_space`` exactly the interface's output, a Box of shape
  [1] in [-1, 1]; ``policy_observation_space`` of shape [13].

``env_params``, ``reward_config`` and ``sensor`` take only the fields of :class:`~tether_env.TetherParams`,
:class:`~tether_env.RewardConfig` and :class:`~tether_env.SensorParams`, with the type of each field's default;
their ranges are those classes' own checks (and the env comparison of
:func:`agents.learning.model_dir.check_compatible`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, NoReturn

from tether_env import (
    ENV_ID,
    ENV_ID_CAPTURE,
    ESTIMATORS,
    OBSERVATION_MODES,
    SCENARIOS,
    SensorParams,
    TetherParams,
)
from tether_env.envs.interface import FEATURE_COUNT, FEATURE_NAMES, TARGET_SHAPES
from tether_env.envs.interface import KINDS as INTERFACE_KINDS

#: Deepest nesting of lists and objects a model.json may have (the format itself needs 5).
MAX_JSON_DEPTH = 32
#: Most hidden layers of ``net_arch`` (the shipped models have 2).
NET_ARCH_MAX_LAYERS = 8
#: Most units per hidden layer (the shipped models have 64; 4096 x 4096 float32 is 64 MiB a layer).
NET_ARCH_MAX_WIDTH = 4096
#: Closed range of the initial log standard deviation of the Gaussian policy: std 4.5e-5 to 7.4 for
#: actions in [-1, 1] (the shipped runs use -2 and -3).
LOG_STD_INIT_RANGE = (-10.0, 2.0)
#: Largest timestep count of a training record (a million times the shipped 2M-step runs' length).
MAX_RECORDED_TIMESTEPS = 10**12
#: The agent interface's numbers: (low, high, low is open).  ``target_range``: u = +-1 asks for the
#: nominal length +- this, at most the 1000-m nominal length itself; ``tracking_rate``: at most
#: 0.1 rad/s, a 10-s time constant, the control interval (the default 4.6e-3 rad/s asks for the deployment
#: limit at a 100-m error; far faster rates only saturate the command, and episodes end at the length
#: stops); ``cap_share``: a share of the static tension; ``accel_step_limit``: m/s^2, 0 for none, at most
#: 1 m/s^2 (ten times the 0.1 m/s^2 brake, beyond which a limit limits nothing).
INTERFACE_RANGES: dict[str, tuple[float, float, bool]] = {
    "target_range": (0.0, 1000.0, True),
    "tracking_rate": (0.0, 0.1, True),
    "cap_share": (0.0, 1.0, True),
    "accel_step_limit": (0.0, 1.0, False),
}

ENV_IDS = (ENV_ID, ENV_ID_CAPTURE)
BASE_POLICIES = ("none", "yoyo_finish")
ACTIVATIONS = ("tanh",)
MODEL_FILE = "model.zip"
NORMALIZATION_FILE = "normalization.json"

Check = Callable[[str, Any], object]
"""A check of one value at a path (``interface.cap_share``): raises ValueError; its result is unused."""


@dataclass(frozen=True)
class Key:
    """One key of a JSON object: its check and whether it must be there."""

    check: Check
    required: bool = True


# -- shared limits (also TrainConfig's) ------------------------------------------------------------


def check_net_arch(path: str, sizes: Any) -> tuple[int, ...]:
    """``sizes`` as hidden layer sizes: a list of 1 to NET_ARCH_MAX_LAYERS integers in [1, NET_ARCH_MAX_WIDTH]."""
    if isinstance(sizes, (str, bytes)) or not isinstance(sizes, (list, tuple)):
        raise ValueError(f"{path} must be a list of hidden layer sizes, got {show(sizes)}")
    if not 1 <= len(sizes) <= NET_ARCH_MAX_LAYERS:
        raise ValueError(f"{path} must list 1 to {NET_ARCH_MAX_LAYERS} hidden layer sizes, got {len(sizes)}")
    for index, size in enumerate(sizes):
        integer(f"{path}[{index}]", size, 1, NET_ARCH_MAX_WIDTH)
    return tuple(sizes)


def check_log_std_init(path: str, value: Any) -> float:
    """``value`` as an initial log std: a finite number in LOG_STD_INIT_RANGE."""
    return number(path, value, *LOG_STD_INIT_RANGE)


# -- elementary checks ---------------------------------------------------------------------------


def show(value: Any, limit: int = 60) -> str:
    """A value for a one-line message: its repr (floats as ``%g``), cut to ``limit`` characters."""
    text = f"{value:g}" if isinstance(value, float) else repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def join(path: str, name: Any) -> str:
    """The path of key ``name`` in the object at ``path`` (``interface.cap_share``; an odd name quoted)."""
    text = name if isinstance(name, str) and name.isidentifier() else show(name, 40)
    return f"{path}.{text}" if path else text


def _interval(low: float, high: float, low_open: bool) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}]"


def number(path: str, value: Any, low: float = -math.inf, high: float = math.inf, low_open: bool = False) -> float:
    """A finite JSON number (an integer is one too) in [low, high] (or (low, high])."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    # An integer beyond the float range is refused, not an OverflowError of math.isfinite.
    ok = ok and (math.isfinite(value) if isinstance(value, float) else abs(value) <= sys.float_info.max)
    if ok and ((low_open and value <= low) or value < low or value > high):
        ok = False
    if not ok:
        where = "" if (low, high) == (-math.inf, math.inf) else f" in {_interval(low, high, low_open)}"
        raise ValueError(f"{path} must be a finite number{where}, got {show(value)}")
    return float(value)


def integer(path: str, value: Any, low: int, high: int) -> int:
    """A JSON integer (not a float, text or boolean) in [low, high]."""
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise ValueError(f"{path} must be an integer in [{low}, {high}], got {show(value)}")
    return value


def choice(path: str, value: Any, allowed: Sequence[Any]) -> None:
    """One of ``allowed`` (compared with its type: ``true`` is not ``1``)."""
    if not any(type(value) is type(a) and value == a for a in allowed):
        options = ", ".join(show(a) for a in allowed)
        raise ValueError(f"{path} must be {'one of ' if len(allowed) > 1 else ''}{options}, got {show(value)}")


def string(path: str, value: Any, max_length: int = 1000) -> None:
    """A JSON string of at most ``max_length`` characters."""
    if not isinstance(value, str) or len(value) > max_length:
        raise ValueError(f"{path} must be a string of at most {max_length} characters, got {show(value)}")


def boolean(path: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{path} must be true or false, got {show(value)}")


def obj(path: str, value: Any, keys: Mapping[str, Key]) -> dict[str, Any]:
    """A JSON object with only ``keys``, each checked, the required ones present."""
    where = path or "model.json"
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be an object (a mapping of keys), got {show(value)}")
    unknown = sorted(str(k) for k in value if k not in keys)
    if unknown:
        first = join(path, unknown[0])
        raise ValueError(f"{first} is not a known key of {where} (unknown: {show(unknown)}; known: {', '.join(keys)})")
    for name, key in keys.items():
        full = join(path, name)
        if name in value:
            key.check(full, value[name])
        elif key.required:
            raise ValueError(f"{full} is missing (a required key of {where})")
    return value


def json_depth(value: Any) -> int:
    """How deep lists and objects nest in ``value`` (0 for a scalar), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is not None:
            deepest = max(deepest, depth)
            stack.extend((child, depth + 1) for child in children)
    return deepest


def _optional(check: Check) -> Check:
    def nullable(path: str, value: Any) -> None:
        if value is not None:
            check(path, value)

    return nullable


def _one_of(allowed: Sequence[Any]) -> Check:
    return lambda path, value: choice(path, value, allowed)


def _text(path: str, value: Any) -> None:
    string(path, value)


# -- sections ------------------------------------------------------------------------------------


def _box(
    shape: Sequence[int] | None = None, low: float | None = None, high: float | None = None, sized: bool = True
) -> Check:
    """A Box space (:func:`agents.learning.model_dir.space_to_dict`): exactly ``shape`` when given, finite
    bounds (exactly ``low``/``high`` everywhere when given), with ``sized`` one per element and low <= high."""

    def check_shape(path: str, value: Any) -> None:
        if not isinstance(value, list) or not 1 <= len(value) <= 2:
            raise ValueError(f"{path} must be a list of 1 or 2 sizes, got {show(value)}")
        for index, size in enumerate(value):
            integer(f"{path}[{index}]", size, 1, 1024)
        if shape is not None and value != list(shape):
            raise ValueError(f"{path} must be {list(shape)} (what the agent interface implies), got {show(value)}")

    def check_bound(exact: float | None) -> Check:
        def bound(path: str, value: Any) -> None:
            if not isinstance(value, list):
                raise ValueError(f"{path} must be a list of numbers, got {show(value)}")
            for index, item in enumerate(value):
                if exact is None:
                    number(f"{path}[{index}]", item)
                else:
                    number(f"{path}[{index}]", item, exact, exact)

        return bound

    keys = {
        "type": Key(_one_of(("Box",))),
        "shape": Key(check_shape),
        "dtype": Key(_one_of(("float32", "float64")), required=False),
        "low": Key(check_bound(low)),
        "high": Key(check_bound(high)),
    }

    def box(path: str, value: Any) -> None:
        obj(path, value, keys)
        if not sized:
            return
        size = math.prod(value["shape"])
        for side in ("low", "high"):
            if len(value[side]) != size:
                count = len(value[side])
                raise ValueError(f"{path}.{side} must hold {size} numbers (shape {value['shape']}), got {count}")
        for index, (a, b) in enumerate(zip(value["low"], value["high"], strict=True)):
            if a > b:
                raise ValueError(f"{path}.low[{index}] must not exceed {path}.high[{index}], got {show(a)} > {show(b)}")

    return box


def _features(path: str, value: Any) -> None:
    if not isinstance(value, list):
        raise ValueError(f"{path} must be a list of feature names, got {show(value)}")
    for index, name in enumerate(value):
        if name not in FEATURE_NAMES:
            raise ValueError(f"{path}[{index}] must be a feature name ({', '.join(FEATURE_NAMES)}), got {show(name)}")
    if value != list(FEATURE_NAMES):
        raise ValueError(
            f"{path} must list the interface's {FEATURE_COUNT} features in order ({', '.join(FEATURE_NAMES)}): "
            f"the network sees them all, got {show(value)}"
        )


def _interface_number(name: str) -> Check:
    low, high, low_open = INTERFACE_RANGES[name]
    return lambda path, value: number(path, value, low, high, low_open)


INTERFACE_KEYS = {
    "kind": Key(_one_of(INTERFACE_KINDS)),
    "target_range": Key(_interface_number("target_range")),
    "tracking_rate": Key(_interface_number("tracking_rate")),
    "cap_share": Key(_interface_number("cap_share")),
    "target_shape": Key(_one_of(TARGET_SHAPES), required=False),
    "accel_step_limit": Key(_interface_number("accel_step_limit"), required=False),
    "features": Key(_features, required=False),
}


def check_interface(path: str, value: Any) -> None:
    """``value`` as the agent interface record (:meth:`~tether_env.envs.interface.AgentInterface.describe`)."""
    # The kind first: another kind's keys would only be reported as unknown.
    if isinstance(value, dict) and "kind" in value:
        choice(f"{path}.kind", value["kind"], INTERFACE_KINDS)
    obj(path, value, INTERFACE_KEYS)


POLICY_KEYS = {
    "net_arch": Key(check_net_arch),
    "log_std_init": Key(check_log_std_init),
    "activation": Key(_one_of(ACTIVATIONS), required=False),
}


def check_policy(path: str, value: Any) -> None:
    """``value`` as the policy network record: ``net_arch``, ``log_std_init``, ``activation``."""
    obj(path, value, POLICY_KEYS)


def _fields_of(cls: Any) -> Check:
    """An object of ``cls``'s dataclass fields, each of its default's type (text, or a finite number)."""

    def scalar_check(default: Any) -> Check:
        if isinstance(default, str):
            return lambda path, value: string(path, value, 100)
        if isinstance(default, bool):
            return boolean
        return number

    def check(path: str, value: Any) -> None:
        keys = {}
        for f in fields(cls):
            default = f.default if f.default is not MISSING else None
            keys[f.name] = Key(scalar_check(default), required=False)
        obj(path, value, keys)

    return check


def _reward_record(path: str, value: Any) -> None:
    """The reward settings the model was trained with: a record, not used to run it, and it keeps the
    fields RewardConfig had then (some since renamed or removed), so any field name is taken, with a
    scalar value."""
    if not isinstance(value, dict) or len(value) > 64:
        raise ValueError(f"{path} must be an object of at most 64 reward settings, got {show(value)}")
    for name, item in value.items():
        if isinstance(item, str):
            string(join(path, name), item, 100)
        elif not isinstance(item, bool):
            number(join(path, name), item)


def _training(path: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise ValueError(f"{path} must be an object (the training record), got {show(value)}")
    typed: dict[str, Check] = {
        "kind": _text,
        "timesteps": lambda p, v: integer(p, v, 0, MAX_RECORDED_TIMESTEPS),
        "seed": lambda p, v: integer(p, v, 0, 2**64 - 1),
        "config": lambda p, v: v if isinstance(v, dict) else _not_object(p, v),
    }
    for name, check in typed.items():
        if name in value:
            check(f"{path}.{name}", value[name])


NORMALIZATION_KEYS = {"normalize_reward": Key(boolean), "file": Key(_optional(_one_of((NORMALIZATION_FILE,))))}


def _model_file(path: str, value: Any) -> None:
    """The weights are always read from the directory's own model.zip: the name is fixed, never a path."""
    if value != MODEL_FILE:
        raise ValueError(
            f"{path} must be {MODEL_FILE!r}, its own weights file (no other name, no path), got {show(value)}"
        )


FILES_KEYS = {"model": Key(_model_file)}


def _not_object(path: str, value: Any) -> NoReturn:
    raise ValueError(f"{path} must be an object, got {show(value)}")


MODEL_KEYS: dict[str, Key] = {
    "format": Key(_one_of(("tether-rl-model",))),
    "format_version": Key(lambda path, value: integer(path, value, 1, 3)),
    "algorithm": Key(_one_of(("PPO",))),
    "env_id": Key(_one_of(ENV_IDS), required=False),
    "interface": Key(check_interface),
    "base_policy": Key(_one_of(BASE_POLICIES)),
    "observation_mode": Key(_one_of(OBSERVATION_MODES), required=False),
    "estimator": Key(_optional(_one_of(ESTIMATORS)), required=False),
    "sensor": Key(_optional(_fields_of(SensorParams)), required=False),
    "policy": Key(check_policy),
    # The env's observation space: check_compatible compares its shape, then its bounds, with the env's.
    "observation_space": Key(_box(sized=False)),
    "policy_observation_space": Key(_box(shape=(FEATURE_COUNT,)), required=False),
    "action_space": Key(_box(shape=(1,), low=-1.0, high=1.0)),
    "env_params": Key(_fields_of(TetherParams)),
    "reward_config": Key(_reward_record, required=False),
    "scenario": Key(_one_of(tuple(sorted(SCENARIOS))), required=False),
    "normalization": Key(lambda path, value: obj(path, value, NORMALIZATION_KEYS), required=False),
    "files": Key(lambda path, value: obj(path, value, FILES_KEYS), required=False),
    "package_version": Key(lambda path, value: string(path, value, 100), required=False),
    # A note on a directory converted from format 1 (such a model is evaluated, not resumed).
    "converted": Key(_text, required=False),
    "training": Key(_training, required=False),
}
"""The keys of a model.json (format version 2) and what each may hold."""


def check_model_meta(meta: Any) -> None:
    """Raise ``ValueError`` naming the first field of ``meta`` (a parsed model.json) that breaks the schema."""
    depth = json_depth(meta)
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"nests {depth} levels deep; a model.json has at most {MAX_JSON_DEPTH}")
    obj("", meta, MODEL_KEYS)
