"""The training stack's faster pieces give the numbers of the plain forms they replace, bit for bit.

The rollout policy's forward pass and the reward normalization against SB3's own classes, the hybrid's
compiled rewards and hand-over test against their numpy forms, the SB3 adapter's lean infos against its full
ones, and short runs of PPO (both interface kinds) and of the other algorithms on both set-ups.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents.learning import algorithms
from agents.learning.config import TrainConfig, default_config
from agents.learning.hybrid import HandoverObjective, handover_due, handover_threshold
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from agents.learning.training import envs, make_model, make_training_env
from agents.learning.training.reward_normalization import RewardNormalize
from agents.learning.training.rollout_policy import RolloutPolicy
from tether_env import RewardConfig, TetherLibrationVectorEnv, TetherParams, observation_to_state
from tether_env.envs.interface import AgentInterface
from tether_env.task.kernel import kernel_params, log_excess_batch

SMALL = {"n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 2, "kickstart": "none"}


@pytest.fixture(autouse=True)
def one_torch_thread() -> Any:
    """One torch thread, as training runs (tiny networks: more threads only wait on each other)."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


def policies(**policy_kwargs: Any) -> tuple[Any, Any]:
    """A RolloutPolicy and SB3's ActorCriticPolicy with the same weights."""
    obs_space = spaces.Box(-5.0, 5.0, shape=(13,), dtype=np.float32)
    act_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    kwargs = {"net_arch": {"pi": [16, 8], "vf": [16, 8]}, "log_std_init": -1.5, **policy_kwargs}
    ours = RolloutPolicy(obs_space, act_space, lambda _: 3e-4, **kwargs)
    sb3 = PPO.policy_aliases["MlpPolicy"](obs_space, act_space, lambda _: 3e-4, **kwargs)
    sb3.load_state_dict(ours.state_dict())
    return ours, sb3


def outputs(policy: Any, obs: th.Tensor, seed: int) -> list[th.Tensor]:
    th.manual_seed(seed)
    with th.no_grad():
        return [t for k in range(20) for t in policy(obs, deterministic=k == 19)]


