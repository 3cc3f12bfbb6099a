"""model.json is checked field by field before anything is built: types, ranges, known values, nesting.

Each case edits a copy of the shipped ``ppo_default`` directory; the loader must answer with one line that
names the field, without making a single network layer (``torch.nn.Linear`` is made to fail).
"""

from __future__ import annotations

import io
import json
import pickle
import re
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.errors import UserError
from agents.learning.config import TrainConfig
from agents.learning.model_dir import VERSION_2_NAMES
from agents.learning.model_schema import (
    LOG_STD_INIT_RANGE,
    MAX_JSON_DEPTH,
    NET_ARCH_MAX_LAYERS,
    NET_ARCH_MAX_WIDTH,
    check_model_meta,
    json_depth,
)
from agents.learning.policies import MODELS_DIR, LearnedPolicy, interface_of, load_policy
from tether_env import TetherLibrationVectorEnv, TetherParams

Edit = Callable[[dict[str, Any]], None]


def _set(path: str, value: Any) -> Edit:
    """An edit that sets the dotted ``path`` of model.json to ``value``."""

    def edit(meta: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        node = meta
        for name in parents:
            node = node[name]
        node[last] = value

    return edit


def _both(first: Edit, second: Edit) -> Edit:
    def edit(meta: dict[str, Any]) -> None:
        first(meta)
        second(meta)

    return edit


def _model_copy(tmp_path: Path, edit: Edit | None = None, name: str = "ppo_default") -> Path:
    model = tmp_path / "m"
    shutil.copytree(MODELS_DIR / name, model)
    if edit is not None:
        meta = json.loads((model / "model.json").read_text())
        edit(meta)
        (model / "model.json").write_text(json.dumps(meta))
    return model


@pytest.fixture
def no_layers(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any network layer made from here on fails the test: the refusal must come before the build."""
    import torch

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("a network layer was built before model.json was refused")

    monkeypatch.setattr(torch.nn.Linear, "__init__", refuse)


def _add_key(meta: dict[str, Any]) -> None:
    meta["bogus_key"] = 1


def _remove_tracking_rate(meta: dict[str, Any]) -> None:
    del meta["interface"]["tracking_rate"]


def _old_step_limit_name(meta: dict[str, Any]) -> None:
    meta["interface"]["accel_step_limit_m_s2"] = 0.0


def _reversed_features(meta: dict[str, Any]) -> None:
    meta["interface"]["features"] = meta["interface"]["features"][::-1]


CASES = [
    # policy network: types, sizes, known activation
    ("policy.net_arch", [10**9, 10**9], "policy.net_arch[0] must be an integer in [1, 4096], got 1000000000"),
    ("policy.net_arch", [-5], "policy.net_arch[0] must be an integer in [1, 4096], got -5"),
    ("policy.net_arch", [30000, 30000], "policy.net_arch[0] must be an integer in [1, 4096], got 30000"),
    ("policy.net_arch", [64.9, 64.2], "policy.net_arch[0] must be an integer in [1, 4096], got 64.9"),
    ("policy.net_arch", [64.0, 64.0], "policy.net_arch[0] must be an integer"),
    ("policy.net_arch", ["64", "64"], "policy.net_arch[0] must be an integer in [1, 4096], got '64'"),
    ("policy.net_arch", [True], "policy.net_arch[0] must be an integer"),
    ("policy.net_arch", [], "policy.net_arch must list 1 to 8 hidden layer sizes, got 0"),
    ("policy.net_arch", [8] * 9, "policy.net_arch must list 1 to 8 hidden layer sizes, got 9"),
    ("policy.net_arch", 64, "policy.net_arch must be a list of hidden layer sizes, got 64"),
    ("policy.log_std_init", "nan", "policy.log_std_init must be a finite number in [-10, 2], got 'nan'"),
    ("policy.log_std_init", 1e308, "policy.log_std_init must be a finite number in [-10, 2], got 1e+308"),
    ("policy.log_std_init", 10**400, "policy.log_std_init must be a finite number in [-10, 2], got 1000"),
    ("policy.log_std_init", float("nan"), "policy.log_std_init must be a finite number in [-10, 2], got nan"),
    ("policy.activation", "relu", "policy.activation must be 'tanh', got 'relu'"),
    # agent interface: known kind and features, ranges
    ("interface.kind", "other", "interface.kind must be one of 'target_length', 'reel_command', got 'other'"),
    ("interface.features", ["bogus"], "interface.features[0] must be a feature name"),
    (
        "interface.tracking_rate",
        1e300,
        "interface.tracking_rate must be a finite number in (0, 0.1], got 1e+300",
    ),
    ("interface.tracking_rate", 0, "interface.tracking_rate must be a finite number in (0, 0.1]"),
    ("interface.tracking_rate", "fast", "interface.tracking_rate must be a finite number"),
    ("interface.target_range", -1.0, "interface.target_range must be a finite number in (0, 1000]"),
    ("interface.cap_share", 2, "interface.cap_share must be a finite number in (0, 1], got 2"),
    ("interface.accel_step_limit", -1.0, "interface.accel_step_limit must be a finite number in [0, 1]"),
    ("interface.accel_step_limit", "0", "interface.accel_step_limit must be a finite number in [0, 1], got '0'"),
    ("interface.target_shape", "cubic", "interface.target_shape must be one of 'linear', 'quadratic'"),
    ("interface.extra", 1, "interface.extra is not a known key of interface"),
    # spaces, scenario, files, other known values
    ("action_space.shape", [1e8], "action_space.shape[0] must be an integer in [1, 1024], got 1e+08"),
    ("action_space.shape", [2], "action_space.shape must be [1] (what the agent interface implies), got [2]"),
    ("action_space.high", [5.0], "action_space.high[0] must be a finite number in [1, 1]"),
    ("policy_observation_space.shape", [12], "policy_observation_space.shape must be [13]"),
    ("policy_observation_space.low", [0.0], "policy_observation_space.low must hold 13 numbers (shape [13]), got 1"),
    ("observation_space.low", ["x"], "observation_space.low[0] must be a finite number, got 'x'"),
    ("scenario", "bogus", "scenario must be one of 'hard', 'paper', got 'bogus'"),
    ("files.model", "../other/model.zip", "files.model must be 'model.zip'"),
    ("files.model", "/etc/passwd", "files.model must be 'model.zip'"),
    ("base_policy", "bogus", "base_policy must be one of 'none', 'yoyo_finish', got 'bogus'"),
    ("algorithm", "DDPG", "algorithm must be one of 'PPO', 'SAC', 'TQC', 'CrossQ', 'RecurrentPPO', got 'DDPG'"),
    ("env_id", "Other-v0", "env_id must be one of"),
    ("normalization.normalize_reward", "yes", "normalization.normalize_reward must be true or false, got 'yes'"),
    ("normalization.file", "../stats.json", "normalization.file must be 'normalization.json'"),
    ("env_params.altitude", "high", "env_params.altitude must be a finite number, got 'high'"),
    ("env_params.tether_model", 1, "env_params.tether_model must be a string"),
    ("env_params.altitude", 10**400, "env_params.altitude must be a finite number, got 1000"),
    ("env_params.bogus", 1.0, "env_params.bogus is not a known key of env_params"),
    ("sensor", {"bogus": 1.0}, "sensor.bogus is not a known key of sensor"),
    ("estimator", "magic", "estimator must be one of 'kalman', 'difference', got 'magic'"),
    ("reward_config.roll_weight", [1], "reward_config.roll_weight must be a finite number"),
    ("training.timesteps", 1.5, "training.timesteps must be an integer"),
    ("training.config", [], "training.config must be an object"),
]


def _edit_of(field: str, value: Any) -> Edit:
    return _set(field, value)


EDITS: list[tuple[str, Edit, str]] = [
    *((f"{field}={value!r}"[:60], _edit_of(field, value), message) for field, value, message in CASES),
    ("unknown top-level key", _add_key, "bogus_key is not a known key of model.json"),
    ("missing key", _remove_tracking_rate, "interface.tracking_rate is missing"),
    ("a format-2 name in a format-3 record", _old_step_limit_name,
     "interface.accel_step_limit_m_s2 is not a known key"),
    ("features out of order", _reversed_features, "interface.features must list the interface's 13 features"),
    # each algorithm's own policy record
    ("SAC with PPO's policy record", _set("algorithm", "SAC"),
     "policy.log_std_init is not a known key of policy (unknown: ['log_std_init']; known: net_arch, activation)"),
    ("SAC with tanh", _both(_set("algorithm", "SAC"), _set("policy", {"net_arch": [64], "activation": "tanh"})),
     "policy.activation must be 'relu', got 'tanh'"),
    ("TQC without its quantiles", _both(_set("algorithm", "TQC"), _set("policy", {"net_arch": [64]})),
     "policy.n_quantiles is missing"),
    ("RecurrentPPO with a huge LSTM", _both(_set("algorithm", "RecurrentPPO"), _set("policy", {
        "net_arch": [64], "log_std_init": -2.0, "lstm_hidden_size": 10**6, "n_lstm_layers": 1})),
     "policy.lstm_hidden_size must be an integer in [1, 4096], got 1000000"),
    ("PPO with an LSTM", _set("policy.lstm_hidden_size", 64), "policy.lstm_hidden_size is not a known key of policy"),
    ("a replay buffer elsewhere", _set("files.replay_buffer", "../buffer.npz"),
     "files.replay_buffer must be 'replay_buffer.npz'"),
]


@pytest.mark.parametrize(("label", "edit", "message"), EDITS, ids=[label for label, _, _ in EDITS])
@pytest.mark.usefixtures("no_layers")
def test_each_bad_field_is_named_in_one_line(tmp_path: Path, label: str, edit: Edit, message: str) -> None:
    model = _model_copy(tmp_path, edit)
    with pytest.raises(UserError) as info:
        load_policy(model)
    text = str(info.value)
    assert text == f"{model / 'model.json'}: {text.split(': ', 1)[1]}" and "\n" not in text
    assert message in text, text
    assert len(text) < 600, text  # one line: the field, not the record


@pytest.mark.usefixtures("no_layers")
def test_json_nested_200000_deep_is_one_line(tmp_path: Path) -> None:
    model = _model_copy(tmp_path)
    text = (model / "model.json").read_text()
    deep = "[" * 200_000 + "]" * 200_000
    (model / "model.json").write_text(text.replace('"package_version"', f'"deep": {deep}, "package_version"', 1))
    with pytest.raises(UserError, match=r"model\.json is not valid JSON: it nests too deeply"):
        load_policy(model)


@pytest.mark.usefixtures("no_layers")
def test_json_nested_deeper_than_the_bound_is_refused(tmp_path: Path) -> None:
    # Under the parser's recursion limit, but deeper than any model.json needs.
    nested: Any = 1
    for _ in range(40):
        nested = [nested]
    model = _model_copy(tmp_path, _set("training.config.env", {"a": nested}))
    with pytest.raises(UserError, match=r"model\.json: nests \d+ levels deep; a model.json has at most 32"):
        load_policy(model)


@pytest.mark.usefixtures("no_layers")
def test_huge_numbers_and_files_are_refused_in_one_line(tmp_path: Path) -> None:
    model = _model_copy(tmp_path)
    text = (model / "model.json").read_text()
    (model / "model.json").write_text(re.sub(r'"timesteps": \d+', '"timesteps": ' + "9" * 5000, text, count=1))
    with pytest.raises(UserError, match=r"model\.json is not valid JSON: ValueError: Exceeds the limit"):
        load_policy(model)
    (model / "model.json").write_text(text + " " * (1 << 20))
    with pytest.raises(UserError, match=r"model\.json is 1,0\d\d,\d\d\d bytes; the model's metadata is at most"):
        load_policy(model)


def test_interface_faults_are_blamed_on_model_json_by_field() -> None:
    meta = json.loads((MODELS_DIR / "ppo_default" / "model.json").read_text())
    meta["interface"]["kind"] = "other"
    with pytest.raises(UserError) as info:
        interface_of(meta, TetherParams())
    assert str(info.value) == "model.json: interface.kind must be one of 'target_length', 'reel_command', got 'other'"
    meta["interface"]["kind"] = "target_length"
    meta["interface"]["cap_share"] = "most"
    with pytest.raises(UserError) as info:
        interface_of(meta, TetherParams())
    assert str(info.value) == "model.json: interface.cap_share must be a finite number in (0, 1], got 'most'"
    assert "tracking_rate" not in str(info.value)  # the field, not the whole record


class _Payload:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (print, ("never printed",))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_a_pickled_weights_file_is_refused_without_torchs_advice(tmp_path: Path) -> None:
    model = _model_copy(tmp_path)
    with zipfile.ZipFile(model / "model.zip") as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    buffer = io.BytesIO()
    pickle.dump(_Payload(), buffer)
    members["policy.pth"] = buffer.getvalue()
    with zipfile.ZipFile(model / "model.zip", "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    with pytest.raises(UserError) as info:
        load_policy(model)
    text = str(info.value)
    assert "policy.pth is not a plain weights file" in text and "refused for safety" in text
    assert "weights_only" not in text and "False" not in text and "\n" not in text


def test_a_format_2_record_is_checked_after_its_translation(tmp_path: Path) -> None:
    """ppo_elastic's record in format 2's names (units in the interface's names): it loads, and acts the same."""

    def to_format_2(meta: dict[str, Any]) -> None:
        old_names = {new: old for old, new in VERSION_2_NAMES["interface"].items()}
        meta["interface"] = {old_names.get(k, k): v for k, v in meta["interface"].items()}
        meta["normalization"] = {"reward": meta["normalization"]["normalize_reward"], "file": "normalization.json"}
        meta["format_version"] = 2

    params = TetherParams(tether_model="elastic")
    shipped = load_policy("ppo_elastic", params)
    renamed = load_policy(_model_copy(tmp_path, to_format_2, "ppo_elastic"), params)
    assert isinstance(renamed, LearnedPolicy) and renamed.interface == shipped.interface
    assert renamed.interface.accel_step_limit == 0.00021
    obs, _ = TetherLibrationVectorEnv(num_envs=16, scenario="hard", params=params).reset(seed=3)
    np.testing.assert_array_equal(renamed.predict(obs)[0], shipped.predict(obs)[0])


def test_a_version_1_record_is_checked_after_its_translation(tmp_path: Path) -> None:
    def to_version_1(meta: dict[str, Any]) -> None:
        for key in ("interface", "policy", "normalization", "env_id", "observation_mode", "estimator", "sensor"):
            meta.pop(key, None)
        meta.update(format_version=1, action_map="target_length", obs_features="phase", action_repeat=1,
                    normalize_obs=False, normalize_reward=True, residual_scale=0.2)  # fmt: skip
        meta["files"]["vecnormalize"] = "vecnormalize.pkl"

    model = _model_copy(tmp_path, to_version_1)
    policy = load_policy(model)
    obs, _ = TetherLibrationVectorEnv(num_envs=16, scenario="hard").reset(seed=4)
    np.testing.assert_array_equal(policy.predict(obs)[0], load_policy("ppo").predict(obs)[0])
    meta = json.loads((model / "model.json").read_text())
    meta["training"]["config"]["net_arch"] = [10**9]
    (model / "model.json").write_text(json.dumps(meta))
    with pytest.raises(UserError, match=r"policy\.net_arch\[0\] must be an integer in \[1, 4096\]"):
        load_policy(model)


def test_train_config_shares_the_network_limits() -> None:
    assert TrainConfig(net_arch=(NET_ARCH_MAX_WIDTH,) * NET_ARCH_MAX_LAYERS).net_arch == (4096,) * 8
    assert TrainConfig(log_std_init=LOG_STD_INIT_RANGE[0]).log_std_init == -10.0
    with pytest.raises(ValueError, match=r"^net_arch\[1\] must be an integer in \[1, 4096\], got 4097$"):
        TrainConfig(net_arch=(64, NET_ARCH_MAX_WIDTH + 1))
    with pytest.raises(ValueError, match=r"^log_std_init must be a finite number in \[-10, 2\], got 2.5$"):
        TrainConfig(log_std_init=2.5)


# -- through the command line --------------------------------------------------------------------

CLI_CASES = [
    ("policy.net_arch", [10**9, 10**9], "policy.net_arch[0] must be an integer in [1, 4096]"),
    ("policy.log_std_init", "nan", "policy.log_std_init must be a finite number"),
    ("interface.tracking_rate", 1e300, "interface.tracking_rate must be a finite number in (0, 0.1]"),
    ("files.model", "../x.zip", "files.model must be 'model.zip'"),
    ("interface.kind", "other", "interface.kind must be one of 'target_length', 'reel_command'"),
]


@pytest.mark.parametrize(("field", "value", "message"), CLI_CASES, ids=[c[0] for c in CLI_CASES])
@pytest.mark.usefixtures("no_layers")
def test_evaluate_refuses_a_bad_model_json_in_one_line(
    cli: Any, one_line_error: Any, tmp_path: Path, field: str, value: Any, message: str
) -> None:
    model = _model_copy(tmp_path, _set(field, value))
    written = tmp_path / "episodes.json"
    result = cli("evaluate", "--policy", model, "--episodes", "1", "--json", written)
    one_line_error(result, "tether-rl: error:", "model.json", message)
    assert not written.exists()


@pytest.mark.usefixtures("no_layers")
def test_evaluate_refuses_deep_json_in_one_line(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    model = _model_copy(tmp_path)
    (model / "model.json").write_text("[" * 200_000 + "]" * 200_000)
    one_line_error(cli("evaluate", "--policy", model, "--episodes", "1"), "it nests too deeply")


def test_train_refuses_a_huge_network_before_writing(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    config = tmp_path / "big.yaml"
    config.write_text("net_arch: [1000000000, 1000000000]\n")
    out = tmp_path / "run"
    result = cli("train", "--config", config, "--out", out, "--no-progress")
    one_line_error(result, "net_arch[0] must be an integer in [1, 4096], got 1000000000")
    assert not out.exists()


def test_resume_from_a_bad_model_json_writes_nothing(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    model = _model_copy(tmp_path, _set("policy.net_arch", [10**9]))
    out = tmp_path / "continued"
    result = cli("train", "--resume", model, "--timesteps", "3000000", "--out", out, "--no-progress")
    one_line_error(result, "model.json: policy.net_arch[0] must be an integer in [1, 4096]")
    assert not out.exists()


@pytest.mark.parametrize("name", ["ppo_default", "ppo_e2e", "ppo_elastic", "ppo_measured"])
def test_every_shipped_model_json_passes_the_schema(name: str) -> None:
    meta = json.loads((MODELS_DIR / name / "model.json").read_text())
    check_model_meta(meta)
    assert json_depth(meta) <= MAX_JSON_DEPTH


def test_a_model_json_without_an_algorithm_is_ppo(tmp_path: Path) -> None:
    """Files made before the other algorithms have no ``algorithm``... or PPO's: both load as PPO."""
    model = _model_copy(tmp_path, lambda meta: meta.pop("algorithm"))
    policy = load_policy(model)
    assert policy.meta["algorithm"] == "PPO" and not policy.recurrent and not policy.off_policy
