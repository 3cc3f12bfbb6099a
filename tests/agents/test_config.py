"""TrainConfig: the shipped YAML, overlays, and clear errors for bad keys and values."""

from __future__ import annotations

import ast
import inspect
import itertools
import math
import re
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest

from agents.learning import config as config_module
from agents.learning.config import DEFAULT_CONFIG_PATH, TrainConfig, default_config, load_config
from tether_env import RewardConfig, TetherParams


def test_shipped_yaml_sets_every_field_and_validates() -> None:
    import yaml

    from agents.learning.algorithms import ALGO_KEYS

    data = yaml.safe_load(DEFAULT_CONFIG_PATH.read_text())
    others = {key for key, users in ALGO_KEYS.items() if "PPO" not in users}
    assert set(data) == {f.name for f in fields(TrainConfig)} - others, "ppo_default.yaml must list PPO's every key"
    config = default_config()
    assert config.params() == TetherParams(**config.env)
    assert isinstance(config.reward_config(), RewardConfig)


def test_defaults_are_the_shipped_run() -> None:
    assert TrainConfig() == default_config()


def test_every_field_has_a_docstring() -> None:
    tree = ast.parse(inspect.getsource(config_module.TrainConfig))
    body = tree.body[0].body  # type: ignore[attr-defined]
    documented = set()
    for node, nxt in itertools.pairwise(body):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
            documented.add(node.target.id)  # type: ignore[union-attr]
    assert documented == {f.name for f in fields(TrainConfig)}


def test_yaml_round_trip(tmp_path: Path) -> None:
    config = TrainConfig(seed=7, net_arch=(32, 16), env={"control_interval": 5.0}, reward={"effort_weight": 0.1})
    path = tmp_path / "c.yaml"
    path.write_text(config.to_yaml())
    assert load_config(path) == config


def test_overlay_keeps_base_values_and_merges_env(tmp_path: Path) -> None:
    base = TrainConfig(env={"control_interval": 5.0}, learning_rate=1e-3)
    path = tmp_path / "c.yaml"
    path.write_text("total_timesteps: 1e5\nenv: {horizon_orbits: 2}\n")
    config = load_config(path, base=base)
    assert config.total_timesteps == 100_000  # "1e5" (a string to YAML 1.1) is accepted for an int
    assert config.learning_rate == 1e-3
    assert dict(config.env) == {"control_interval": 5.0, "horizon_orbits": 2}
    assert config.params().control_interval == 5.0 and config.params().horizon_orbits == 2


