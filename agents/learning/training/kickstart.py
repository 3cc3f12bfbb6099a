"""Kickstarting: start PPO from a teacher's behaviour instead of from scratch.

Before the first PPO update, :func:`kickstart` fits the policy network's mean action to a teacher's
action on the training env's own observations (behaviour cloning, with one round of DAgger: the second
batch of states is visited by the fitted student and labelled by the teacher), and the value network to
the discounted returns of those rollouts (in the normalized reward units PPO then learns in).  PPO then
learns from the env's reward alone; the teacher is not consulted again.  Teachers:

* ``"pump"``: :class:`baselines.PumpPolicy`, the smooth pump law, which acts on the interface's action u
  (a target-length interface);
* ``"optimal"``: the trajectories of a ``tether-rl optimal --reference flyable`` run on training states
  (``reference``: its output directory).  Each solution's actions are replayed in the env from its initial
  state; the samples are the env's observations up to the capture and through one capture hold after it, the
  labels the actions themselves (a reel-command interface) or the target lengths whose PD law asks for them
  (a target-length interface).  No second batch: a
  reference labels only the states of its own trajectories (DAgger would need a solve per visited state),
  so the value is fitted to the student's own returns on the training env.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from agents.errors import UserError
from baselines import PumpPolicy
from tether_env import TetherLibrationEnv
from tether_env.envs.interface import AgentInterface
from tether_env.physics.elastic import reel_law_from_action
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.task.spaces import observation_to_state

TEACHERS = ("none", "pump", "optimal")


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


Batch = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Features, labels, rewards and dones of a rollout, each (steps, n_envs, ...)."""


def _rollout(env: VecEnv, steps: int, act: Any, teacher: Callable[[np.ndarray], np.ndarray],
             rng: np.random.Generator, noise: float, progress: Callable[[int], None]) -> Batch:  # fmt: skip
    """Step ``env`` with ``act(features, label)`` plus Gaussian noise; returns features, the teacher's labels of
    the env's observations, rewards, dones."""
    obs = np.asarray(env.reset())
    feats, labels, rewards, dones = [], [], [], []
    for _ in range(steps):
        label = teacher(obs[:, :6])  # the features start with the env's observation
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


def _label(interface: AgentInterface, action: float, observation: np.ndarray) -> float:
    """The interface output that asks for ``action``: the command itself (reel command), or the target length
    whose PD law asks for the action's length acceleration at this state (target length; clipped to the
    range, so strokes stronger than the tracking law's reach are weakened)."""
    if interface.kind == "reel_command":
        return action
    p = interface.params
    state = observation_to_state(np.asarray(observation, dtype=np.float64).reshape(1, 6), p)
    length, rate = float(state.length[0]), float(state.length_dot[0])
    gain, offset = reel_law_from_action(np.array([action]), p.deploy_accel_gain, p.brake_accel_limit)
    accel = float(gain[0]) * length + float(offset[0])
    w = interface.tracking_rate
    target = length + (accel + 2.0 * w * rate) / (w * w)
    return float(interface.output_for(target - p.nominal_length))


def reference_samples(reference: str | Path, interface: AgentInterface) -> tuple[np.ndarray, np.ndarray]:
    """(features (n, 13), labels (n, 1)) of a ``tether-rl optimal`` run's trajectories (see the module docs):
    every solved episode whose actions, replayed as float32, capture; UserError when it has none."""
    import json

    directory = Path(reference)
    try:
        results = json.loads((directory / "results.json").read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"kickstart_reference {directory}: no readable results.json of tether-rl optimal "
                        f"({exc})") from None  # fmt: skip
    params = interface.params
    hold = params.capture_hold_steps
    env = TetherLibrationEnv(params=params)
    feats, labels = [], []
    for episode in results.get("episodes", []):
        capture = episode.get("float32_capture_time_orbits")
        if not episode.get("success") or capture is None:
            continue
        actions = np.load(directory / episode["actions_file"]).astype(np.float32)
        state = {name: float(episode["initial_state"][name]) for name in STATE_FIELDS}
        obs, _ = env.reset(options={"initial_state": state})
        capture_step = round(capture * params.orbit_period / params.control_interval)
        for k in range(min(env.max_episode_steps, capture_step + max(hold, 1))):
            action = actions[k] if k < actions.size else np.float32(0.0)
            feats.append(interface.features(obs))
            labels.append(_label(interface, float(action), obs))
            obs, _, terminated, _, _ = env.step(np.array([action], dtype=np.float32))
            if terminated:
                break
    if not feats:
        raise UserError(f"kickstart_reference {directory}: no solved episode whose float32 replay captures")
    return np.asarray(feats, dtype=np.float32), np.asarray(labels, dtype=np.float32).reshape(-1, 1)


