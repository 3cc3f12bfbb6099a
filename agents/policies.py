"""Policies by name or path, and the model directory format of trained PPO models.

:func:`load_policy` turns a spec into an object with Stable-Baselines3's
``predict(obs, state=None, episode_start=None, deterministic=True)`` that
returns the *environment's* normalized action:

* ``"yoyo"``: the note's yo-yo law (:class:`baselines.YoYoPolicy`);
* ``"zero"``: no reeling (:class:`baselines.ZeroPolicy`);
* ``"ppo"``: the shipped PPO model, ``agents/models/ppo_default/``;
* a path to a model directory, or to the ``model.zip`` inside one.

A model directory holds ``model.zip`` (the SB3 PPO model),
``vecnormalize.pkl`` (the VecNormalize statistics, when training normalized
observations or rewards) and ``model.json`` (what the model was trained for:
observation and action spaces, env parameters, reward, scenario, action map,
package version and the training record).  Loading checks ``model.json``
against the evaluation env and says what differs.
"""

from __future__ import annotations

import json
import math
import pickle
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from agents.errors import UserError
from agents.sb3_vec_env import (
    ACTION_MAPS,
    BASE_POLICIES,
    OBS_FEATURES,
    SAFE_TENSION_SHARE,
    combine_residual,
    feature_space,
    map_action,
    observation_features,
)
from tether_env import RewardConfig, TetherParams
from tether_env.env import action_space, observation_space

if TYPE_CHECKING:
    from stable_baselines3 import PPO
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import VecNormalize

MODEL_FORMAT = "tether-rl-model"
MODEL_FORMAT_VERSION = 1
MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
META_FILE = "model.json"

SHIPPED_MODEL_DIR = Path(__file__).resolve().parent / "models" / "ppo_default"
"""Where the shipped PPO model lives (the ``"ppo"`` policy)."""

BASELINE_NAMES = ("yoyo", "zero")
SHIPPED_NAME = "ppo"
POLICY_NAMES = (*BASELINE_NAMES, SHIPPED_NAME)

#: TetherParams fields that change only the episode length or the capture
#: test, not what the policy sees or what its actions do: a model may be
#: evaluated with other values of these.
EVALUATION_ONLY_PARAMS = frozenset(
    {"horizon_orbits", "capture_roll_amplitude", "capture_pitch_amplitude", "capture_length_error"}
)


# -- spaces as data ----------------------------------------------------------------------------


def space_to_dict(space: spaces.Space[Any]) -> dict[str, Any]:
    """A Box space as JSON data (type, shape, dtype, bounds)."""
    if not isinstance(space, spaces.Box):
        return {"type": type(space).__name__, "shape": list(space.shape or ())}
    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": [float(x) for x in np.asarray(space.low).ravel()],
        "high": [float(x) for x in np.asarray(space.high).ravel()],
    }


# -- saving ------------------------------------------------------------------------------------


def model_metadata(
    *,
    action_map: str,
    params: TetherParams,
    obs_features: str = "raw",
    base_policy: str = "none",
    residual_scale: float = 0.2,
    action_repeat: int = 1,
    reward: RewardConfig,
    scenario: str,
    normalize_obs: bool,
    normalize_reward: bool,
    training: dict[str, Any],
) -> dict[str, Any]:
    """The content of ``model.json``."""
    from agents.runinfo import package_version

    return {
        "format": MODEL_FORMAT,
        "format_version": MODEL_FORMAT_VERSION,
        "algorithm": "PPO",
        "action_map": action_map,
        "obs_features": obs_features,
        "base_policy": base_policy,
        "residual_scale": residual_scale,
        "action_repeat": action_repeat,
        "observation_space": space_to_dict(observation_space(params)),
        "policy_observation_space": space_to_dict(feature_space(obs_features, params, base_policy)),
        "action_space": space_to_dict(action_space()),
        "env_params": asdict(params),
        "reward_config": asdict(reward),
        "scenario": scenario,
        "normalize_obs": normalize_obs,
        "normalize_reward": normalize_reward,
        "files": {
            "model": MODEL_FILE,
            "vecnormalize": VECNORMALIZE_FILE if (normalize_obs or normalize_reward) else None,
        },
        "package_version": package_version(),
        "training": training,
    }


