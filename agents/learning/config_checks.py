"""The checks of a training config's run settings, algorithm and hyperparameters, each a one-line ``ValueError``.

:class:`~agents.learning.config.TrainConfig` calls them when it is built: :func:`check_run_settings` checks its
sizes, seeds, kickstart, validation and checkpoints; :func:`check_algorithm` that the keys of the other
algorithms keep their defaults (:data:`~agents.learning.algorithms.ALGO_KEYS`), that the kickstart is one the
algorithm takes, and that each hyperparameter it uses is in range.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import TYPE_CHECKING

from agents.learning.algorithms import ALGO_KEYS, KICKSTART_ALGOS, ON_POLICY, TQC_N_QUANTILES, is_off_policy
from agents.learning.config_values import check
from agents.learning.model_schema import (
    NET_ARCH_MAX_LAYERS,
    NET_ARCH_MAX_WIDTH,
    check_log_std_init,
    check_net_arch,
)
from tether_env.envs.interface import KINDS as INTERFACE_KINDS

if TYPE_CHECKING:
    from agents.learning.config import TrainConfig

MAX_SEED = 2**32 - 1
"""numpy's seed range, which Stable-Baselines3 seeds training with (``np.random.seed``)."""
MAX_TIMESTEPS = 1_000_000_000
"""Training timesteps: 500 times the shipped 2,000,000-step run, which took 845 s (about 2,400 steps/s),
so about 5 days; the memory does not grow with the timesteps."""
MAX_N_ENVS = 1024
"""Sub-envs of one training run: PPO collects ``n_steps * n_envs`` steps between updates."""
KICKSTART_TEACHERS = ("none", "pump", "optimal")
"""``TrainConfig.kickstart`` values."""
MAX_BUFFER_SIZE = 10_000_000
"""Replay buffer transitions: about 120 bytes each (the 13 features twice, as float32, and four scalars),
so 1.2 GB, ten times SB3's default of 1,000,000."""


def check_run_settings(config: TrainConfig) -> None:
    """ValueError, naming the key, for an impossible size, seed, kickstart, validation or checkpoint setting."""
    check(config.total_timesteps >= 1, f"total_timesteps must be >= 1, got {config.total_timesteps}")
    check(
        config.total_timesteps <= MAX_TIMESTEPS,
        f"total_timesteps must be at most {MAX_TIMESTEPS:,} (500 times the shipped 2M-step run, about 5 days "
        f"of training), got {config.total_timesteps:,}",
    )
    check(config.seed >= 0, f"seed must be >= 0, got {config.seed}")
    check(
        config.seed <= MAX_SEED,
        f"seed must be at most {MAX_SEED:,} (the range of numpy seeds, which training is seeded with), "
        f"got {config.seed:,}",
    )
    check(
        1 <= config.n_envs <= MAX_N_ENVS,
        f"n_envs must be in [1, {MAX_N_ENVS:,}] (PPO collects n_steps x n_envs steps between updates), "
        f"got {config.n_envs}",
    )
    check(config.torch_threads >= 1, f"torch_threads must be >= 1, got {config.torch_threads}")
    check(
        config.kickstart in KICKSTART_TEACHERS,
        f"unknown kickstart {config.kickstart!r}; choose one of {list(KICKSTART_TEACHERS)}",
    )
    check(config.kickstart_steps >= 1, f"kickstart_steps must be >= 1, got {config.kickstart_steps}")
    check(config.kickstart_epochs >= 1, f"kickstart_epochs must be >= 1, got {config.kickstart_epochs}")
    check(config.eval_every >= 0, f"eval_every must be >= 0 (0 disables evaluation), got {config.eval_every}")
    check(config.eval_episodes >= 1, f"eval_episodes must be >= 1, got {config.eval_episodes}")
    check(config.eval_seed >= 0, f"eval_seed must be >= 0, got {config.eval_seed}")
    check(
        config.checkpoint_every >= 0,
        f"checkpoint_every must be >= 0 (0: only final and Ctrl-C checkpoints), got {config.checkpoint_every}",
    )
    train_seeds = range(config.seed, config.seed + config.n_envs)
    eval_seeds = range(config.eval_seed, config.eval_seed + config.eval_episodes)
    check(
        train_seeds.stop <= eval_seeds.start or eval_seeds.stop <= train_seeds.start,
        f"the validation seeds [{eval_seeds.start}, {eval_seeds.stop}) overlap the training seeds "
        f"[{train_seeds.start}, {train_seeds.stop}); change eval_seed or seed",
    )


def check_algorithm(config: TrainConfig) -> None:
    """ValueError, naming the key, for a key of another algorithm or an impossible hyperparameter."""
    algo = config.algo
    defaults = {f.name: f.default for f in fields(config)}
    for key, users in ALGO_KEYS.items():
        value = getattr(config, key)
        if algo not in users and value != defaults[key]:
            raise ValueError(
                f"{key} is an option of {', '.join(users)}; algo {algo} does not use it: leave it out "
                f"(or at its default, {defaults[key]!r})"
            )
    check(
        config.kickstart == "none" or algo in KICKSTART_ALGOS,
        f"kickstart {config.kickstart!r} fits the policy and value of {' and '.join(KICKSTART_ALGOS)}; "
        f"{algo} learns from scratch: set kickstart: none",
    )
    check(0 < config.gamma <= 1, f"gamma must be in (0, 1], got {config.gamma}")
    check(config.learning_rate > 0, f"learning_rate must be > 0, got {config.learning_rate}")
    half_life = config.learning_rate_half_life
    check(half_life >= 0, f"learning_rate_half_life must be >= 0 timesteps (0: constant), got {half_life}")
    if algo in ON_POLICY:
        _check_on_policy(config)
    else:
        _check_off_policy(config)
    # The network's limits are model.json's (one definition): a config cannot train what cannot be loaded.
    check_net_arch("net_arch", list(config.net_arch))
    check_log_std_init("log_std_init", config.log_std_init)
    check(config.clip_reward > 0, f"clip_reward must be > 0, got {config.clip_reward}")


