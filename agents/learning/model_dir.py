"""The model directory: what a trained policy is on disk, and reading it back without running its code.

A model directory (format version 3) holds:

* ``model.json``: what the model is and was trained for: format and version, the algorithm (PPO, SAC, TQC,
  CrossQ or RecurrentPPO; a file without one is PPO's), the
  agent interface (:meth:`~tether_env.envs.interface.AgentInterface.describe`), the base policy
  (``"yoyo_finish"`` for the hybrid, ``"none"``), what it was shown (``observation_mode``, and in
  ``"measured"`` mode its ``estimator`` and ``sensor``; absent: the exact state), the policy network
  (hidden layers, activation, initial log std, the LSTM's or the quantile critics' sizes:
  :func:`agents.learning.algorithms.policy_record`), observation/feature/action spaces, env parameters, reward
  config, scenario, the normalization, package version and the training record;
* ``model.zip``: the Stable-Baselines3 / sb3-contrib save of the algorithm (``PPO.load``, ``SAC.load``, ...
  read it);
* ``normalization.json``: the running reward statistics of SB3's VecNormalize (for resuming), when
  training normalized rewards;
* ``replay_buffer.npz``: in an off-policy algorithm's checkpoints, its replay buffer (for resuming;
  :mod:`agents.learning.replay_buffer`, plain arrays).

Loading runs no pickle from the directory: the policy is rebuilt from ``model.json`` and only its
weights (``policy.pth``, and to resume the optimizers' ``*.optimizer.pth`` and the learned entropy
coefficient's ``pytorch_variables.pth``) are read from the zip, with ``torch.load(weights_only=True)``; SB3's
pickled entries of the zip and any ``*.pkl`` file are never opened, and the replay buffer is read with
``numpy.load(allow_pickle=False)``.  Version 1 directories (the first round's, with ``vecnormalize.pkl``) load
the same way when their options still exist; version 2 ones have their old key names translated
(:data:`VERSION_2_NAMES`: the interface's settings had their units in their names, the normalization
record its own name; the training record's config keys are translated where it is read,
``agents.learning.config_values.RENAMED_KEYS``).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from agents.errors import UserError
from agents.files import atomic_directory, json_default
from agents.learning.algorithms import network_kwargs, policy_class
from agents.learning.model_schema import (
    MODEL_FILE,
    NORMALIZATION_FILE,
    REPLAY_BUFFER_FILE,
    check_model_meta,
    check_policy,
)
from agents.learning.replay_buffer import save_replay_buffer
from agents.runinfo import package_version
from agents.sensing import Sensing
from tether_env import RewardConfig, TetherParams
from tether_env.envs.interface import AgentInterface
from tether_env.task.spaces import action_space, observation_space

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.policies import BasePolicy
    from stable_baselines3.common.vec_env import VecNormalize

MODEL_FORMAT = "tether-rl-model"
MODEL_FORMAT_VERSION = 3
META_FILE = "model.json"
#: Largest model.json read (the shipped ones are about 7 KB): a bigger file is refused before it is parsed.
MAX_META_BYTES = 1 << 20

#: TetherParams fields that change only the episode length or the capture test, not what the policy
#: sees or what its actions do: a model may be evaluated with other values of these.
EVALUATION_ONLY_PARAMS = frozenset(
    {"horizon_orbits", "capture_roll_amplitude", "capture_pitch_amplitude", "capture_length_error",
     "capture_hold_orbits"}
)  # fmt: skip
#: TetherParams fields of the tether model (rigid or elastic, its spring, the reel's slew limit): the
#: observation and the action mean the same on every model, so a model may be evaluated on another one
#: (how a policy trained on one tether fares on the other is a question worth asking); a note says so.
TETHER_MODEL_PARAMS = frozenset({"tether_model", "axial_stiffness", "axial_damping_ratio", "reel_jerk_limit"})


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
    env_id: str,
    interface: AgentInterface,
    base_policy: str,
    policy: dict[str, Any],
    reward: RewardConfig,
    scenario: str,
    normalize_reward: bool,
    training: dict[str, Any],
    sensing: dict[str, Any] | None = None,
    algorithm: str = "PPO",
    replay_buffer: bool = False,
) -> dict[str, Any]:
    """The content of ``model.json``; ``policy``: the network's record
    (:func:`agents.learning.algorithms.policy_record`); ``sensing``: what the agent was shown in training
    (:meth:`agents.sensing.Sensing.describe`; default: the exact state); ``replay_buffer``: whether the
    directory holds one."""
    params = interface.params
    shown = sensing if sensing is not None else {"observation_mode": "state", "estimator": None, "sensor": None}
    return {
        "format": MODEL_FORMAT,
        "format_version": MODEL_FORMAT_VERSION,
        "algorithm": algorithm,
        "env_id": env_id,
        "interface": interface.describe(),
        "base_policy": base_policy,
        "observation_mode": shown["observation_mode"],
        "estimator": shown["estimator"],
        "sensor": shown["sensor"],
        "policy": policy,
        "observation_space": space_to_dict(observation_space(params)),
        "policy_observation_space": space_to_dict(interface.feature_space),
        "action_space": space_to_dict(action_space()),
        "env_params": asdict(params),
        "reward_config": asdict(reward),
        "scenario": scenario,
        "normalization": {
            "normalize_reward": normalize_reward,
            "file": NORMALIZATION_FILE if normalize_reward else None,
        },
        "files": {"model": MODEL_FILE, **({"replay_buffer": REPLAY_BUFFER_FILE} if replay_buffer else {})},
        "package_version": package_version(),
        "training": training,
    }


def save_model_dir(
    path: Path, model: BaseAlgorithm, vecnormalize: VecNormalize | None, metadata: dict[str, Any]
) -> Path:
    """Write ``model.zip``, ``normalization.json`` (if any), the replay buffer (if ``metadata`` lists one) and
    ``model.json`` as the directory ``path``.

    The directory appears whole (:func:`agents.files.atomic_directory`): it is written into a
    temporary folder next to ``path`` and renamed onto it, so that a process killed during the save
    leaves the previous ``path`` (or none), never a checkpoint that loads half.
    """
    path = Path(path)
    with atomic_directory(path) as tmp:
        model.save(tmp / MODEL_FILE)
        if vecnormalize is not None:
            _write_json(tmp / NORMALIZATION_FILE, normalization_stats(vecnormalize))
        if "replay_buffer" in metadata["files"]:
            save_replay_buffer(model.replay_buffer, tmp / REPLAY_BUFFER_FILE)  # type: ignore[attr-defined]
        _write_json(tmp / META_FILE, metadata)
    return path


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=2, default=json_default) + "\n")


def normalization_stats(vecnormalize: VecNormalize) -> dict[str, Any]:
    """VecNormalize's running statistics as plain data."""

    def rms(stat: Any) -> dict[str, Any] | None:
        if stat is None:
            return None
        return {"mean": np.asarray(stat.mean).tolist(), "var": np.asarray(stat.var).tolist(), "count": stat.count}

    return {
        "norm_obs": bool(vecnormalize.norm_obs),
        "norm_reward": bool(vecnormalize.norm_reward),
        "ret_rms": rms(vecnormalize.ret_rms),
        "obs_rms": rms(vecnormalize.obs_rms) if vecnormalize.norm_obs else None,
        "clip_reward": float(vecnormalize.clip_reward),
        "gamma": float(vecnormalize.gamma),
        "epsilon": float(vecnormalize.epsilon),
    }


