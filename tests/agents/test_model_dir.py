"""The model directory: its format (version 3; 2 and 1 translated), loading without unpickling, clear errors."""

from __future__ import annotations

import base64
import io
import json
import pickle
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents.errors import UserError
from agents.learning.model_dir import MODEL_FORMAT_VERSION, VERSION_2_NAMES
from agents.learning.policies import SHIPPED_MODELS, LearnedPolicy, load_policy
from agents.learning.training.train import resume_config
from agents.sensing import STATE, Sensing
from tether_env import SensorParams, TetherParams

SMOKE_PARAMS = TetherParams(horizon_orbits=0.5)


def _copy_model(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edit_meta(model_dir: Path, **changes: object) -> None:
    meta = json.loads((model_dir / "model.json").read_text())
    meta.update(changes)
    (model_dir / "model.json").write_text(json.dumps(meta))


def test_model_directory_layout(smoke_model: Path) -> None:
    assert {p.name for p in smoke_model.iterdir()} == {"model.zip", "normalization.json", "model.json"}
    meta = json.loads((smoke_model / "model.json").read_text())
    assert meta["format"] == "tether-rl-model" and meta["format_version"] == MODEL_FORMAT_VERSION == 3
    assert meta["observation_space"]["shape"] == [6] and meta["policy_observation_space"]["shape"] == [13]
    assert meta["action_space"] == {"type": "Box", "shape": [1], "dtype": "float32", "low": [-1.0], "high": [1.0]}
    assert meta["env_params"]["horizon_orbits"] == 0.5
    assert meta["interface"]["kind"] == "target_length" and meta["base_policy"] == "none"
    assert meta["policy"] == {"net_arch": [64, 64], "log_std_init": -2.0, "activation": "tanh"}
    assert meta["normalization"] == {"normalize_reward": True, "file": "normalization.json"}
    stats = json.loads((smoke_model / "normalization.json").read_text())
    assert stats["norm_reward"] is True and stats["obs_rms"] is None and stats["ret_rms"]["count"] > 0
    training = meta["training"]
    assert training["kind"] == "final" and training["timesteps"] == 4096 and training["seed"] == 3
    assert {"git_commit", "command", "libraries", "wall_time_s"} <= set(training)


def test_loaded_policy_equals_sb3s_own_predict(smoke_model: Path) -> None:
    """The weights-only load acts exactly like SB3's PPO.load of the same zip (trusted here: our own file)."""
    from stable_baselines3 import PPO

    from tether_env import TetherLibrationVectorEnv
    from tether_env.envs.interface import AgentInterface

    env = TetherLibrationVectorEnv(num_envs=64, scenario="hard", params=SMOKE_PARAMS)
    obs, _ = env.reset(seed=5)
    interface = AgentInterface(SMOKE_PARAMS)
    model = PPO.load(smoke_model / "model.zip", device="cpu")
    raw, _ = model.predict(interface.features(obs), deterministic=True)
    expected = interface.command(raw, obs).astype(np.float32)
    policy = load_policy(smoke_model, SMOKE_PARAMS)
    assert isinstance(policy, LearnedPolicy)
    actions, state = policy.predict(obs)
    assert state is None and actions.shape == (64, 1) and actions.dtype == np.float32
    # Same network, same weights; torch may order a float32 matmul differently per machine (1 ulp).
    np.testing.assert_allclose(actions, expected, rtol=1e-6, atol=1e-7)
    single, _ = policy.predict(obs[3])
    assert single.shape == (1,)
    np.testing.assert_allclose(single, expected[3], rtol=1e-6, atol=1e-7)


class _Marker:
    """Unpickling this creates a file: a stand-in for arbitrary code in a shared model folder."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (Path.write_text, (self.path, "pwned"))  # type: ignore[return-value]


def test_a_malicious_pickle_in_a_model_folder_is_never_run(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    marker = tmp_path / "marker.txt"
    payload = base64.b64encode(pickle.dumps(_Marker(marker))).decode()
    # SB3's "data" entry stores non-JSON objects as base64 pickles: plant one there, and a .pkl beside it.
    zip_path = model / "model.zip"
    with zipfile.ZipFile(zip_path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    data["observation_space"] = {":type:": "<class 'gymnasium.spaces.box.Box'>", ":serialized:": payload}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    (model / "vecnormalize.pkl").write_bytes(pickle.dumps(_Marker(marker)))
    policy = load_policy(model, SMOKE_PARAMS)
    assert isinstance(policy, LearnedPolicy)
    assert not marker.exists()
    # A weights file that is itself a pickle with code is refused, and nothing runs either.
    buffer = io.BytesIO()
    pickle.dump(_Marker(marker), buffer)
    members["policy.pth"] = buffer.getvalue()
    with zipfile.ZipFile(zip_path, "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Detected pickle protocol")  # torch notes the foreign file
        with pytest.raises(UserError, match=r"policy.pth is not a plain weights file"):
            load_policy(model, SMOKE_PARAMS)
    assert not marker.exists()


@pytest.mark.parametrize("name", sorted(SHIPPED_MODELS))
def test_shipped_models_load_with_their_training_record(name: str) -> None:
    sensing = Sensing("measured", SensorParams(angle_noise_std=1e-3), "kalman") if name == "ppo_measured" else STATE
    policy = load_policy(name, sensing=sensing)
    assert isinstance(policy, LearnedPolicy) and policy.meta["format_version"] == 3
    training = policy.meta["training"]
    assert training["kind"] == "best" and training["command"].startswith("tether-rl train")
    assert training["timesteps"] <= training["config"]["total_timesteps"] + training["config"]["n_steps"] * training[
        "config"
    ]["n_envs"]  # fmt: skip


def test_version_2_names_are_translated(tmp_path: Path, smoke_model: Path) -> None:
    """A format-2 model.json named the interface's settings with their units: it loads, and acts the same."""
    model = _copy_model(smoke_model, tmp_path / "m")
    meta = json.loads((model / "model.json").read_text())
    old_names = {new: old for old, new in VERSION_2_NAMES["interface"].items()}
    interface = {old_names.get(k, k): v for k, v in meta["interface"].items()}
    interface["accel_step_limit_m_s2"] = 1e-4
    renamed = {"termination_penalty": "violation_penalty"}
    config = {renamed.get(k, k): v for k, v in meta["training"]["config"].items()}
    (model / "model.json").write_text(json.dumps({**meta, "format_version": 2, "interface": interface,
                                                  "normalization": {"reward": True, "file": "normalization.json"},
                                                  "training": {**meta["training"], "config": config}}))  # fmt: skip
    assert "target_range_m" in interface and "violation_penalty" in config
    policy = load_policy(model, SMOKE_PARAMS)
    assert isinstance(policy, LearnedPolicy)
    assert policy.interface.target_range == meta["interface"]["target_range"]
    assert policy.interface.accel_step_limit == 1e-4
    assert policy.meta["normalization"] == meta["normalization"]
    assert resume_config(model)[0].termination_penalty == meta["training"]["config"]["termination_penalty"]


def test_version_1_with_a_removed_option_is_refused(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    _edit_meta(model, format_version=1, action_map="safe_cubic", obs_features="phase")
    with pytest.raises(UserError, match=r"action_map='safe_cubic' is a first-round option.*commit a0b2278"):
        load_policy(model, SMOKE_PARAMS)


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="model not found"):
        load_policy(str(tmp_path / "nothing" / "model.zip"))


def test_corrupt_zip(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    (model / "model.zip").write_bytes(b"this is not a zip file")
    with pytest.raises(UserError, match=r"policy.pth is not a plain weights file"):
        load_policy(model / "model.zip", SMOKE_PARAMS)


def test_missing_model_json(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    (model / "model.json").unlink()
    with pytest.raises(UserError, match=r"model\.json is missing"):
        load_policy(model, SMOKE_PARAMS)


def test_corrupt_model_json(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    (model / "model.json").write_text("{not json")
    with pytest.raises(UserError, match="is not valid JSON"):
        load_policy(model, SMOKE_PARAMS)


def test_other_observation_shape(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    _edit_meta(model, observation_space={"type": "Box", "shape": [7], "low": [0] * 7, "high": [1] * 7})
    with pytest.raises(UserError, match=r"observations of shape \(7,\), but this environment gives \(6,\)"):
        load_policy(model, SMOKE_PARAMS)


def test_weights_that_do_not_fit_the_described_network(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    _edit_meta(model, policy={"net_arch": [32], "log_std_init": -2.0, "activation": "tanh"})
    with pytest.raises(UserError, match=r"do not fit the network described in model.json"):
        load_policy(model, SMOKE_PARAMS)


def test_other_env_params_say_which(smoke_model: Path) -> None:
    with pytest.raises(UserError) as info:
        load_policy(smoke_model, TetherParams(horizon_orbits=0.5, control_interval=5.0, brake_accel_limit=0.2))
    message = str(info.value)
    assert "control_interval=10.0 (this env: 5.0)" in message
    assert "brake_accel_limit=0.1 (this env: 0.2)" in message
    assert "--env control_interval=10.0" in message


def test_evaluation_only_params_may_differ(smoke_model: Path) -> None:
    policy = load_policy(smoke_model, TetherParams())  # default 12-orbit horizon
    assert policy.notes == ["horizon_orbits=0.5 (this env: 12.0)"]


def test_newer_format(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    _edit_meta(model, format_version=99)
    with pytest.raises(UserError, match="newer tether-rl"):
        load_policy(model, SMOKE_PARAMS)
