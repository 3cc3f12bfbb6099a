"""load_policy: names, model directories, save/load equality and clear errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from agents import policies
from agents.errors import UserError
from agents.policies import LearnedPolicy, load_policy
from agents.sb3_vec_env import map_action
from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams

SMOKE_PARAMS = TetherParams(horizon_orbits=0.5)


def _observations(n: int = 64) -> np.ndarray:
    env = TetherLibrationVectorEnv(num_envs=n, scenario="hard")
    obs, _ = env.reset(seed=5)
    return obs


def test_model_directory_layout(smoke_model: Path) -> None:
    assert {p.name for p in smoke_model.iterdir()} >= {"model.zip", "vecnormalize.pkl", "model.json"}
    meta = json.loads((smoke_model / "model.json").read_text())
    assert meta["format"] == "tether-rl-model" and meta["format_version"] == 1
    assert meta["observation_space"]["shape"] == [6] and len(meta["observation_space"]["low"]) == 6
    assert meta["action_space"] == {"type": "Box", "shape": [1], "dtype": "float32", "low": [-1.0], "high": [1.0]}
    assert meta["env_params"]["horizon_orbits"] == 0.5
    assert meta["action_map"] == "symmetric" and meta["scenario"] == "paper"  # the smoke config's
    assert meta["normalize_obs"] is True
    assert set(meta["reward_config"]) >= {"roll_weight", "pitch_weight", "length_weight"}
    training = meta["training"]
    assert training["kind"] == "final" and training["timesteps"] == 4096 and training["seed"] == 3
    assert training["config"]["total_timesteps"] == 4096
    assert {"git_commit", "command", "libraries", "wall_time_s"} <= set(training)


def test_loaded_model_acts_like_the_saved_one(smoke_model: Path) -> None:
    """The loaded policy reproduces SB3's own deterministic predict on the saved model and statistics."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    obs = _observations()
    model = PPO.load(smoke_model / "model.zip", device="cpu")
    stats = VecNormalize.load(str(smoke_model / "vecnormalize.pkl"), _DummyVec())
    raw, _ = model.predict(stats.normalize_obs(obs), deterministic=True)
    expected = map_action(raw, "symmetric", SMOKE_PARAMS, obs).astype(np.float32)
    policy = load_policy(smoke_model, SMOKE_PARAMS)
    assert isinstance(policy, LearnedPolicy)
    actions, state = policy.predict(obs)
    assert state is None and actions.shape == (64, 1) and actions.dtype == np.float32
    np.testing.assert_array_equal(actions, expected)
    single, _ = policy.predict(obs[3])
    assert single.shape == (1,)
    np.testing.assert_array_equal(single, expected[3])


def test_save_then_load_gives_identical_actions(tmp_path: Path) -> None:
    from agents.config import TrainConfig
    from agents.train import train

    config = TrainConfig(
        total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, normalize_obs=True,
        eval_every=0, checkpoint_every=0, env={"horizon_orbits": 0.5},
    )  # fmt: skip
    result = train(config, tmp_path / "run", progress=False)
    in_memory = LearnedPolicy(result.model, SMOKE_PARAMS, config.action_map, result.vecnormalize)
    loaded = load_policy(result.model_dir, SMOKE_PARAMS)  # type: ignore[arg-type]
    obs = _observations()
    np.testing.assert_array_equal(in_memory.predict(obs)[0], loaded.predict(obs)[0])
    # The fast deterministic path equals SB3's predict on the same normalized input.
    raw, _ = result.model.predict(result.vecnormalize.normalize_obs(obs), deterministic=True)  # type: ignore[union-attr]
    expected = map_action(raw, "symmetric", SMOKE_PARAMS, obs).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs)[0], expected)


class _DummyVec:
    """Just enough of a VecEnv for VecNormalize.load."""

    def __init__(self) -> None:
        from tether_env.env import action_space, observation_space

        self.num_envs = 1
        self.observation_space = observation_space(SMOKE_PARAMS)
        self.action_space = action_space()
        self.render_mode = None


@pytest.mark.parametrize("name", ["yoyo", "zero"])
def test_baselines_by_name(name: str) -> None:
    env = TetherLibrationVectorEnv(num_envs=5)
    obs, _ = env.reset(seed=0)
    for source in (None, TetherParams(), env):
        policy = load_policy(name, source)
        actions, _ = policy.predict(obs, episode_start=np.ones(5, dtype=bool))
        assert actions.shape == (5, 1) and np.all(np.abs(actions) <= 1)
    single = load_policy(name, TetherLibrationEnv())
    a, _ = single.predict(obs[0], episode_start=np.ones(1, dtype=bool))
    assert a.shape == (1,)
    if name == "zero":
        assert np.all(actions == 0)


# -- errors -------------------------------------------------------------------------------------


def _copy_model(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edit_meta(model_dir: Path, **changes: object) -> None:
    meta = json.loads((model_dir / "model.json").read_text())
    meta.update(changes)
    (model_dir / "model.json").write_text(json.dumps(meta))


def test_unknown_name() -> None:
    with pytest.raises(UserError, match="unknown policy 'yoyoo'; choose one of yoyo, zero, ppo"):
        load_policy("yoyoo")


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="model not found"):
        load_policy(str(tmp_path / "nothing" / "model.zip"))


def test_corrupt_zip(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    (model / "model.zip").write_bytes(b"this is not a zip file")
    with pytest.raises(UserError, match="not a readable Stable-Baselines3 PPO model"):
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


def test_other_action_space(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    _edit_meta(model, action_space={"type": "Box", "shape": [2], "low": [-1, -1], "high": [1, 1]})
    with pytest.raises(UserError, match="trained for the action space"):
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


def test_missing_vecnormalize(tmp_path: Path, smoke_model: Path) -> None:
    model = _copy_model(smoke_model, tmp_path / "m")
    (model / "vecnormalize.pkl").unlink()
    with pytest.raises(UserError, match="needs its statistics"):
        load_policy(model, SMOKE_PARAMS)


def test_shipped_model_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(policies, "SHIPPED_MODEL_DIR", tmp_path / "ppo_default")
    with pytest.raises(UserError, match=r"shipped PPO model is missing.*tether-rl train.*--policies yoyo,zero"):
        load_policy("ppo")