def restore_normalization(vecnormalize: VecNormalize, model_dir: Path) -> None:
    """Load ``normalization.json`` of ``model_dir`` into ``vecnormalize``'s reward statistics."""
    path = model_dir / NORMALIZATION_FILE
    data = _read_json(path, "the normalization statistics")
    ret = data.get("ret_rms") if isinstance(data, dict) else None
    try:
        vecnormalize.ret_rms.mean = np.asarray(ret["mean"], dtype=np.float64)  # type: ignore[index]
        vecnormalize.ret_rms.var = np.asarray(ret["var"], dtype=np.float64)  # type: ignore[index]
        vecnormalize.ret_rms.count = float(ret["count"])  # type: ignore[index]
    except (TypeError, KeyError, ValueError):
        raise UserError(f"{path} does not hold reward statistics (ret_rms mean, var, count)") from None


# -- reading -----------------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _read_json(path: Path, what: str, max_bytes: int | None = None) -> Any:
    if not path.is_file():
        raise UserError(f"{path} is missing: {what} is needed")
    try:
        if max_bytes is not None and path.stat().st_size > max_bytes:
            raise UserError(f"{path} is {path.stat().st_size:,} bytes; {what} is at most {max_bytes:,}")
        return json.loads(path.read_text())
    except RecursionError:
        raise UserError(f"{path} is not valid JSON: it nests too deeply") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # ValueError: bad JSON, or a 5,000-digit number
        raise UserError(f"{path} is not valid JSON: {_one_line(exc)}") from None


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