def _check_on_policy(config: TrainConfig) -> None:
    """PPO's and RecurrentPPO's settings."""
    check(config.n_steps >= 1, f"n_steps must be >= 1, got {config.n_steps}")
    check(config.batch_size >= 2, f"batch_size must be >= 2, got {config.batch_size}")
    check(
        config.batch_size <= config.n_steps * config.n_envs,
        f"batch_size ({config.batch_size}) exceeds the rollout size n_steps * n_envs "
        f"({config.n_steps} * {config.n_envs} = {config.n_steps * config.n_envs}); "
        "lower batch_size or raise n_steps/n_envs",
    )
    check(config.n_epochs >= 1, f"n_epochs must be >= 1, got {config.n_epochs}")
    check(0 <= config.gae_lambda <= 1, f"gae_lambda must be in [0, 1], got {config.gae_lambda}")
    check(config.clip_range > 0, f"clip_range must be > 0, got {config.clip_range}")
    check(
        isinstance(config.ent_coef, float),
        f"ent_coef {config.ent_coef!r} (a learned entropy coefficient) is an option of SAC, TQC, CrossQ; "
        f"{config.algo} takes a number >= 0",
    )
    check(float(config.ent_coef) >= 0, f"ent_coef must be >= 0, got {config.ent_coef}")
    check(config.vf_coef >= 0, f"vf_coef must be >= 0, got {config.vf_coef}")
    check(config.max_grad_norm > 0, f"max_grad_norm must be > 0, got {config.max_grad_norm}")
    check(
        1 <= config.lstm_hidden_size <= NET_ARCH_MAX_WIDTH,
        f"lstm_hidden_size must be in [1, {NET_ARCH_MAX_WIDTH}], got {config.lstm_hidden_size}",
    )
    check(
        1 <= config.n_lstm_layers <= NET_ARCH_MAX_LAYERS,
        f"n_lstm_layers must be in [1, {NET_ARCH_MAX_LAYERS}], got {config.n_lstm_layers}",
    )


def _check_off_policy(config: TrainConfig) -> None:
    """SAC's, TQC's and CrossQ's settings."""
    assert is_off_policy(config.algo)
    check(
        config.n_envs <= config.buffer_size <= MAX_BUFFER_SIZE,
        f"buffer_size must be in [n_envs, {MAX_BUFFER_SIZE:,}] (about 120 bytes a transition), "
        f"got {config.buffer_size:,}",
    )
    check(
        1 <= config.batch_size <= config.buffer_size,
        f"batch_size must be in [1, buffer_size = {config.buffer_size:,}], got {config.batch_size:,}",
    )
    check(config.learning_starts >= 0, f"learning_starts must be >= 0, got {config.learning_starts}")
    check(config.train_freq >= 1, f"train_freq must be >= 1 (steps of the sub-envs), got {config.train_freq}")
    check(
        config.gradient_steps >= 1 or config.gradient_steps == -1,
        f"gradient_steps must be >= 1, or -1 (as many as transitions collected), got {config.gradient_steps}",
    )
    check(0 < config.tau <= 1, f"tau must be in (0, 1], got {config.tau}")
    if isinstance(config.ent_coef, float):
        check(
            config.ent_coef > 0,
            f"ent_coef must be 'auto', 'auto_<initial value>' or a number > 0 for {config.algo} (its entropy "
            f"temperature; the shipped {config.algo} config has 'auto'), got {config.ent_coef}",
        )
    if isinstance(config.target_entropy, float):
        check(math.isfinite(config.target_entropy), f"target_entropy must be finite, got {config.target_entropy}")
    check(
        0 <= config.top_quantiles_to_drop_per_net < TQC_N_QUANTILES,
        f"top_quantiles_to_drop_per_net must be in [0, {TQC_N_QUANTILES - 1}] (of {TQC_N_QUANTILES} quantiles "
        f"per critic), got {config.top_quantiles_to_drop_per_net}",
    )


def check_interface(config: TrainConfig) -> None:
    """The interface's kind and cap, and the kickstart teachers each kind can use."""
    check(config.interface_kind in INTERFACE_KINDS,
          f"unknown interface_kind {config.interface_kind!r}; choose one of {list(INTERFACE_KINDS)}")  # fmt: skip
    check(0.0 < config.cap_share <= 1.0, f"cap_share must be in (0, 1], got {config.cap_share}")
    check(
        not (config.kickstart == "pump" and config.interface_kind != "target_length"),
        "kickstart 'pump' acts on a target length: it needs interface_kind 'target_length'",
    )
    check(0.0 < config.target_range <= 1000.0, f"target_range must be in (0, 1000] m, got {config.target_range}")
    check(
        not (config.kickstart == "optimal" and config.algo == "RecurrentPPO"),
        "kickstart 'optimal' fits PPO's policy: RecurrentPPO's is fitted on sequences, from the pump only",
    )
    check(
        (config.kickstart == "optimal") == bool(config.kickstart_reference),
        "kickstart_reference is the optimal teacher's run: set it with kickstart 'optimal', and only then",
    )
