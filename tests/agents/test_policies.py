"""load_policy: the named policies, a trained model's save/load equality, and names that do not exist."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents.errors import UserError
from agents.learning import policies
from agents.learning.policies import LearnedPolicy, load_policy, policy_label
from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface

SMOKE_PARAMS = TetherParams(horizon_orbits=0.5)


def test_save_then_load_gives_identical_actions(tmp_path: Path) -> None:
    from agents.learning.config import TrainConfig
    from agents.learning.training import train

    config = TrainConfig(
        total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, base_policy="none",
        eval_every=0, checkpoint_every=0, env={"horizon_orbits": 0.5},
    )  # fmt: skip
    result = train(config, tmp_path / "run", progress=False)
    interface = AgentInterface(SMOKE_PARAMS)
    in_memory = LearnedPolicy(result.model.policy, interface)  # type: ignore[arg-type]
    loaded = load_policy(result.model_dir, SMOKE_PARAMS)  # type: ignore[arg-type]
    obs, _ = TetherLibrationVectorEnv(num_envs=64, scenario="hard").reset(seed=5)
    np.testing.assert_array_equal(in_memory.predict(obs)[0], loaded.predict(obs)[0])
    # The fast deterministic path equals SB3's predict on the same features.
    raw, _ = result.model.predict(interface.features(obs), deterministic=True)
    np.testing.assert_array_equal(loaded.predict(obs)[0], interface.command(raw, obs).astype(np.float32))
    # A stochastic action is a draw around the mean (log std -2: within a few 0.135 of it).
    stochastic, _ = loaded.predict(obs, deterministic=False)
    assert stochastic.shape == (64, 1) and not np.array_equal(stochastic, loaded.predict(obs)[0])


@pytest.mark.parametrize("name", ["yoyo", "pump", "zero"])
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


def test_unknown_name() -> None:
    with pytest.raises(UserError, match="unknown policy 'yoyoo'; choose one of yoyo, pump, zero, ppo"):
        load_policy("yoyoo")


def test_shipped_model_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(policies, "MODELS_DIR", tmp_path)
    with pytest.raises(UserError, match=r"shipped ppo model is missing.*tether-rl train.*--policies yoyo,zero"):
        load_policy("ppo")


def test_labels() -> None:
    assert policy_label("yoyo") == "yoyo"
    assert policy_label("runs/a/model") == "a/model"
    assert policy_label("runs/a/checkpoints/step_0000001024/model.zip") == "a/step_0000001024"
    assert policy_label("some/dir") == "dir"


def test_step_limited_model_carries_its_last_command_in_the_state(smoke_model: Path) -> None:
    """With the interface's step limit, predict's state is the last action: the next command moves the reel
    acceleration by at most the limit from it, and an episode start forgets it."""
    policy = load_policy(smoke_model, SMOKE_PARAMS)
    limit = 1e-5
    policy.interface = replace(policy.interface, accel_step_limit=limit)
    env = TetherLibrationVectorEnv(num_envs=8, params=SMOKE_PARAMS)
    obs, _ = env.reset(seed=4)
    gain = SMOKE_PARAMS.deploy_accel_gain

    def accel(a: np.ndarray, o: np.ndarray) -> np.ndarray:
        length = SMOKE_PARAMS.nominal_length + 100.0 * o[:, 4:5]
        return np.where(a >= 0, a * gain * length, a * SMOKE_PARAMS.brake_accel_limit)

    first, state = policy.predict(obs, episode_start=np.ones(8, dtype=bool))
    assert np.all(np.abs(accel(first.astype(np.float64), obs)) <= limit * (1 + 1e-5))
    second, state2 = policy.predict(obs, state=state, episode_start=np.zeros(8, dtype=bool))
    change = accel(second.astype(np.float64), obs) - accel(first.astype(np.float64), obs)
    assert np.all(np.abs(change) <= limit * 1.0001)
    again, _ = policy.predict(obs, state=state2, episode_start=np.ones(8, dtype=bool))
    np.testing.assert_array_equal(again, first)  # an episode start: limited from rest again


def test_hybrid_and_its_finisher_hold_one_interface(smoke_model: Path) -> None:
    """Setting a hybrid's interface sets its finisher's: the deployment cap the law's commands pass is the same."""
    from agents.learning.hybrid import YoYoFinisher
    from baselines.policy import SB3Policy

    network = load_policy(smoke_model, SMOKE_PARAMS).network
    policy = LearnedPolicy(network, AgentInterface(SMOKE_PARAMS), base_policy="yoyo_finish")
    assert isinstance(policy, SB3Policy) and isinstance(policy.finisher, YoYoFinisher)
    assert policy.finisher.interface is policy.interface
    policy.interface = replace(policy.interface, cap_share=0.5)
    assert policy.finisher.interface is policy.interface and policy.finisher.interface.cap_share == 0.5


@pytest.mark.parametrize("name", ["yoyo", "pump", "ppo"])
def test_every_policy_has_sb3s_shapes_and_checks(name: str) -> None:
    policy = load_policy(name)
    obs, _ = TetherLibrationVectorEnv(num_envs=3).reset(seed=2)
    batch, _ = policy.predict(obs, episode_start=np.ones(3, dtype=bool))
    single, _ = policy.predict(obs[0], episode_start=np.ones(1, dtype=bool))
    assert batch.shape == (3, 1) and single.shape == (1,) and batch.dtype == single.dtype == np.float32
    with pytest.raises(ValueError, match=r"shape \(6,\) or \(N, 6\)"):
        policy.predict(np.zeros(5))
    with pytest.raises(ValueError, match="episode_start must have 3 entries"):
        policy.predict(obs, episode_start=np.ones(2, dtype=bool))
