"""The training env stack and the PPO model of a :class:`~agents.learning.config.TrainConfig`.

The stack, from the physics out: :class:`~tether_env.TetherLibrationVectorEnv` (``SAME_STEP``
autoreset) -> the hybrid's :class:`~agents.learning.hybrid.HandoverObjective` (``base_policy:
yoyo_finish``) -> :class:`~tether_env.envs.wrappers.VectorAgentInterface` (features in, target-length
output out) -> :class:`~agents.learning.sb3_adapter.SB3VecEnvAdapter` -> SB3's ``VecNormalize`` (rewards).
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

from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.learning.config import TrainConfig
from agents.learning.hybrid import HandoverObjective
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from tether_env import ENV_ID_CAPTURE
from tether_env.envs.capture import TetherLibrationCaptureVectorEnv, capture_interface
from tether_env.envs.interface import AgentInterface
from tether_env.envs.wrappers import VectorAgentInterface


def make_interface(config: TrainConfig) -> AgentInterface:
    """The agent interface of a run (the target-length action and the phase features): the capture env's, or the
    default (linear) one on v0."""
    if config.env_id == ENV_ID_CAPTURE:  # no step limit there: TrainConfig refuses one
        return replace(capture_interface(config.params()), kind=config.interface_kind, cap_share=config.cap_share)
    return AgentInterface(config.params(), accel_step_limit=config.accel_step_limit, kind=config.interface_kind,
                          cap_share=config.cap_share)  # fmt: skip


def make_training_env(config: TrainConfig) -> VecEnv:
    """The batched SB3 env of the config (see the module docs)."""
    if config.env_id == ENV_ID_CAPTURE:
        capture = TetherLibrationCaptureVectorEnv(
            config.n_envs, params=config.params(), scenario=config.scenario, reward=config.reward_config(),
            autoreset_mode=AutoresetMode.SAME_STEP,
        )  # fmt: skip
        return wrap_normalization(SB3VecEnvAdapter(capture), config)
    interface = make_interface(config)
    venv: VectorEnv
    venv, _ = config.sensing().vector_env(
        config.n_envs, config.params(), config.scenario, config.reward_config(), AutoresetMode.SAME_STEP
    )
    if config.base_policy == "yoyo_finish":
        venv = HandoverObjective(venv, interface, config.gamma, config.handover_objective())
    return wrap_normalization(SB3VecEnvAdapter(VectorAgentInterface(venv, interface)), config)


def wrap_normalization(venv: VecEnv, config: TrainConfig) -> VecEnv:
    """SB3's VecNormalize on the rewards as the config asks (or ``venv`` itself)."""
    if not config.normalize_reward:
        return venv
    return VecNormalize(
        venv, norm_obs=False, norm_reward=True, gamma=config.gamma, clip_obs=10.0, clip_reward=config.clip_reward
    )


def make_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None) -> PPO:
    """A fresh PPO model with the config's hyperparameters, on the CPU."""
    arch = list(config.net_arch)
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=learning_rate_schedule(config),
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        clip_range=config.clip_range,
        ent_coef=config.ent_coef,
        vf_coef=config.vf_coef,
        max_grad_norm=config.max_grad_norm,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}, "log_std_init": config.log_std_init},
        tensorboard_log=tensorboard_log,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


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