def kickstart(model: PPO, env: VecEnv, interface: AgentInterface, teacher_name: str, steps: int, epochs: int,
              seed: int, progress: Callable[[int], None] | None = None,
              reference: str | Path | None = None) -> KickstartRecord:  # fmt: skip
    """Fit ``model``'s policy mean and value to the teacher on ``env`` (see the module docs); the teacher acts
    in the units of the student's ``interface``; ``reference``: the optimal run of the ``"optimal"`` teacher.
    ``progress`` is called with 1 after each rollout step and each fit epoch, :func:`kickstart_work` times in
    all."""
    if teacher_name not in TEACHERS[1:]:
        raise ValueError(f"unknown kickstart teacher {teacher_name!r}; choose one of {list(TEACHERS)}")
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
    if teacher_name == "optimal":
        if reference is None:
            raise ValueError("the optimal teacher needs its reference run (kickstart_reference)")
        x, y = reference_samples(reference, interface)
        policy_mse = _fit(actor, mean_action, x, y, 2 * epochs, seed, tick)
        student_run = _rollout(env, steps, student, lambda obs: np.zeros((len(obs), 1)), rng, noise, tick)
        tick(steps)  # no second batch to visit
        value_mse = _fit_value(critic, value, [student_run], steps, model.gamma, epochs, seed + 2, tick)
        return KickstartRecord(teacher_name, len(x), policy_mse, value_mse)
    pump = PumpPolicy(interface.params, interface=interface)
    batches = [_rollout(env, steps, lambda _obs, label: label, pump.output, rng, noise, tick)]
    x, y = batches[0][0].reshape(-1, batches[0][0].shape[-1]), batches[0][1].reshape(-1, 1)
    _fit(actor, mean_action, x, y, epochs, seed, tick)
    batches.append(_rollout(env, steps, student, pump.output, rng, noise, tick))  # DAgger: the student's states
    feats = np.concatenate([b[0] for b in batches])
    labels = np.concatenate([b[1] for b in batches])
    x, y = feats.reshape(-1, feats.shape[-1]), labels.reshape(-1, 1)
    policy_mse = _fit(actor, mean_action, x, y, epochs, seed + 1, tick)
    value_mse = _fit_value(critic, value, batches, steps, model.gamma, epochs, seed + 2, tick)
    return KickstartRecord(teacher_name, len(x), policy_mse, value_mse)


def _fit_value(critic: list[torch.nn.Parameter], value: Any, batches: list[Batch], steps: int,
               gamma: float, epochs: int, seed: int, progress: Callable[[int], None]) -> float:  # fmt: skip
    """Fit the value to the discounted returns of rollouts, each with at least about 2 / (1 - gamma) steps of
    rollout after the states it uses."""
    usable = max(1, steps - int(2.0 / (1.0 - gamma)))
    width = batches[0][0].shape[-1]
    vx = np.concatenate([b[0][:usable] for b in batches]).reshape(-1, width)
    vy = np.concatenate([_returns(b[2], b[3], gamma)[:usable] for b in batches]).reshape(-1, 1)
    return _fit(critic, value, vx, vy, epochs, seed, progress)