def read_model_meta(model_dir: Path) -> dict[str, Any]:
    """Read and check ``model.json``, returned in the current format's terms (a version 1 file is
    translated; options that no longer exist are refused, with the tag that still has them)."""
    meta_path = Path(model_dir) / META_FILE
    if not meta_path.is_file():
        if not (Path(model_dir) / MODEL_FILE).is_file():
            raise UserError(f"{model_dir} is not a model directory: it has no {MODEL_FILE} and no {META_FILE}")
        raise UserError(
            f"{meta_path} is missing: the model's metadata (what env it was trained for) is needed to run it; "
            "models made by `tether-rl train` have it"
        )
    meta = _read_json(meta_path, "the model's metadata", MAX_META_BYTES)
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise UserError(f"{meta_path} is not a tether-rl model description (no format: {MODEL_FORMAT!r})")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= MODEL_FORMAT_VERSION:
        raise UserError(
            f"{meta_path} has format_version {version!r}; this tether-rl reads versions 1 to {MODEL_FORMAT_VERSION}"
            + (" (made by a newer tether-rl?)" if isinstance(version, int) and version > MODEL_FORMAT_VERSION else "")
        )
    if version == 1:
        meta = _from_version_1(meta, meta_path)
    elif version == 2:
        meta = from_version_2(meta)
    try:
        check_model_meta(meta)  # every field, before anything is built from one
    except ValueError as exc:
        raise UserError(f"{meta_path}: {exc}") from None
    return {"algorithm": "PPO", **meta}  # files made before the other algorithms were PPO's


VERSION_2_NAMES = {
    "interface": {"target_range_m": "target_range", "tracking_rate_rad_s": "tracking_rate",
                  "accel_step_limit_m_s2": "accel_step_limit"},
    "normalization": {"reward": "normalize_reward"},
}  # fmt: skip
"""Format-2 keys of the ``interface`` and ``normalization`` records by their format-3 names (the names of the
:class:`AgentInterface` and ``TrainConfig`` fields they record)."""


def from_version_2(meta: dict[str, Any]) -> dict[str, Any]:
    """A format-2 ``model.json`` in format-3 terms: the keys of :data:`VERSION_2_NAMES` renamed."""
    out = {**meta}
    for record, names in VERSION_2_NAMES.items():
        if isinstance(out.get(record), dict):
            out[record] = {names.get(k, k): v for k, v in out[record].items()}
    return out


def _from_version_1(meta: dict[str, Any], meta_path: Path) -> dict[str, Any]:
    """A format-1 ``model.json`` in format-2 terms (UserError for first-round options that were removed)."""
    removed = {
        "action_map": ("target_length", meta.get("action_map")),
        "obs_features": ("phase", meta.get("obs_features", "raw")),
        "action_repeat": (1, meta.get("action_repeat", 1)),
        "normalize_obs": (False, meta.get("normalize_obs", False)),
    }
    for key, (kept, value) in removed.items():
        if value != kept:
            raise UserError(
                f"{meta_path}: {key}={value!r} is a first-round option that was removed (only {kept!r} remains); "
                "commit a0b2278 still has it"
            )
    training = meta.get("training")
    config = training.get("config") if isinstance(training, dict) else None
    config = config if isinstance(config, dict) else {}
    files = meta.get("files")
    # The first round's keys that format 2 says otherwise (or not at all); the schema checks the rest.
    first_round = {*removed, "normalize_reward", "residual_scale"}
    return {
        **{key: value for key, value in meta.items() if key not in first_round},
        "interface": AgentInterface(TetherParams()).describe(),
        "policy": {
            # Taken as they are: the schema check names a bad size or log std.
            "net_arch": config.get("net_arch", [64, 64]),
            "log_std_init": config.get("log_std_init", 0.0),
            "activation": "tanh",
        },
        "normalization": {"normalize_reward": meta.get("normalize_reward", False), "file": None},
        **({"files": {k: v for k, v in files.items() if k != "vecnormalize"}} if isinstance(files, dict) else {}),
    }


def check_compatible(meta: dict[str, Any], params: TetherParams, where: str = "model") -> list[str]:
    """Raise UserError if the model cannot run in an env with ``params``; returns notes on the
    differences that are allowed (fields in :data:`EVALUATION_ONLY_PARAMS` and :data:`TETHER_MODEL_PARAMS`)."""
    obs_space = space_to_dict(observation_space(params))
    m_obs = meta["observation_space"]
    if not isinstance(m_obs, dict) or list(m_obs.get("shape", [])) != obs_space["shape"]:
        shape = tuple(m_obs.get("shape", [])) if isinstance(m_obs, dict) else m_obs
        raise UserError(
            f"{where} was trained for observations of shape {shape}, but this environment gives "
            f"{tuple(obs_space['shape'])}"
        )
    trained = meta["env_params"]
    if not isinstance(trained, dict):
        raise UserError(f"{where}: env_params in {META_FILE} must be a mapping")
    current = asdict(params)
    unknown = sorted(set(trained) - set(current))
    if unknown:
        raise UserError(f"{where} was trained with env parameters this version does not know: {unknown}")
    errors: list[str] = []
    notes: list[str] = []
    defaults = asdict(TetherParams())
    for name, value in current.items():
        # A field the model's record lacks was added later: the model was trained with its default.
        was = trained.get(name, defaults[name])
        if not _same(was, value):
            text = f"{name}={was!r} (this env: {value!r})"
            (notes if name in EVALUATION_ONLY_PARAMS | TETHER_MODEL_PARAMS else errors).append(text)
    if errors:
        hint = " ".join(f"--env {t.split(' ')[0]}" for t in errors)
        raise UserError(
            f"{where} was trained with other env parameters: {', '.join(errors)}; evaluate it in its own env ({hint})"
        )
    if obs_space["low"] != m_obs.get("low", obs_space["low"]) or obs_space["high"] != m_obs.get(
        "high", obs_space["high"]
    ):
        raise UserError(f"{where} was trained with other observation bounds than this environment's")
    return notes


