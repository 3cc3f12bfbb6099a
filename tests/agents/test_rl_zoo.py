"""RL Baselines3 Zoo trains on exactly what `tether-rl train` trains on for the end-to-end problem, with each
algorithm's shipped settings."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import tether_env
from agents.learning.algorithms import network_kwargs, policy_name
from agents.learning.config import default_config, load_config
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from agents.learning.training.envs import algorithm_kwargs, policy_record
from tether_env.envs.capture import TetherLibrationCaptureVectorEnv

ROOT = Path(__file__).resolve().parents[2]
ZOO_FILE = ROOT / "agents" / "configs" / "rl_zoo" / "ppo.yml"
E2E_FILE = ROOT / "agents" / "configs" / "ppo_e2e.yaml"
#: Each algorithm's RL Zoo file (rl_zoo3's algorithm name) and the shipped config it is the same run as.
ZOO_RUNS = {
    "PPO": ("ppo", E2E_FILE),
    "SAC": ("sac", ROOT / "agents" / "configs" / "sac.yaml"),
    "TQC": ("tqc", ROOT / "agents" / "configs" / "tqc.yaml"),
    "CrossQ": ("crossq", ROOT / "agents" / "configs" / "crossq.yaml"),
    "RecurrentPPO": ("ppo_lstm", ROOT / "agents" / "configs" / "recurrent_ppo.yaml"),
}
#: What rl_zoo3 reads itself (the rest goes to the algorithm's constructor).
ZOO_OWN = {"n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs"}
#: Settings that make each smoke run a few hundred steps.
ZOO_SMOKE = {
    "ppo": ["n_envs:4", "n_steps:128", "batch_size:256"],
    "ppo_lstm": ["n_envs:4", "n_steps:64", "batch_size:128"],
    "sac": ["learning_starts:100", "buffer_size:2000", "batch_size:64"],
    "tqc": ["learning_starts:100", "buffer_size:2000", "batch_size:64"],
    "crossq": ["learning_starts:100", "buffer_size:2000", "batch_size:64"],
}  # fmt: skip


def test_zoo_hyperparameters_are_the_e2e_config() -> None:
    zoo = yaml.safe_load(ZOO_FILE.read_text())[tether_env.ENV_ID_CAPTURE]
    config = load_config(E2E_FILE, base=default_config())
    assert config.env_id == tether_env.ENV_ID_CAPTURE and config.base_policy == "none"
    assert zoo["n_timesteps"] == config.total_timesteps and zoo["policy"] == "MlpPolicy"
    for key in ("n_envs", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate",
                "clip_range", "ent_coef", "vf_coef", "max_grad_norm"):  # fmt: skip
        assert zoo[key] == getattr(config, key), key
    # The one PPO setting RL Zoo cannot express (its schedules are linear): the rate's half-life, in the file's comment.
    assert config.learning_rate_half_life == 500_000 and "learning_rate_half_life" in ZOO_FILE.read_text()
    assert eval(zoo["normalize"]) == {"norm_obs": False, "norm_reward": config.normalize_reward,
                                      "clip_reward": config.clip_reward}  # fmt: skip
    kwargs = eval(zoo["policy_kwargs"])
    assert kwargs == {"net_arch": {"pi": list(config.net_arch), "vf": list(config.net_arch)},
                      "log_std_init": config.log_std_init}  # fmt: skip
    assert not ({"env", "reward"} & {k for k, v in config.to_dict().items() if v})  # the capture env's own defaults


@pytest.mark.parametrize("algo", list(ZOO_RUNS))
def test_each_zoo_entry_is_its_shipped_config(algo: str) -> None:
    """Every setting the algorithm is built with, and nothing else, with the value `tether-rl train` uses."""
    name, shipped = ZOO_RUNS[algo]
    zoo = yaml.safe_load((ZOO_FILE.parent / f"{name}.yml").read_text())[tether_env.ENV_ID_CAPTURE]
    config = load_config(shipped, base=default_config())
    assert config.algo == algo and config.env_id == tether_env.ENV_ID_CAPTURE and config.base_policy == "none"
    assert zoo["n_timesteps"] == config.total_timesteps and zoo["n_envs"] == config.n_envs
    assert zoo["policy"] == policy_name(algo)
    # RL Zoo's learning rate is the constant (its schedules are linear): the start of a halving rate.
    built = algorithm_kwargs(config) | {"learning_rate": config.learning_rate}
    assert {k: v for k, v in zoo.items() if k not in ZOO_OWN} == built
    assert eval(zoo["policy_kwargs"]) == network_kwargs(algo, policy_record(config))
    assert eval(zoo["normalize"]) == {"norm_obs": False, "norm_reward": config.normalize_reward,
                                      "clip_reward": config.clip_reward}  # fmt: skip
    assert not ({"env", "reward"} & {k for k, v in config.to_dict().items() if v})  # the capture env's own defaults


def test_zoo_env_stack_equals_the_batched_one() -> None:
    """gym.make("TetherLibrationCapture-v0") in a DummyVecEnv (RL Zoo's way) and the native batch (tether-rl's) step
    identically: observations, rewards, dones and terminal observations."""
    n, seed = 3, 21
    params = tether_env.TetherParams(horizon_orbits=0.1, capture_hold_orbits=0.01)  # episodes end often
    zoo = make_vec_env(tether_env.ENV_ID_CAPTURE, n_envs=n, seed=seed, vec_env_cls=DummyVecEnv,
                       env_kwargs={"params": params}, wrapper_kwargs=None)  # fmt: skip
    ours = SB3VecEnvAdapter(TetherLibrationCaptureVectorEnv(n, params=params, autoreset_mode=AutoresetMode.SAME_STEP))
    ours.seed(seed)
    np.testing.assert_array_equal(zoo.reset(), ours.reset())
    rng = np.random.default_rng(0)
    dones_seen = 0
    for _ in range(200):
        actions = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        a = zoo.step(actions)
        b = ours.step(actions)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        np.testing.assert_array_equal(a[2], b[2])
        for i in np.flatnonzero(a[2]):
            dones_seen += 1
            np.testing.assert_array_equal(a[3][i]["terminal_observation"], b[3][i]["terminal_observation"])
            assert a[3][i]["TimeLimit.truncated"] == b[3][i]["TimeLimit.truncated"]
    assert dones_seen >= n


#: The default suite smoke-runs PPO's and SAC's files (one per kind of algorithm); the rest are slow-marked, since
#: each run costs some 12 s of CPU and the entries are pinned to their configs above anyway.
SMOKE_RUNS = [name if name in ("ppo", "sac") else pytest.param(name, marks=pytest.mark.slow) for name in ZOO_SMOKE]


@pytest.mark.parametrize("name", SMOKE_RUNS)
def test_rl_zoo_smoke_run(tmp_path: Path, name: str) -> None:
    """rl_zoo3 reads each file with its own conventions and trains a few hundred steps."""
    pytest.importorskip("rl_zoo3")
    steps = "1024" if name == "ppo" else "300"
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", name, "--env", tether_env.ENV_ID_CAPTURE,
        "--gym-packages", "tether_env", "-conf", str(ZOO_FILE.parent / f"{name}.yml"), "-n", steps,
        "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0", "--num-threads", "1",  # (torch's own threads contend)
        "--hyperparams", *ZOO_SMOKE[name],
    ]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    saved = list(tmp_path.rglob(f"{tether_env.ENV_ID_CAPTURE}.zip"))
    assert saved, proc.stdout[-2000:]
    model_env = gym.make(tether_env.ENV_ID_CAPTURE)
    assert model_env.observation_space.shape == (13,)
