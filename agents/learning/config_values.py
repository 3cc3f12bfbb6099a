"""The values of a training config file: each key's type, the old keys' current names, the parameter tables.

:func:`coerce` turns one YAML value into the type its :class:`~agents.learning.config.TrainConfig` field
holds (integers as integers, never through float), :func:`build_params` one ``env``/``reward``/``sensor``
table into its frozen dataclass, each with one ``ValueError`` naming the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from agents.values import as_float, as_int

RENAMED_KEYS = {"violation_penalty": "termination_penalty"}
"""Config keys of earlier versions (run directories' ``training_config.yaml``, models' training records) by
their current names: one name per setting, the one :class:`tether_env.RewardConfig` uses."""


def renamed_keys(data: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` with the old keys of :data:`RENAMED_KEYS` under their current names (ValueError if both)."""
    out = dict(data)
    for old, new in RENAMED_KEYS.items():
        if old in out:
            check(new not in out, f"{old} is the old name of {new}: give only {new}")
            out[new] = out.pop(old)
    return out


INT_FIELDS = {
    "total_timesteps",
    "seed",
    "n_envs",
    "torch_threads",
    "n_steps",
    "batch_size",
    "n_epochs",
    "eval_every",
    "eval_episodes",
    "eval_seed",
    "checkpoint_every",
    "kickstart_steps",
    "kickstart_epochs",
    "lstm_hidden_size",
    "n_lstm_layers",
    "buffer_size",
    "learning_starts",
    "train_freq",
    "gradient_steps",
    "top_quantiles_to_drop_per_net",
    "learning_rate_half_life",
}
FLOAT_FIELDS = {
    "gamma",
    "gae_lambda",
    "learning_rate",
    "clip_range",
    "vf_coef",
    "max_grad_norm",
    "log_std_init",
    "clip_reward",
    "termination_penalty",
    "roll_cost",
    "accel_step_limit",
    "tau",
}
AUTO_FIELDS = {"ent_coef", "target_entropy"}
"""Numbers that may also be ``"auto"`` (SB3's learned entropy coefficient, its default target entropy);
``ent_coef`` also ``"auto_<initial value>"``, e.g. ``"auto_0.1"``."""
BOOL_FIELDS = {"normalize_reward"}
TABLES = ("env", "reward", "sensor")
STR_FIELDS = {"algo", "scenario", "base_policy", "env_id", "kickstart", "observation_mode", "estimator"}


def check(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def coerce(name: str, value: Any) -> Any:
    if name in INT_FIELDS:
        return as_int(name, value)
    if name in FLOAT_FIELDS:
        return as_float(name, value)
    if name in AUTO_FIELDS:
        return auto_or_float(name, value)
    if name in BOOL_FIELDS:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if name in STR_FIELDS:
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string, got {value!r}")
        return value
    if name == "net_arch":
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ValueError(f"net_arch must be a list of layer sizes, got {value!r}")
        return tuple(as_int("net_arch entry", v) for v in value)
    if name in ("env", "reward", "sensor"):
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise ValueError(f"{name} must be a mapping of field names to values, got {value!r}")
        return dict(value)
    return value  # pragma: no cover - every field is listed above


def auto_or_float(name: str, value: Any) -> float | str:
    """``value`` as a finite float, or as the text ``"auto"`` (``ent_coef`` also ``"auto_<number > 0>"``)
    (ValueError, naming ``name``)."""
    form = "'auto' or 'auto_<initial value > 0>'" if name == "ent_coef" else "'auto'"
    refusal = ValueError(f"{name} must be a finite number or {form}, got {value!r}")
    if isinstance(value, str) and value.strip().lower().startswith("auto"):
        text = value.strip().lower()
        if text == "auto":
            return text
        if name == "ent_coef" and text.startswith("auto_"):
            try:
                if as_float(name, text[len("auto_") :]) > 0:
                    return text
            except ValueError:
                pass
        raise refusal
    try:
        return as_float(name, value)
    except ValueError:
        raise refusal from None


def build_params(cls: Any, overrides: Mapping[str, Any], label: str, base: Any = None) -> Any:
    allowed = [f.name for f in fields(cls)]
    unknown = sorted(str(k) for k in overrides if k not in allowed)
    if unknown:
        raise ValueError(f"unknown {label} key(s) {unknown}; allowed: {allowed}")
    kwargs: dict[str, Any] = {}
    for key, value in overrides.items():
        default = getattr(cls, key, None)
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ValueError(f"{label}.{key} must be a string, got {value!r}")
            kwargs[key] = value
        else:
            kwargs[key] = as_float(f"{label}.{key}", value)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except ValueError as exc:
        raise ValueError(f"{label}: {exc}") from None
