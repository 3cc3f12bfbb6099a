"""The training env stack and the model (PPO, SAC, TQC, CrossQ, RecurrentPPO) of a
:class:`~agents.learning.config.TrainConfig`.

The stack, from the physics out: :class:`~tether_env.TetherLibrationVectorEnv` (``SAME_STEP``
autoreset) -> the hybrid's :class:`~agents.learning.hybrid.HandoverObjective` (``base_policy:
yoyo_finish``) -> :class:`~tether_env.envs.wrappers.VectorAgentInterface` (features in, target-length
output out) -> :class:`~agents.learning.sb3_adapter.SB3VecEnvAdapter` (with SB3's info entries only) -> SB3's
``VecNormalize`` (rewards).
``env_id: TetherLibrationCapture-v0`` replaces the first three by its own vector env, which has the interface
and its own learning signal.  With ``observation_mode: measured`` the env gives measured angles and
:func:`tether_env.EstimatedState` (the config's ``estimator``) sits right on it, so the objective,
the hand-over test and the interface all work from the estimated state; the hybrid's simulated
finish (:func:`agents.learning.hybrid.finish_with_yoyo`) still starts from the true hand-over state and lets
the law see the exact state from there (the law's own result through the filter is within 0.01
orbit of its exact-sensing one at 1e-3 rad).  A ``kickstart`` teacher labels the estimated state too.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from agents.learning import algorithms
from agents.learning.config import TrainConfig
from agents.learning.hybrid import HandoverObjective
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from agents.learning.training.reward_normalization import RewardNormalize
from agents.learning.training.rollout_policy import RolloutPolicy
from tether_env import ENV_ID_CAPTURE
from tether_env.envs.capture import TetherLibrationCaptureVectorEnv, capture_interface
from tether_env.envs.interface import AgentInterface
from tether_env.envs.wrappers import VectorAgentInterface


def make_interface(config: TrainConfig) -> AgentInterface:
    """The agent interface of a run (the target-length action and the phase features): the capture env's, or the
    default (linear) one on v0."""
    if config.env_id == ENV_ID_CAPTURE:  # no step limit there: TrainConfig refuses one
        return replace(capture_interface(config.params()), kind=config.interface_kind, cap_share=config.cap_share,
                       target_range=config.target_range)  # fmt: skip
    return AgentInterface(config.params(), accel_step_limit=config.accel_step_limit, kind=config.interface_kind,
                          cap_share=config.cap_share, target_range=config.target_range)  # fmt: skip


def make_training_env(config: TrainConfig) -> VecEnv:
    """The batched SB3 env of the config (see the module docs)."""
    if config.env_id == ENV_ID_CAPTURE:
        capture = TetherLibrationCaptureVectorEnv(
            config.n_envs, params=config.params(), scenario=config.scenario, reward=config.reward_config(),
            autoreset_mode=AutoresetMode.SAME_STEP, interface=make_interface(config),
        )  # fmt: skip
        return wrap_normalization(SB3VecEnvAdapter(capture, infos="sb3"), config)
    interface = make_interface(config)
    venv: VectorEnv
    venv, _ = config.sensing().vector_env(
        config.n_envs, config.params(), config.scenario, config.reward_config(), AutoresetMode.SAME_STEP
    )
    if config.base_policy == "yoyo_finish":
        venv = HandoverObjective(venv, interface, config.gamma, config.handover_objective())
    return wrap_normalization(SB3VecEnvAdapter(VectorAgentInterface(venv, interface), infos="sb3"), config)


def wrap_normalization(venv: VecEnv, config: TrainConfig) -> VecEnv:
    """SB3's VecNormalize on the rewards as the config asks (or ``venv`` itself), as
    :class:`~agents.learning.training.reward_normalization.RewardNormalize` (the same numbers, a leaner step)."""
    if not config.normalize_reward:
        return venv
    return RewardNormalize(
        venv, norm_obs=False, norm_reward=True, gamma=config.gamma, clip_obs=10.0, clip_reward=config.clip_reward
    )


def policy_record(config: TrainConfig) -> dict[str, Any]:
    """The config's network, as ``model.json`` records it (:func:`agents.learning.algorithms.policy_record`)."""
    return algorithms.policy_record(config.algo, config.net_arch, config.log_std_init, config.lstm_hidden_size,
                                    config.n_lstm_layers)  # fmt: skip