def save_model_dir(
    path: str | Path, model: BaseAlgorithm, vecnormalize: VecNormalize | None, metadata: dict[str, Any]
) -> Path:
    """Write ``model.zip``, ``vecnormalize.pkl`` (if any) and ``model.json`` (last) into ``path``."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    model.save(path / MODEL_FILE)
    if vecnormalize is not None:
        vecnormalize.save(str(path / VECNORMALIZE_FILE))
    elif (path / VECNORMALIZE_FILE).exists():
        (path / VECNORMALIZE_FILE).unlink()
    tmp = path / (META_FILE + ".tmp")
    tmp.write_text(json.dumps(metadata, indent=2, default=_json_default) + "\n")
    tmp.replace(path / META_FILE)
    return path


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


# -- loading -----------------------------------------------------------------------------------


def resolve_model_dir(spec: str | Path) -> Path:
    """The model directory named by a path to it or to its ``model.zip``."""
    path = Path(spec).expanduser()
    if path.is_dir():
        return path
    if path.is_file():
        if path.suffix != ".zip":
            raise UserError(f"{path} is not a model: give a model directory or its {MODEL_FILE}")
        return path.parent
    raise UserError(f"model not found: {path} (no such file or directory)")


def read_model_meta(model_dir: str | Path) -> dict[str, Any]:
    """Read and check ``model.json`` of a model directory."""
    model_dir = Path(model_dir)
    meta_path = model_dir / META_FILE
    if not meta_path.is_file():
        if not (model_dir / MODEL_FILE).is_file():
            raise UserError(f"{model_dir} is not a model directory: it has no {MODEL_FILE} and no {META_FILE}")
        raise UserError(
            f"{meta_path} is missing: the model's metadata (what env it was trained for) is needed to run it; "
            "models made by `tether-rl train` have it"
        )
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{meta_path} is not valid JSON: {_one_line(exc)}") from None
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise UserError(f"{meta_path} is not a tether-rl model description (no format: {MODEL_FORMAT!r})")
    version = meta.get("format_version")
    if not isinstance(version, int) or version > MODEL_FORMAT_VERSION:
        raise UserError(
            f"{meta_path} has format_version {version!r}; this tether-rl reads up to {MODEL_FORMAT_VERSION} "
            "(made by a newer tether-rl?)"
        )
    for key in ("action_map", "observation_space", "action_space", "env_params"):
        if key not in meta:
            raise UserError(f"{meta_path} lacks the key {key!r}")
    if meta["action_map"] not in ACTION_MAPS:
        raise UserError(f"{meta_path}: unknown action_map {meta['action_map']!r}; expected one of {list(ACTION_MAPS)}")
    if meta.get("base_policy", "none") not in BASE_POLICIES:
        raise UserError(
            f"{meta_path}: unknown base_policy {meta['base_policy']!r}; expected one of {list(BASE_POLICIES)}"
        )
    if meta.get("obs_features", "raw") not in OBS_FEATURES:
        raise UserError(
            f"{meta_path}: unknown obs_features {meta['obs_features']!r}; expected one of {list(OBS_FEATURES)}"
        )
    return meta


def check_compatible(meta: dict[str, Any], params: TetherParams, where: str = "model") -> list[str]:
    """Raise UserError if the model cannot run in an env with ``params``.

    Returns notes on differences that are allowed (fields in
    :data:`EVALUATION_ONLY_PARAMS`).
    """
    obs_space = space_to_dict(observation_space(params))
    act_space = space_to_dict(action_space())
    m_obs = meta["observation_space"]
    if not isinstance(m_obs, dict) or list(m_obs.get("shape", [])) != obs_space["shape"]:
        shape = tuple(m_obs.get("shape", [])) if isinstance(m_obs, dict) else m_obs
        raise UserError(
            f"{where} was trained for observations of shape {shape}, but this environment gives "
            f"{tuple(obs_space['shape'])}"
        )
    m_act = meta["action_space"]
    if not isinstance(m_act, dict) or _space_key(m_act) != _space_key(act_space):
        raise UserError(f"{where} was trained for the action space {_describe(m_act)}, but this environment has "
                        f"{_describe(act_space)}")  # fmt: skip
    trained = meta["env_params"]
    if not isinstance(trained, dict):
        raise UserError(f"{where}: env_params in {META_FILE} must be a mapping")
    current = asdict(params)
    unknown = sorted(set(trained) - set(current))
    if unknown:
        raise UserError(f"{where} was trained with env parameters this version does not know: {unknown}")
    errors: list[str] = []
    notes: list[str] = []
    for name, value in current.items():
        if name not in trained:
            continue
        old = trained[name]
        if _same(old, value):
            continue
        text = f"{name}={old!r} (this env: {value!r})"
        (notes if name in EVALUATION_ONLY_PARAMS else errors).append(text)
    if errors:
        hint = " ".join(f"--env {t.split(' ')[0]}" for t in errors)
        raise UserError(
            f"{where} was trained with other env parameters: {', '.join(errors)}; evaluate it in its own env ({hint})"
        )
    low, high = m_obs.get("low", obs_space["low"]), m_obs.get("high", obs_space["high"])
    if obs_space["low"] != low or obs_space["high"] != high:
        raise UserError(f"{where} was trained with other observation bounds than this environment's")
    return notes


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return bool(a == b)


def _space_key(d: dict[str, Any]) -> tuple[Any, ...]:
    return (d.get("type"), tuple(d.get("shape", [])), tuple(d.get("low", [])), tuple(d.get("high", [])))


def _describe(d: Any) -> str:
    if not isinstance(d, dict):
        return repr(d)
    return f"{d.get('type', '?')}(low={d.get('low')}, high={d.get('high')}, shape={tuple(d.get('shape', []))})"


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load_sb3_model(zip_path: Path) -> PPO:
    """Load an SB3 PPO zip for inference on the CPU; UserError if it is unreadable."""
    from stable_baselines3 import PPO

    if not zip_path.is_file():
        raise UserError(f"model file not found: {zip_path}")
    # Schedules are pickled functions: not needed to act, and fragile across Python versions.
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    try:
        return PPO.load(zip_path, device="cpu", custom_objects=custom)
    except Exception as exc:
        raise UserError(
            f"cannot load {zip_path}: not a readable Stable-Baselines3 PPO model ({_one_line(exc)})"
        ) from None


def load_vecnormalize(path: Path) -> VecNormalize:
    """Unpickle saved VecNormalize statistics; UserError if unreadable."""
    from stable_baselines3.common.vec_env import VecNormalize

    if not path.is_file():
        raise UserError(f"{path} is missing: the model was trained with normalization and needs its statistics")
    try:
        with path.open("rb") as fh:
            obj = pickle.load(fh)
    except Exception as exc:
        raise UserError(f"cannot read {path}: {_one_line(exc)}") from None
    if not isinstance(obj, VecNormalize):
        raise UserError(f"{path} does not hold VecNormalize statistics")
    return obj


class LearnedPolicy:
    """A trained PPO model acting in the env's action units.

    Applies the saved observation normalization (if the model was trained
    with it), the deterministic (mean) action by default, and the agent-side
    ``action_map``; returns float32 actions of shape ``(n, 1)`` (or ``(1,)``
    for a single observation).
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        params: TetherParams,
        action_map: str,
        normalizer: VecNormalize | None = None,
        meta: dict[str, Any] | None = None,
        name: str = "ppo",
        notes: list[str] | None = None,
        obs_features: str = "raw",
        base_policy: str = "none",
        residual_scale: float = 0.2,
        action_repeat: int = 1,
    ) -> None:
        if base_policy not in BASE_POLICIES:
            raise ValueError(f"unknown base_policy {base_policy!r}; choose one of {BASE_POLICIES}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.action_repeat = int(action_repeat)
        self._held = np.zeros((0, 1))
        self._since_decision = np.zeros(0, dtype=np.int64)
        self.base_policy = base_policy
        self.residual_scale = float(residual_scale)
        self._base: Any = None
        if base_policy == "yoyo":
            from baselines import YoYoPolicy

            self._base = YoYoPolicy(params)
        self._finisher: Any = None
        if base_policy == "yoyo_finish":
            from agents.hybrid import YoYoFinisher

            self._finisher = YoYoFinisher(params, SAFE_TENSION_SHARE)
        if action_map not in ACTION_MAPS:
            raise ValueError(f"unknown action_map {action_map!r}; choose one of {ACTION_MAPS}")
        if obs_features not in OBS_FEATURES:
            raise ValueError(f"unknown obs_features {obs_features!r}; choose one of {OBS_FEATURES}")
        self.obs_features = obs_features
        self.model = model
        self.params = params
        self.action_map = action_map
        self.normalizer = normalizer if normalizer is not None and normalizer.norm_obs else None
        self.meta = meta or {}
        self.name = name
        self.notes = notes or []

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        raw_batch = obs.reshape(1, -1) if single else obs
        batch = observation_features(raw_batch, self.obs_features, self.params)
        base_action = None
        start = None if episode_start is None else np.asarray(episode_start, dtype=np.bool_).reshape(-1)
        if self._base is not None:
            base, _ = self._base.predict(raw_batch, episode_start=start, deterministic=True)
            base_action = np.asarray(base, dtype=np.float64).reshape(-1, 1)
            batch = np.concatenate([batch, base_action.astype(np.float32)], axis=1)
        if self.normalizer is not None:
            batch = np.asarray(self.normalizer.normalize_obs(batch), dtype=np.float32)
        policy_action = self._policy_output(batch, start, deterministic)
        if base_action is None:
            mapped = map_action(policy_action, self.action_map, self.params, raw_batch.reshape(-1, 6))
            if self._finisher is not None:
                mapped = self._finisher.combine(raw_batch, mapped, start)
        else:
            mapped = combine_residual(
                base_action, policy_action, self.residual_scale, self.action_map, self.params, raw_batch.reshape(-1, 6)
            )
        actions = mapped.astype(np.float32)
        return (actions[0] if single else actions), state

    def _policy_output(
        self, batch: np.ndarray, episode_start: np.ndarray | None, deterministic: bool
    ) -> npt.NDArray[Any]:
        """The network's output, (n, 1); with ``action_repeat`` k > 1 it is computed at the
        first step of each episode and every k steps after, and held in between (as in training)."""
        n = batch.shape[0]
        if self.action_repeat == 1:
            return self._network_output(batch, deterministic)
        if self._held.shape[0] != n:
            self._held = np.zeros((n, 1))
            self._since_decision = np.zeros(n, dtype=np.int64)
            due = np.ones(n, dtype=np.bool_)
        else:
            due = self._since_decision >= self.action_repeat
            if episode_start is not None:
                due |= episode_start
        if due.any():
            self._held[due] = self._network_output(batch, deterministic)[due]
            self._since_decision[due] = 0
        self._since_decision += 1
        return self._held.copy()

    def _network_output(self, batch: np.ndarray, deterministic: bool) -> npt.NDArray[np.float64]:
        raw = self._mean_action(batch) if deterministic else None
        if raw is None:
            raw, _ = self.model.predict(batch, deterministic=deterministic)
        return np.asarray(raw, dtype=np.float64).reshape(-1, 1)

    def _mean_action(self, batch: np.ndarray) -> np.ndarray | None:
        """The Gaussian policy's mean, clipped to the action space: what SB3's
        deterministic ``predict`` returns, without its per-call overhead."""
        import torch
        from stable_baselines3.common.policies import ActorCriticPolicy

        policy = self.model.policy
        if (
            not isinstance(policy, ActorCriticPolicy)
            or policy.squash_output
            or not isinstance(self.model.action_space, spaces.Box)
        ):
            return None
        with torch.no_grad():
            features = policy.extract_features(torch.as_tensor(batch), policy.pi_features_extractor)
            assert isinstance(features, torch.Tensor)
            mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
        space = self.model.action_space
        return np.clip(mean.numpy(), space.low, space.high)


class BaselinePolicy:
    """A scripted baseline (``baselines.YoYoPolicy`` or ``ZeroPolicy``) under its policy name.

    Built from the evaluation env (or its parameters); the baselines size
    their per-sub-env state by the batch they are asked to act on.
    """

    def __init__(self, name: str, factory: Callable[[Any], Any], params: TetherParams, env: Any = None) -> None:
        self.name = name
        self.params = params
        self.notes: list[str] = []
        self.inner = factory(env if env is not None else params)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        actions, new_state = self.inner.predict(
            observation, state=state, episode_start=episode_start, deterministic=deterministic
        )
        return np.asarray(actions, dtype=np.float32), new_state


def _baseline_factory(name: str) -> Callable[[Any], Any]:
    try:
        import baselines
    except ImportError as exc:  # pragma: no cover - baselines ships with the package
        raise UserError(f"the {name!r} policy needs the baselines package: {_one_line(exc)}") from None
    cls = {"yoyo": "YoYoPolicy", "zero": "ZeroPolicy"}[name]
    factory = getattr(baselines, cls, None)
    if factory is None:
        raise UserError(f"the {name!r} policy is not available: baselines has no {cls}")
    return factory


def params_of(env_or_params: Any) -> TetherParams:
    """The TetherParams of an env (single, vector, SB3 adapter, wrapped) or of params themselves."""
    if isinstance(env_or_params, TetherParams):
        return env_or_params
    if env_or_params is None:
        return TetherParams()
    for candidate in (env_or_params, getattr(env_or_params, "unwrapped", None), getattr(env_or_params, "venv", None)):
        params = getattr(candidate, "params", None)
        if isinstance(params, TetherParams):
            return params
    raise TypeError(f"expected TetherParams or a tether env, got {type(env_or_params).__name__}")


def policy_label(spec: str | Path) -> str:
    """Short name of a policy spec for tables and plots."""
    text = str(spec)
    if text in POLICY_NAMES:
        return text
    path = Path(text)
    if path.suffix == ".zip":
        path = path.parent
    if path.name in ("model", "best_model") or path.parent.name == "checkpoints":
        # RUN/model, RUN/best_model, RUN/checkpoints/step_N: name the run too
        run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
        if run.name:
            return f"{run.name}/{path.name}"
    return path.name or text


def is_named_policy(spec: str | Path) -> bool:
    return str(spec) in POLICY_NAMES


def load_policy(spec: str | Path, env_or_params: Any = None) -> Any:
    """A policy with SB3's ``predict`` interface, acting in the env's action units.

    ``spec``: ``"yoyo"``, ``"zero"``, ``"ppo"`` (the shipped model) or a path
    to a model directory or its ``model.zip``.  ``env_or_params``: the
    evaluation env (single, vector or SB3 adapter) or its
    :class:`~tether_env.TetherParams` (default parameters if None).  Raises
    :class:`~agents.errors.UserError` for an unknown name, a missing or
    corrupt model, or a model trained for another env.
    """
    params = params_of(env_or_params)
    env = None if isinstance(env_or_params, TetherParams) or env_or_params is None else env_or_params
    text = str(spec)
    if text in BASELINE_NAMES:
        return BaselinePolicy(text, _baseline_factory(text), params, env=env)
    if text == SHIPPED_NAME:
        if not (SHIPPED_MODEL_DIR / MODEL_FILE).is_file():
            raise UserError(
                f"the shipped PPO model is missing ({SHIPPED_MODEL_DIR}); train one with `tether-rl train` "
                "and pass its model directory, or choose other policies (e.g. --policies yoyo,zero)"
            )
        return load_model_dir(SHIPPED_MODEL_DIR, params, name=SHIPPED_NAME)
    path = Path(text).expanduser()
    if not path.exists() and not _looks_like_path(text):
        raise UserError(
            f"unknown policy {text!r}; choose one of {', '.join(POLICY_NAMES)} or give a path to a model "
            f"directory or its {MODEL_FILE}"
        )
    zip_path = path if path.is_file() and path.suffix == ".zip" else None
    return load_model_dir(resolve_model_dir(path), params, name=policy_label(text), zip_path=zip_path)


def _looks_like_path(text: str) -> bool:
    return "/" in text or "\\" in text or text.endswith(".zip") or text.startswith((".", "~"))


def load_model_dir(
    model_dir: Path, params: TetherParams, name: str = "ppo", zip_path: Path | None = None
) -> LearnedPolicy:
    """Load a model directory as a :class:`LearnedPolicy` for an env with ``params``.

    ``zip_path``: the SB3 zip to load if not the directory's ``model.zip`` (its
    ``model.json`` and ``vecnormalize.pkl`` still come from ``model_dir``).
    """
    meta = read_model_meta(model_dir)
    notes = check_compatible(meta, params, where=f"model {model_dir}")
    model = load_sb3_model(zip_path if zip_path is not None else model_dir / MODEL_FILE)
    shape = tuple(model.observation_space.shape or ())
    features = str(meta.get("obs_features", "raw"))
    base_policy = str(meta.get("base_policy", "none"))
    expected = tuple(feature_space(features, params, base_policy).shape or ())
    if shape != expected:
        raise UserError(
            f"model {model_dir} ({MODEL_FILE}) takes observations of shape {shape}, but this environment gives "
            f"{tuple(observation_space(params).shape)}"
            + ("" if features == "raw" else f" (and {expected} after its {features!r} features)")
        )
    if tuple(model.action_space.shape or ()) != tuple(action_space().shape):
        raise UserError(f"model {model_dir} ({MODEL_FILE}) acts with shape {model.action_space.shape}, expected (1,)")
    normalizer = None
    if meta.get("normalize_obs"):
        normalizer = load_vecnormalize(model_dir / VECNORMALIZE_FILE)
    return LearnedPolicy(
        model,
        params,
        meta["action_map"],
        normalizer,
        meta=meta,
        name=name,
        notes=notes,
        obs_features=features,
        base_policy=base_policy,
        residual_scale=float(meta.get("residual_scale", 0.2)),
        action_repeat=int(meta.get("action_repeat", 1)),
    )


def predict_actions(policy: Any, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Deterministic actions of ``policy`` for a batch of observations (a convenience for tests)."""
    actions, _ = policy.predict(np.asarray(obs, dtype=np.float32), deterministic=True)
    return np.asarray(actions, dtype=np.float32)
