"""Kickstarting: start PPO from a teacher's behaviour instead of from scratch.

Before the first PPO update, :func:`kickstart` fits the policy network's mean action to a teacher's
action on the training env's own observations (behaviour cloning, with one round of DAgger: the second
batch of states is visited by the fitted student and labelled by the teacher), and the value network to
the discounted returns of those rollouts (in the normalized reward units PPO then learns in).  PPO then
learns from the env's reward alone; the teacher is not consulted again.  The teacher is
:class:`baselines.PumpPolicy`, the smooth pump law, which acts on the interface's action u.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from baselines import PumpPolicy
from tether_env.envs.interface import AgentInterface

TEACHERS = ("none", "pump")


@dataclass
class KickstartRecord:
    """What the kickstart did, for the run record."""

    teacher: str
    samples: int
    policy_mse: float
    """Mean squared error of the fitted mean action against the teacher's, on the last batch (u units)."""
    value_mse: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def kickstart_work(steps: int, epochs: int) -> int:
    """The units of work :func:`kickstart` reports to its ``progress``: each rollout step, each fit epoch."""
    return 2 * steps + 3 * epochs


def _no_progress(_done: int) -> None:
    pass


def _rollout(env: VecEnv, steps: int, act: Any, teacher: PumpPolicy, rng: np.random.Generator, noise: float,
             progress: Callable[[int], None]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Step ``env`` with ``act(features)`` plus Gaussian noise; returns features, teacher labels, rewards, dones."""
    obs = np.asarray(env.reset())
    feats, labels, rewards, dones = [], [], [], []
    for _ in range(steps):
        label = teacher.output(obs[:, :6])  # the features start with the env's observation
        action = np.clip(act(obs, label) + rng.normal(0.0, noise, size=label.shape), -1.0, 1.0)
        feats.append(obs)
        labels.append(label)
        next_obs, reward, done, _ = env.step(action.astype(np.float32))
        obs = np.asarray(next_obs)
        rewards.append(reward)
        dones.append(done)
        progress(1)
    return np.array(feats), np.array(labels), np.array(rewards), np.array(dones)


def _returns(rewards: npt.NDArray[Any], dones: npt.NDArray[Any], gamma: float) -> npt.NDArray[np.float64]:
    """Discounted returns per (step, env), cut at episode ends (and at the end of the rollout)."""
    out = np.zeros(rewards.shape)
    running = np.zeros(rewards.shape[1])
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * running * (1.0 - dones[t])
        out[t] = running
    return out


def _fit(module_params: list[torch.nn.Parameter], predict: Any, x: np.ndarray, y: np.ndarray,
         epochs: int, seed: int, progress: Callable[[int], None]) -> float:  # fmt: skip
    """Adam on the mean squared error of ``predict(x)`` against ``y``; returns the last epoch's error."""
    optimizer = torch.optim.Adam(module_params, lr=1e-3)
    xt, yt = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    generator = torch.Generator().manual_seed(seed)
    loss = torch.tensor(0.0)
    for _ in range(epochs):
        for idx in torch.randperm(len(xt), generator=generator).split(4096):
            loss = torch.mean((predict(xt[idx]) - yt[idx]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        progress(1)
    return float(loss.detach())


def kickstart(model: PPO, env: VecEnv, interface: AgentInterface, teacher_name: str, steps: int, epochs: int,
              seed: int, progress: Callable[[int], None] | None = None) -> KickstartRecord:  # fmt: skip
    """Fit ``model``'s policy mean and value to the teacher on ``env`` (see the module docs); the teacher acts
    in the units of the student's ``interface``.  ``progress`` is called with 1 after each rollout step and
    each fit epoch, :func:`kickstart_work` times in all."""
    if teacher_name not in TEACHERS[1:]:
        raise ValueError(f"unknown kickstart teacher {teacher_name!r}; choose one of {list(TEACHERS)}")
    teacher = PumpPolicy(interface.params, interface=interface)
    tick = progress if progress is not None else _no_progress
    policy = model.policy
    rng = np.random.default_rng(seed)
    noise = float(np.exp(model.policy.log_std.detach().numpy()).mean())

    def mean_action(x: torch.Tensor) -> torch.Tensor:
        features = policy.extract_features(x, policy.pi_features_extractor)
        assert isinstance(features, torch.Tensor)
        return policy.action_net(policy.mlp_extractor.forward_actor(features))

    def value(x: torch.Tensor) -> torch.Tensor:
        features = policy.extract_features(x, policy.vf_features_extractor)
        assert isinstance(features, torch.Tensor)
        return policy.value_net(policy.mlp_extractor.forward_critic(features))

    def student(obs: np.ndarray, _label: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return mean_action(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    actor = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
    critic = [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]
    batches = [_rollout(env, steps, lambda _obs, label: label, teacher, rng, noise, tick)]
    x, y = batches[0][0].reshape(-1, batches[0][0].shape[-1]), batches[0][1].reshape(-1, 1)
    _fit(actor, mean_action, x, y, epochs, seed, tick)
    batches.append(_rollout(env, steps, student, teacher, rng, noise, tick))  # DAgger: the student's states
    feats = np.concatenate([b[0] for b in batches])
    labels = np.concatenate([b[1] for b in batches])
    x, y = feats.reshape(-1, feats.shape[-1]), labels.reshape(-1, 1)
    policy_mse = _fit(actor, mean_action, x, y, epochs, seed + 1, tick)
    # Value targets: returns with at least about 1 / (1 - gamma) steps of rollout after them.
    usable = max(1, steps - int(2.0 / (1.0 - model.gamma)))
    vx = np.concatenate([b[0][:usable] for b in batches]).reshape(-1, feats.shape[-1])
    vy = np.concatenate([_returns(b[2], b[3], model.gamma)[:usable] for b in batches]).reshape(-1, 1)
    value_mse = _fit(critic, value, vx, vy, epochs, seed + 2, tick)
    return KickstartRecord(teacher_name, len(x), policy_mse, value_mse)
