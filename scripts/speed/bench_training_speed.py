"""Training throughput of our PPO config on TetherLibration-v0 against the same PPO on Pendulum-v1.

Both run Stable-Baselines3's PPO with the hyperparameters of the shipped config
(agents/configs/ppo_default.yaml, or --config), the same number of parallel
envs, the same VecNormalize wrapping and the same torch thread count:

* ours: the batched env stack of ``agents.learning.training.make_training_env`` (all sub-envs in one compiled call);
* Pendulum-v1: ``DummyVecEnv`` of ``gym.make("Pendulum-v1")`` (with SB3's Monitor), the
  standard way to train on it.

Short ``learn()`` runs alternate between the two (after a warm-up of each); the
figure is env steps per second of wall time, rollouts and updates together,
and the result is the ratio of the medians (ours / Pendulum; target >= 0.8).

    python scripts/speed/bench_training_speed.py [--trials 5] [--iterations 2] [--n-envs N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from agents.learning.config import TrainConfig, default_config, load_config
from agents.learning.training import make_model, make_training_env, wrap_normalization


def pendulum_env(config: TrainConfig) -> VecEnv:
    venv: VecEnv = make_vec_env("Pendulum-v1", n_envs=config.n_envs, seed=config.seed, vec_env_cls=DummyVecEnv)
    return wrap_normalization(venv, config)  # the same wrapping as our env's


def timed_learn(model: Any, steps: int) -> float:
    """Env steps per second of one ``learn(steps)`` call."""
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False, progress_bar=False)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", type=Path, default=None, help="YAML config (default: the shipped one)")
    parser.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: the config's)")
    parser.add_argument("--trials", type=int, default=5, help="timed runs of each env")
    parser.add_argument("--iterations", type=int, default=2, help="PPO iterations (rollout + update) per run")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: the config's)")
    args = parser.parse_args()

    config = default_config() if args.config is None else load_config(args.config, base=default_config())
    if args.n_envs is not None:
        config = config.replace(n_envs=args.n_envs)
    threads = args.threads or config.torch_threads
    torch.set_num_threads(threads)
    steps = args.iterations * config.n_steps * config.n_envs

    models = {
        "TetherLibration-v0": make_model(config, make_training_env(config), tensorboard_log=None),
        "Pendulum-v1": make_model(config, pendulum_env(config), tensorboard_log=None),
    }
    for model in models.values():  # warm-up: JIT, allocations, first reset
        timed_learn(model, config.n_steps * config.n_envs)

    rates: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.trials):
        for name, model in models.items():
            rates[name].append(timed_learn(model, steps))

    print(
        f"PPO (SB3), n_envs={config.n_envs}, n_steps={config.n_steps}, batch_size={config.batch_size}, "
        f"n_epochs={config.n_epochs}, net_arch={list(config.net_arch)}, torch threads={threads}; "
        f"{args.trials} alternating runs of {steps:,} steps each"
    )
    medians = {}
    for name, values in rates.items():
        medians[name] = statistics.median(values)
        runs = ", ".join(f"{v:,.0f}" for v in values)
        print(f"  {name:<20} median {medians[name]:>9,.0f} env steps/s   (runs: {runs})")
    ratio = medians["TetherLibration-v0"] / medians["Pendulum-v1"]
    print(f"  ratio ours / Pendulum-v1: {ratio:.2f} (target >= 0.8)")


if __name__ == "__main__":
    main()