def make_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None) -> BaseAlgorithm:
    """A fresh model of the config's algorithm with its hyperparameters, on the CPU.  PPO's policy is SB3's
    MlpPolicy as :class:`~agents.learning.training.rollout_policy.RolloutPolicy` (the same network and numbers,
    a leaner rollout forward pass) with Adam's multi-tensor update (the same numbers in fewer calls); the other
    algorithms get their library's own policy."""
    policy: Any = algorithms.policy_name(config.algo)
    policy_kwargs = algorithms.network_kwargs(config.algo, policy_record(config))
    if config.algo == "PPO":
        policy = RolloutPolicy
        policy_kwargs["optimizer_kwargs"] = {"eps": 1e-5, "foreach": True}  # SB3's Adam settings (eps 1e-5)
    model: BaseAlgorithm = algorithms.algorithm_class(config.algo)(
        policy,
        env,
        **algorithm_kwargs(config),
        policy_kwargs=policy_kwargs,
        tensorboard_log=tensorboard_log,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )
    return model


def algorithm_kwargs(config: TrainConfig) -> dict[str, Any]:
    """The algorithm's own keyword arguments (besides the policy, env, seed and logging), from the config."""
    shared = {"learning_rate": learning_rate_schedule(config), "batch_size": config.batch_size, "gamma": config.gamma,
              "ent_coef": config.ent_coef}  # fmt: skip
    if config.algo in algorithms.ON_POLICY:
        return {**shared, "n_steps": config.n_steps, "n_epochs": config.n_epochs, "gae_lambda": config.gae_lambda,
                "clip_range": config.clip_range, "vf_coef": config.vf_coef,
                "max_grad_norm": config.max_grad_norm}  # fmt: skip
    off_policy = {**shared, "buffer_size": config.buffer_size, "learning_starts": config.learning_starts,
                  "train_freq": config.train_freq, "gradient_steps": config.gradient_steps,
                  "target_entropy": config.target_entropy}  # fmt: skip
    if "tau" in _keys_of(config.algo):
        off_policy["tau"] = config.tau
    if "top_quantiles_to_drop_per_net" in _keys_of(config.algo):
        off_policy["top_quantiles_to_drop_per_net"] = config.top_quantiles_to_drop_per_net
    return off_policy


def _keys_of(algo: str) -> set[str]:
    return {key for key, users in algorithms.ALGO_KEYS.items() if algo in users}


def learning_rate_at(config: TrainConfig, timesteps: float) -> float:
    """The learning rate after ``timesteps``: ``learning_rate * 0.5 ** (timesteps / learning_rate_half_life)``
    (the constant ``learning_rate`` with no half-life).  The decay is in timesteps, not in the run's share, so the
    updates of a run sum to at most ``learning_rate * half_life / ln 2`` whatever its length: fine-tuning from a
    kickstart stops wearing the policy away once it has had its say."""
    if config.learning_rate_half_life == 0:
        return config.learning_rate
    return config.learning_rate * 0.5 ** (timesteps / config.learning_rate_half_life)


def learning_rate_schedule(config: TrainConfig) -> float | Callable[[float], float]:
    """SB3's ``learning_rate`` for the config: the constant, or a schedule of SB3's remaining-progress share
    (1 at the start, 0 at ``total_timesteps``; SB3 counts it from the model's own timestep count, resumed runs
    included)."""
    if config.learning_rate_half_life == 0:
        return config.learning_rate
    total = config.total_timesteps
    return lambda remaining: learning_rate_at(config, (1.0 - remaining) * total)