def test_replace_validates_again() -> None:
    with pytest.raises(ValueError, match=r"n_envs must be in \[1, 1,024\]"):
        TrainConfig().replace(n_envs=0)


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        ("gamma_typo: 0.9\n", "unknown config key(s) ['gamma_typo']"),
        ("gamma: 1.5\n", "gamma must be in (0, 1]"),
        ("learning_rate: .nan\n", "learning_rate must be finite"),
        ("learning_rate: fast\n", "learning_rate must be a number"),
        ("n_envs: 0\n", "n_envs must be in"),
        ("n_envs: 1000000000\n", "n_envs must be in"),
        ("n_steps: 2.5\n", "n_steps must be an integer"),
        ("total_timesteps: -3\n", "total_timesteps must be >= 1"),
        ("batch_size: 100000\n", "batch_size (100000) exceeds the rollout size"),
        ("net_arch: 64\n", "net_arch must be a list"),
        ("net_arch: [64, 0]\n", "net_arch[1] must be an integer in [1, 4096], got 0"),
        ("net_arch: [1000000000, 1000000000]\n", "net_arch[0] must be an integer in [1, 4096], got 1000000000"),
        ("net_arch: []\n", "net_arch must list 1 to 8 hidden layer sizes, got 0"),
        ("net_arch: [8, 8, 8, 8, 8, 8, 8, 8, 8]\n", "net_arch must list 1 to 8 hidden layer sizes, got 9"),
        ("log_std_init: 1.0e+308\n", "log_std_init must be a finite number in [-10, 2], got 1e+308"),
        ("normalize_reward: maybe\n", "normalize_reward must be true or false"),
        ("scenario: moon\n", "unknown scenario 'moon'"),
        ("base_policy: yoyo\n", "unknown base_policy 'yoyo'"),
        ("action_map: target_length\n", "unknown config key(s) ['action_map']"),
        ("eval_seed: 0\n", "overlap the training seeds"),
        ("env: {bogus: 1}\n", "unknown env key(s) ['bogus']"),
        ("env: {control_interval: -1}\n", "env: control_interval must be > 0"),
        ("env: {control_interval: abc}\n", "env.control_interval must be a number"),
        ("reward: {roll_weight: -1}\n", "reward: RewardConfig.roll_weight must be >= 0"),
        ("env: [1, 2]\n", "env must be a mapping"),
        ("[1, 2]\n", "must hold a mapping"),
        ("gamma: [\n", "is not valid YAML"),
        ("observation_mode: noisy\n", "unknown observation_mode 'noisy'"),
        ("observation_mode: measured\n", "observation_mode measured needs estimator: one of"),
        ("sensor: {angle_noise_std: 1.0e-3}\n", "sensor settings need observation_mode: measured"),
        ("estimator: kalman\n", "estimator 'kalman' needs observation_mode: measured"),
        (
            "observation_mode: measured\nestimator: kalman\nsensor: {angle_noise_std: -1}\n",
            "SensorParams.angle_noise_std must be >= 0",
        ),
        ("observation_mode: measured\nestimator: kalman\nsensor: {noise: 1}\n", "unknown sensor key(s) ['noise']"),
        (
            "observation_mode: measured\nestimator: kalman\nenv_id: TetherLibrationCapture-v0\nbase_policy: none\n",
            "has no measured mode yet",
        ),
        (
            "observation_mode: measured\nestimator: kalman\nenv: {tether_model: elastic}\n",
            "observation_mode 'measured' models the rigid tether only",
        ),
    ],
)
def test_bad_config_files_raise_clear_errors(tmp_path: Path, yaml_text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    with pytest.raises(ValueError) as info:
        load_config(path, base=default_config())
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="config file not found"):
        load_config(tmp_path / "nope.yaml")


def test_empty_file_is_the_base(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert load_config(path, base=default_config()) == default_config()


def test_to_dict_is_plain_data() -> None:
    d = TrainConfig().to_dict()
    assert isinstance(d["net_arch"], list) and isinstance(d["env"], dict)
    assert all(not (isinstance(v, float) and math.isnan(v)) for v in d.values())


def test_the_measured_config_is_the_shipped_one_on_measured_angles() -> None:
    from agents.learning.config import DEFAULT_CONFIG_PATH

    measured = load_config(DEFAULT_CONFIG_PATH.parent / "ppo_measured.yaml", base=default_config())
    assert measured.sensing().describe() == {
        "observation_mode": "measured", "estimator": "kalman",
        "sensor": {"angle_noise_std": 1e-3, "angle_bias": 0.0, "angle_bias_std": 0.0, "angle_quantization": 0.0,
                   "length_noise_std": 0.0, "reel_rate_noise_std": 0.0, "history": 300.0},
    }  # fmt: skip
    differ = {k for k, v in measured.to_dict().items() if v != default_config().to_dict()[k]}
    assert differ == {"observation_mode", "sensor", "estimator"}


def test_old_key_names_load_under_their_current_names(tmp_path: Path) -> None:
    """Run directories of earlier versions name the termination penalty violation_penalty."""
    old = tmp_path / "training_config.yaml"
    old.write_text("violation_penalty: 7.0\nroll_cost: 2.0\n")
    config = load_config(old)
    assert config.termination_penalty == 7.0 and "violation_penalty" not in config.to_dict()
    assert config.handover_objective() == RewardConfig(objective="capture_time", roll_cost=2.0, termination_penalty=7.0)
    with pytest.raises(ValueError, match="old name of termination_penalty"):
        TrainConfig.from_dict({"violation_penalty": 1.0, "termination_penalty": 2.0})


def test_shipped_model_training_configs_load() -> None:
    for path in sorted((DEFAULT_CONFIG_PATH.parents[1] / "models").glob("*/training_config.yaml")):
        assert load_config(path).termination_penalty == 12.0, path


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"interface_kind": "torque"}, "unknown interface_kind 'torque'"),
        ({"cap_share": 0.0}, "cap_share must be in (0, 1]"),
        ({"interface_kind": "reel_command"}, "kickstart 'pump' acts on a target length"),
        ({"target_range": 0.0}, "target_range must be in (0, 1000] m"),
        ({"kickstart": "optimal", "interface_kind": "reel_command"}, "kickstart_reference is the optimal teacher"),
        ({"kickstart_reference": "runs/ref"}, "kickstart_reference is the optimal teacher"),
    ],
)
def test_interface_and_teacher_combinations_are_one_line(changes: dict[str, Any], fragment: str) -> None:
    with pytest.raises(ValueError, match=re.escape(fragment)):
        TrainConfig(**changes)


