#!/usr/bin/env python
"""What the PPO updates of an end-to-end run do to its policy, measured from one of its checkpoints.

    python scripts/studies/update_probe.py CHECKPOINT [--lr 1e-4 2.5e-5 1e-5] [--updates 4] [--compare CKPT ...]

It rebuilds the run's training env and model from the checkpoint (weights, optimizer state, reward statistics),
collects a rollout as ``learn`` does, and reports, on that rollout's observations, changes of the mean action
the env sees (``clip(mu, -1, 1)``; RMS over the observations):

* the log-probability ratio of the rollout's own actions under the unchanged policy (1 if the data are
  on-policy: any spread is a mismatch between what the policy saw when it acted and what the update trains on);
* for each ``--lr``, one ``train()`` (the run's epochs and minibatches) from the same state: SB3's approx_kl and
  clip fraction and the change of the mean action (whether the step is set by the learning rate or by the clip);
* ``--updates`` consecutive updates at the run's rate (rollout, train, ...): each step's size and the cosine of
  successive steps (a random walk's steps are uncorrelated, a drift's aligned) and the net change against
  sqrt(n) steps;
* for each ``--compare`` checkpoint of the same run, its mean action minus this checkpoint's (inside and outside
  the roll capture bound): over k updates a random walk moves about sqrt(k) steps, a drift k steps.
"""

from __future__ import annotations

import argparse
import copy
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import obs_as_tensor

from agents.learning.config import TrainConfig
from agents.learning.model_dir import MODEL_FILE, read_model_meta, read_weights, restore_normalization
from agents.learning.training.envs import make_model, make_training_env

ROLL_LOG_AMPLITUDE = 8
"""The capture env's observation index of the roll log amplitude (negative: inside the 0.01-rad bound)."""


class _Nothing(BaseCallback):
    def _on_step(self) -> bool:
        return True


def mean_actions(model: PPO, obs: np.ndarray) -> np.ndarray:
    """The mean action as the env applies it (clipped to the action space)."""
    with torch.no_grad():
        mean = model.policy.get_distribution(obs_as_tensor(obs, model.device)).distribution.mean  # type: ignore[attr-defined]
    return np.clip(mean.numpy(), -1.0, 1.0)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sum(a * b) / np.sqrt(np.sum(a * a) * np.sum(b * b)))


def load(checkpoint: Path) -> tuple[TrainConfig, Any, PPO, BaseCallback]:
    """The run's env and model at the checkpoint, with one rollout collected (episodes mid-way, as in training)."""
    config = TrainConfig.from_dict(read_model_meta(checkpoint)["training"]["config"])
    env = make_training_env(config)
    model = make_model(config, env, None)
    zip_path = checkpoint / MODEL_FILE
    model.policy.load_state_dict(read_weights(zip_path, "policy.pth"))
    model.policy.optimizer.load_state_dict(read_weights(zip_path, "policy.optimizer.pth"))
    restore_normalization(env, checkpoint)  # type: ignore[arg-type]
    _, callback = model._setup_learn(10 * config.n_steps * config.n_envs, _Nothing())  # resets the env
    callback.on_training_start(locals(), globals())
    collect(model, env, callback, config, times=2)
    return config, env, model, callback


def collect(model: PPO, env: Any, callback: BaseCallback, config: TrainConfig, times: int = 1) -> None:
    for _ in range(times):
        model.rollout_buffer.reset()
        model.collect_rollouts(env, callback, model.rollout_buffer, n_rollout_steps=config.n_steps)


def zero_update_ratio(model: PPO, config: TrainConfig) -> str:
    buffer = model.rollout_buffer
    obs = buffer.observations.reshape(-1, buffer.observations.shape[-1])
    actions = buffer.actions.reshape(-1, buffer.actions.shape[-1])
    with torch.no_grad():
        _, log_prob, _ = model.policy.evaluate_actions(obs_as_tensor(obs, model.device), torch.as_tensor(actions))
    log_ratio = log_prob.numpy() - buffer.log_probs.reshape(-1)
    clipped = (np.abs(np.exp(log_ratio) - 1) > config.clip_range).mean()
    return f"log ratio RMS {rms(log_ratio):.2e}, max {np.abs(log_ratio).max():.2e}, clip share {clipped:.4f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--lr", type=float, nargs="+", default=[1e-4, 2.5e-5, 1e-5])
    parser.add_argument("--updates", type=int, default=4, help="consecutive updates for the direction test")
    parser.add_argument("--compare", type=Path, nargs="*", default=[], help="other checkpoints of the run")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config, env, model, callback = load(args.checkpoint)
    buffer = model.rollout_buffer
    obs = buffer.observations.reshape(-1, buffer.observations.shape[-1]).copy()
    inside = obs[:, ROLL_LOG_AMPLITUDE] < 0.0
    print(f"{args.checkpoint}: {len(obs)} samples ({inside.mean():.3f} inside the roll bound), "
          f"log_std {model.policy.log_std.item():.3f}")  # type: ignore[operator]
    print(f"  zero update: {zero_update_ratio(model, config)}")
    before = mean_actions(model, obs)
    policy_state = copy.deepcopy(model.policy.state_dict())
    optimizer_state = copy.deepcopy(model.policy.optimizer.state_dict())
    for lr in args.lr:
        model.policy.load_state_dict(policy_state)
        model.policy.optimizer.load_state_dict(optimizer_state)
        model.lr_schedule = lambda _remaining, lr=lr: lr  # type: ignore[misc]
        model.train()
        logged = model.logger.name_to_value
        change = mean_actions(model, obs) - before
        print(f"  one update at lr {lr:.1e}: approx_kl {logged['train/approx_kl']:.2e}, clip fraction "
              f"{logged['train/clip_fraction']:.4f}, mean action change {rms(change):.2e}")
    model.policy.load_state_dict(policy_state)
    model.policy.optimizer.load_state_dict(optimizer_state)
    model.lr_schedule = lambda _remaining: config.learning_rate  # type: ignore[misc]
    steps, previous = [], before
    for _ in range(args.updates):
        model.train()
        now = mean_actions(model, obs)
        steps.append(now - previous)
        previous = now
        collect(model, env, callback, config)
    walk = np.sqrt(len(steps)) * np.mean([rms(d) for d in steps])
    print(f"  {args.updates} updates at lr {config.learning_rate:.1e}: steps "
          + ", ".join(f"{rms(d):.2e}" for d in steps)
          + "; cosines of successive steps " + ", ".join(f"{cosine(a, b):+.2f}" for a, b in itertools.pairwise(steps))
          + f"; net {rms(previous - before):.2e} (sqrt(n) steps: {walk:.2e})")  # fmt: skip
    for other in args.compare:
        probe = make_model(TrainConfig.from_dict(read_model_meta(other)["training"]["config"]), env, None)
        probe.policy.load_state_dict(read_weights(other / MODEL_FILE, "policy.pth"))
        diff = mean_actions(probe, obs) - before
        print(f"  {other.name} minus this: {rms(diff):.2e} (inside the roll bound {rms(diff[inside]):.2e}, "
              f"outside {rms(diff[~inside]):.2e}); cosine with this checkpoint's next update "
              f"{cosine(diff, steps[0]):+.2f}")


if __name__ == "__main__":
    main()