@pytest.mark.parametrize("activation", [th.nn.Tanh, th.nn.ReLU])
def test_rollout_policy_forward_is_sb3s(activation: type[th.nn.Module]) -> None:
    ours, sb3 = policies(activation_fn=activation)
    assert ours._lean == (activation is th.nn.Tanh)  # ReLU: SB3's own forward runs
    obs = th.as_tensor(np.random.default_rng(0).normal(size=(32, 13)).astype(np.float32))
    for a, b in zip(outputs(ours, obs, 7), outputs(sb3, obs, 7), strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and th.equal(a, b)


class RandomRewards(DummyVecEnv):
    """Random observations, rewards and episode ends (with terminal observations)."""

    def __init__(self, n: int) -> None:
        super().__init__([lambda: gym.make("Pendulum-v1")] * n)  # its spaces only: step_wait is random
        self.rng = np.random.default_rng(1)

    def step_wait(self) -> Any:
        n = self.num_envs
        obs = self.rng.normal(size=(n, 3)).astype(np.float32)
        rewards = (self.rng.normal(size=n) * self.rng.choice([1e-3, 1.0, 50.0])).astype(np.float32)
        dones = self.rng.random(n) < 0.05
        infos = [{"terminal_observation": obs[i] + 1.0} if dones[i] else {} for i in range(n)]
        return obs, rewards, dones, infos


def test_reward_normalization_is_sb3s() -> None:
    settings = {"norm_obs": False, "norm_reward": True, "gamma": 0.999, "clip_reward": 5.0}
    ours, sb3 = RewardNormalize(RandomRewards(16), **settings), VecNormalize(RandomRewards(16), **settings)
    actions = np.zeros((16, 1), dtype=np.float32)
    for _ in range(400):
        a, b = ours.step(actions), sb3.step(actions)
        for x, y in zip(a[:3], b[:3], strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert [sorted(i) for i in a[3]] == [sorted(i) for i in b[3]]
        for i, j in zip(a[3], b[3], strict=True):
            if "terminal_observation" in i:
                assert np.array_equal(i["terminal_observation"], j["terminal_observation"])
    assert np.array_equal(ours.returns, sb3.returns)
    assert (ours.ret_rms.mean, ours.ret_rms.var, ours.ret_rms.count) == (sb3.ret_rms.mean, sb3.ret_rms.var,
                                                                        sb3.ret_rms.count)  # fmt: skip


def test_hybrid_rewards_and_handover_test_are_their_numpy_forms() -> None:
    """Over random steps with hand-overs and terminations: the agent's per-step reward is ``-dt`` less each
    weighted log excess (numpy, the charges in turn), and the hand-over test the roll barrier on the scaled
    observation."""
    objective = RewardConfig(objective="capture_time", roll_cost=3.0, pitch_cost=0.5, length_cost=0.25)
    params = TetherParams()
    venv = TetherLibrationVectorEnv(8, params=params, autoreset_mode=AutoresetMode.SAME_STEP)
    env = HandoverObjective(venv, AgentInterface(params), 0.999, objective)
    env.reset(seed=2)
    kernel = kernel_params(params, objective)
    charges = [(3.0, "roll_amplitude", kernel.capture_roll, kernel.roll_log_cap),
               (0.5, "pitch_amplitude", kernel.capture_pitch, kernel.pitch_log_cap),
               (0.25, "length_error", kernel.capture_length, kernel.length_log_cap)]  # fmt: skip
    rng = np.random.default_rng(4)
    for _ in range(300):
        obs, reward, terminated, _, info = env.step(rng.uniform(-1.0, 1.0, size=(8, 1)).astype(np.float32))
        step_info = info.get("final_info", info)
        expected = np.full(8, -kernel.step_orbits)
        for weight, key, bound, cap in charges:
            expected -= kernel.step_orbits * weight * log_excess_batch(np.abs(step_info[key]), bound, cap)
        plain = ~terminated  # terminations and hand-overs are priced on top (tested in test_hybrid.py)
        assert np.array_equal(reward[plain], expected[plain])
        state = observation_to_state(np.asarray(obs, dtype=np.float32), params)
        w2 = params.orbit_rate**2
        e_roll = state.phi_dot * state.phi_dot + 4.0 * w2 * state.phi * state.phi
        assert np.array_equal(handover_due(obs, params), e_roll <= 4.0 * w2 * handover_threshold() ** 2)


def test_sb3_only_infos_leave_the_steps_as_they_were() -> None:
    """``infos="sb3"`` gives the observations, rewards and episode ends of ``infos="all"``, with SB3's own info
    entries (terminal observation, truncation flag, episode record) equal and nothing else."""
    config = TrainConfig.from_dict({**SMALL, "env": {"horizon_orbits": 0.05}})  # episode ends within the test
    lean = make_training_env(config).venv
    full = SB3VecEnvAdapter(make_training_env(config).venv.env, infos="all")
    for env in (lean, full):
        env.seed(5)
    assert np.array_equal(lean.reset(), full.reset())
    rng = np.random.default_rng(6)
    ends = 0
    for _ in range(120):
        actions = rng.uniform(-1.0, 1.0, size=(config.n_envs, 1)).astype(np.float32)
        (a_obs, a_rew, a_done, a_infos), (b_obs, b_rew, b_done, b_infos) = lean.step(actions), full.step(actions)
        assert np.array_equal(a_obs, b_obs) and np.array_equal(a_rew, b_rew) and np.array_equal(a_done, b_done)
        for a, b in zip(a_infos, b_infos, strict=True):
            assert set(a) <= {"TimeLimit.truncated", "terminal_observation", "episode"} and set(a) < set(b)
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"] and a.get("episode") == b.get("episode")
            if "terminal_observation" in a:
                assert np.array_equal(a["terminal_observation"], b["terminal_observation"])
                ends += 1
    assert ends > 0


@pytest.mark.parametrize(("env_id", "kind"), [("TetherLibration-v0", "target_length"),
                                              ("TetherLibration-v0", "reel_command"),
                                              ("TetherLibrationCapture-v0", "target_length")])  # fmt: skip
def test_a_short_training_run_has_sb3s_weights(env_id: str, kind: str) -> None:
    """The training stack with RolloutPolicy and RewardNormalize trains to the weights SB3's own classes give
    (each model built and trained in turn: they share torch's global random stream)."""
    hybrid = env_id == "TetherLibration-v0"
    config = TrainConfig.from_dict({**SMALL, "env_id": env_id, "base_policy": "yoyo_finish" if hybrid else "none",
                                    "interface_kind": kind, **({} if hybrid else {"reward": None})})  # fmt: skip
    steps = 2 * config.n_steps * config.n_envs
    ours = make_model(config, make_training_env(config), tensorboard_log=None)
    ours.learn(steps)
    sb3_norm = VecNormalize(_full_infos(make_training_env(config)), norm_obs=False, norm_reward=True,
                            gamma=config.gamma, clip_obs=10.0, clip_reward=config.clip_reward)  # fmt: skip
    sb3 = PPO("MlpPolicy", sb3_norm, n_steps=config.n_steps, batch_size=config.batch_size, n_epochs=config.n_epochs,
              gamma=config.gamma, gae_lambda=config.gae_lambda, learning_rate=config.learning_rate,
              clip_range=config.clip_range, ent_coef=config.ent_coef, vf_coef=config.vf_coef,
              max_grad_norm=config.max_grad_norm, seed=config.seed, device="cpu",
              policy_kwargs={"net_arch": {"pi": list(config.net_arch), "vf": list(config.net_arch)},
                             "log_std_init": config.log_std_init})  # fmt: skip
    sb3.learn(steps)
    assert type(ours.policy) is RolloutPolicy and ours.policy._lean
    for (key, a), (_, b) in zip(ours.policy.state_dict().items(), sb3.policy.state_dict().items(), strict=True):
        assert th.equal(a, b), key
    assert ours.get_env().ret_rms.var == sb3_norm.ret_rms.var  # type: ignore[union-attr]


def _full_infos(env: Any) -> SB3VecEnvAdapter:
    """The SB3 adapter of a training env (inside its normalization) with every info entry."""
    return SB3VecEnvAdapter(env.venv.env, infos="all")


#: A few dozen updates of each other algorithm (the end-to-end env, whose episodes end within the run).
OTHERS = {
    "SAC": {"batch_size": 32, "learning_starts": 64, "buffer_size": 2048, "train_freq": 2, "gradient_steps": 2},
    "RecurrentPPO": {"n_steps": 32, "batch_size": 64, "n_epochs": 2, "lstm_hidden_size": 8},
}


@pytest.mark.parametrize("algo", sorted(OTHERS))
def test_other_algorithms_train_as_on_sb3s_own_classes(algo: str) -> None:
    """SAC (off-policy, one for TQC and CrossQ) and RecurrentPPO train on the training stack (its reward
    normalization and lean infos; their library's own policy) to the weights of the same algorithm on SB3's
    VecNormalize over the adapter with every info entry."""
    config = TrainConfig.from_dict({"n_envs": 4, "net_arch": [16, 16], "env": {"horizon_orbits": 0.05},
                                    **OTHERS[algo]}, base=default_config(algo))  # fmt: skip
    steps = 192
    ours = make_model(config, make_training_env(config), tensorboard_log=None)
    assert type(ours.policy) is algorithms.policy_class(algo)
    ours.learn(steps)
    env = VecNormalize(_full_infos(make_training_env(config)), norm_obs=False, norm_reward=True, gamma=config.gamma,
                       clip_obs=10.0, clip_reward=config.clip_reward)  # fmt: skip
    network = algorithms.network_kwargs(algo, envs.policy_record(config))
    plain = algorithms.algorithm_class(algo)(algorithms.policy_name(algo), env, seed=config.seed, device="cpu",
                                             policy_kwargs=network, **envs.algorithm_kwargs(config))  # fmt: skip
    plain.learn(steps)
    assert ours.num_timesteps == plain.num_timesteps >= steps
    for (key, a), (_, b) in zip(ours.policy.state_dict().items(), plain.policy.state_dict().items(), strict=True):
        assert th.equal(a, b), key