ALGO_FILES = {"SAC": "sac.yaml", "TQC": "tqc.yaml", "CrossQ": "crossq.yaml", "RecurrentPPO": "recurrent_ppo.yaml"}


@pytest.mark.parametrize("algo", sorted(ALGO_FILES))
def test_each_algorithm_ships_a_config_from_scratch_with_its_budget(algo: str) -> None:
    from agents.learning.config import SHIPPED_CONFIGS, run_config

    path = DEFAULT_CONFIG_PATH.parent / ALGO_FILES[algo]
    assert SHIPPED_CONFIGS[algo] == path.name
    config = load_config(path, base=default_config())
    assert config == default_config(algo) == run_config(None, algo) == run_config(None, algo.upper())
    assert config.algo == algo and config.kickstart == "none" and config.base_policy == "none"
    assert config.env_id == "TetherLibrationCapture-v0" and not config.reward  # the capture env's own reward
    budget = f"Budget: {config.total_timesteps:,} env steps"
    assert budget in path.read_text(), f"{path.name} states its budget ({budget})"


def test_a_file_is_laid_over_the_shipped_config_of_its_algorithm(tmp_path: Path) -> None:
    from agents.learning.config import run_config

    path = tmp_path / "mine.yaml"
    path.write_text("algo: tqc\nlearning_rate: 1.0e-3\n")
    config = run_config(path)
    assert config == default_config("TQC").replace(learning_rate=1e-3) and config.algo == "TQC"
    # --algo replaces the file's algo key, and its shipped config is then the base.
    assert run_config(path, "SAC") == default_config("SAC").replace(learning_rate=1e-3)
    assert run_config(None) == run_config(None, "PPO") == default_config() == TrainConfig()
    with pytest.raises(ValueError, match=r"^config file .*mine.yaml: unknown algo 'ddpg'"):
        run_config(path, "ddpg")


def test_configs_made_before_the_algo_key_are_ppo() -> None:
    assert TrainConfig.from_dict({}).algo == "PPO"
    stored = {k: v for k, v in TrainConfig().to_dict().items() if k != "algo"}
    assert TrainConfig.from_dict(stored) == TrainConfig()


@pytest.mark.parametrize(("value", "kept"), [("auto", "auto"), ("AUTO_0.1", "auto_0.1"), (0.05, 0.05), ("2e-3", 2e-3)])
def test_entropy_coefficient_forms(value: object, kept: object) -> None:
    config = default_config("SAC").replace(ent_coef=value)
    assert config.ent_coef == kept
    assert yaml_round_trip(config) == config


def yaml_round_trip(config: TrainConfig) -> TrainConfig:
    import yaml

    return TrainConfig.from_dict(yaml.safe_load(config.to_yaml()))