def check_sensing(meta: dict[str, Any], sensing: Sensing, where: str = "model") -> list[str]:
    """Raise UserError if a model cannot be shown what ``sensing`` shows; returns notes on the
    allowed differences.

    A model trained on the exact state runs on measured angles through an estimator (that is what
    the estimator is for).  A model trained on measured angles is refused an env in state mode, and
    notes tell where its estimator or sensor differ from the run's.
    """
    try:
        trained = Sensing.from_description(meta)
    except (TypeError, ValueError) as exc:
        raise UserError(f"{where}: its {META_FILE} has a bad sensing record: {_one_line(exc)}") from None
    if trained.measured and not sensing.measured:
        raise UserError(
            f"{where} was trained on measured angles (observation_mode 'measured', through the "
            f"{trained.estimator!r} estimator, {trained.label()}); this env gives the exact state "
            "(observation_mode 'state'): run it with --observation measured"
        )
    return trained.differences(sensing) if trained.measured else []


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return bool(a == b)


def read_weights(zip_path: Path, member: str = "policy.pth") -> dict[str, Any]:
    """A state dict from the SB3 zip, read with ``torch.load(weights_only=True)`` (no pickle runs)."""
    import torch

    if not zip_path.is_file():
        raise UserError(f"model file not found: {zip_path}")
    try:
        with zipfile.ZipFile(zip_path) as archive:
            raw = archive.read(member)
    except KeyError:
        raise UserError(f"cannot load {zip_path}: it has no {member} (not an SB3 model?)") from None
    except Exception as exc:  # BadZipFile, OSError, zlib.error, EOFError: the archive itself is damaged
        raise UserError(
            f"cannot load {zip_path}: {member} is not a plain weights file: the file is not a readable zip archive "
            f"({_one_line(exc)})"
        ) from None
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception:
        # Torch's own message advises retrying with weights_only=False, i.e. running the file's code:
        # never passed on for a file the user may not have made.
        raise UserError(
            f"cannot load {zip_path}: {member} is not a plain weights file (tensors only); it is refused for "
            "safety, since loading anything else could run code from the file"
        ) from None
    if not isinstance(state, dict):
        raise UserError(f"cannot load {zip_path}: {member} holds {type(state).__name__}, not a state dict")
    return state


def build_policy(meta: dict[str, Any], interface: AgentInterface) -> BasePolicy:
    """The policy network described by ``model.json`` (untrained weights): the algorithm's MLP policy, built
    with the keyword arguments training built it with (:func:`agents.learning.algorithms.network_kwargs`)."""
    algorithm = str(meta.get("algorithm", "PPO"))
    policy = meta.get("policy")
    try:
        check_policy("policy", policy, algorithm)  # the sizes are bounded before a layer is made
    except ValueError as exc:
        raise UserError(f"{META_FILE}: {exc}") from None
    assert isinstance(policy, dict)
    network: BasePolicy = policy_class(algorithm)(
        interface.feature_space, interface.action_space, lr_schedule=lambda _: 0.0, **network_kwargs(algorithm, policy)
    )
    return network


def load_policy_network(model_dir: Path, meta: dict[str, Any], interface: AgentInterface,
                        zip_path: Path | None = None) -> BasePolicy:  # fmt: skip
    """The trained policy network of a model directory (its weights only; nothing unpickled)."""
    policy = build_policy(meta, interface)
    path = zip_path if zip_path is not None else model_dir / MODEL_FILE
    state = read_weights(path)
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise UserError(
            f"model {model_dir}: the weights in {path.name} do not fit the network described in {META_FILE} "
            f"({_one_line(exc)[:200]})"
        ) from None
    policy.set_training_mode(False)
    return policy
