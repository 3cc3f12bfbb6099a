"""Kickstarting: start PPO or RecurrentPPO from a teacher's behaviour instead of from scratch.

Before the first update, :func:`kickstart` fits the policy network's mean action to a teacher's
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
  (a target-length interface; after the capture, the nominal length: the reference's zero command there says
  "hold this length" in target units, which taught the clone to hold wherever it had drifted).  No second
  batch: a reference labels only the states of its own trajectories (DAgger would need a solve per visited
  state), so the value is fitted to the student's own returns on the training env.  PPO only.

RecurrentPPO's policy and value sit behind LSTMs: they are fitted on sequences, each sub-env's rollout cut
into :data:`SEQUENCE_STEPS`-step pieces that start from a zero LSTM state (back-propagation through those
steps), with the state zeroed again where an episode starts inside a piece; its student acts with its LSTM
state carried from step to step.  The off-policy algorithms learn from scratch (``TrainConfig`` refuses a
kickstart for them: :data:`agents.learning.algorithms.KICKSTART_ALGOS`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from agents.errors import UserError
from baselines import PumpPolicy
from tether_env import TetherLibrationEnv
from tether_env.envs.interface import AgentInterface
from tether_env.physics.elastic import reel_law_from_action
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.task.spaces import observation_to_state

TEACHERS = ("none", "pump", "optimal")
SEQUENCE_STEPS = 64
"""RecurrentPPO: the length of the sequences the LSTMs are fitted on (steps of one sub-env)."""
FIT_BATCH = 4096
"""Samples per step of the fits (RecurrentPPO: this many steps, in whole sequences)."""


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
    """Step ``env`` with ``act(features, label, starts)`` plus Gaussian noise (``starts``: which sub-envs start an
    episode); returns features, teacher labels, rewards, dones, each ``(steps, n_envs, ...)``."""
    obs = np.asarray(env.reset())
    feats, labels, rewards, dones = [], [], [], []
    starts = np.ones(env.num_envs, dtype=np.bool_)
    for _ in range(steps):
        label = teacher(obs[:, :6])  # the features start with the env's observation
        action = np.clip(act(obs, label, starts) + rng.normal(0.0, noise, size=label.shape), -1.0, 1.0)
        feats.append(obs)
        labels.append(label)
        next_obs, reward, done, _ = env.step(action.astype(np.float32))
        obs = np.asarray(next_obs)
        rewards.append(reward)
        dones.append(done)
        starts = np.asarray(done, dtype=np.bool_)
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
         epochs: int, seed: int, progress: Callable[[int], None], batch: int = FIT_BATCH) -> float:  # fmt: skip
    """Adam on the mean squared error of ``predict(x)`` against ``y`` over minibatches of ``batch`` rows;
    returns the last epoch's error."""
    optimizer = torch.optim.Adam(module_params, lr=1e-3)
    xt, yt = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    generator = torch.Generator().manual_seed(seed)
    loss = torch.tensor(0.0)
    for _ in range(epochs):
        for idx in torch.randperm(len(xt), generator=generator).split(batch):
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
    nominal = float(interface.output_for(0.0)) if interface.kind == "target_length" else None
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
            captured = k >= capture_step and nominal is not None
            labels.append(nominal if captured else _label(interface, float(action), obs))
            obs, _, terminated, _, _ = env.step(np.array([action], dtype=np.float32))
            if terminated:
                break
    if not feats:
        raise UserError(f"kickstart_reference {directory}: no solved episode whose float32 replay captures")
    return np.asarray(feats, dtype=np.float32), np.asarray(labels, dtype=np.float32).reshape(-1, 1)


def kickstart(model: BaseAlgorithm, env: VecEnv, interface: AgentInterface, teacher_name: str, steps: int,
              epochs: int, seed: int, progress: Callable[[int], None] | None = None,
              reference: str | Path | None = None) -> KickstartRecord:  # fmt: skip
    """Fit ``model``'s policy mean and value to the teacher on ``env`` (see the module docs); the teacher acts
    in the units of the student's ``interface``; ``reference``: the optimal run of the ``"optimal"`` teacher.
    ``progress`` is called with 1 after each rollout step and each fit epoch, :func:`kickstart_work` times in
    all."""
    if teacher_name not in TEACHERS[1:]:
        raise ValueError(f"unknown kickstart teacher {teacher_name!r}; choose one of {list(TEACHERS)}")
    tick = progress if progress is not None else _no_progress
    policy: Any = model.policy
    rng = np.random.default_rng(seed)
    noise = float(np.exp(policy.log_std.detach().numpy()).mean())
    heads = _RecurrentHeads(policy, steps) if hasattr(policy, "lstm_actor") else _Heads(policy)
    gamma = float(model.gamma)  # type: ignore[attr-defined]

    def samples(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        pairs = [heads.samples(*part) for part in parts]
        return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])

    if teacher_name == "optimal":
        if reference is None or isinstance(heads, _RecurrentHeads):
            raise ValueError("the optimal teacher fits PPO's policy, from its reference run (kickstart_reference)")
        x, y = reference_samples(reference, interface)
        policy_mse = _fit(heads.actor, heads.mean_action, x, y, 2 * epochs, seed, tick, heads.batch)
        run = _rollout(env, steps, heads.student(), lambda obs: np.zeros((len(obs), 1)), rng, noise, tick)
        tick(steps)  # no second batch to visit
        usable = heads.usable(max(1, steps - int(2.0 / (1.0 - gamma))))
        vx, vy = heads.samples(run[0][:usable], _returns(run[2], run[3], gamma)[:usable], run[3][:usable])
        value_mse = _fit(heads.critic, heads.value, vx, vy, epochs, seed + 2, tick, heads.batch)
        return KickstartRecord(teacher_name, len(x), policy_mse, value_mse)
    teacher = PumpPolicy(interface.params, interface=interface).output
    batches = [_rollout(env, steps, lambda _obs, label, _starts: label, teacher, rng, noise, tick)]
    x, y = samples([(batches[0][0], batches[0][1], batches[0][3])])
    _fit(heads.actor, heads.mean_action, x, y, epochs, seed, tick, heads.batch)
    batches.append(_rollout(env, steps, heads.student(), teacher, rng, noise, tick))  # DAgger: the student's states
    x, y = samples([(b[0], b[1], b[3]) for b in batches])
    policy_mse = _fit(heads.actor, heads.mean_action, x, y, epochs, seed + 1, tick, heads.batch)
    # Value targets: returns with at least about 1 / (1 - gamma) steps of rollout after them.
    usable = heads.usable(max(1, steps - int(2.0 / (1.0 - gamma))))
    vx, vy = samples([(b[0][:usable], _returns(b[2], b[3], gamma)[:usable], b[3][:usable]) for b in batches])
    value_mse = _fit(heads.critic, heads.value, vx, vy, epochs, seed + 2, tick, heads.batch)
    return KickstartRecord(teacher_name, int(y.size), policy_mse, value_mse)


class _Heads:
    """PPO's policy mean and value heads, fitted on single steps."""

    batch = FIT_BATCH

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.actor = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
        self.critic = [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]

    def mean_action(self, x: torch.Tensor) -> torch.Tensor:
        features = self.policy.extract_features(x, self.policy.pi_features_extractor)
        return self.policy.action_net(self.policy.mlp_extractor.forward_actor(features))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        features = self.policy.extract_features(x, self.policy.vf_features_extractor)
        return self.policy.value_net(self.policy.mlp_extractor.forward_critic(features))

    def student(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        def act(obs: np.ndarray, _label: np.ndarray, _starts: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return self.mean_action(torch.as_tensor(obs, dtype=torch.float32)).numpy()

        return act

    def usable(self, steps: int) -> int:
        return steps

    def samples(self, feats: np.ndarray, targets: np.ndarray, _dones: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows of (features, target) from ``(steps, n_envs, ...)`` arrays."""
        return feats.reshape(-1, feats.shape[-1]), targets.reshape(-1, 1)


class _RecurrentHeads(_Heads):
    """RecurrentPPO's policy mean and value, behind their LSTMs, fitted on sequences (see the module docs).

    A sample is one sequence: its features with a last column that says where an episode starts."""

    def __init__(self, policy: Any, steps: int) -> None:
        self.policy = policy
        self.length = min(SEQUENCE_STEPS, steps)
        self.batch = max(1, FIT_BATCH // self.length)
        self.actor = [*policy.lstm_actor.parameters(), *policy.mlp_extractor.policy_net.parameters(),
                      *policy.action_net.parameters()]  # fmt: skip
        critic_lstm = [] if policy.lstm_critic is None else list(policy.lstm_critic.parameters())
        self.critic = [*critic_lstm, *policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]

    def _unpack(self, x: torch.Tensor) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor], torch.Tensor]:
        """Sequence-major features, zero LSTM states and episode starts of a batch of sequences."""
        layers, _, units = self.policy.lstm_hidden_state_shape
        zeros = torch.zeros(layers, x.shape[0], units)
        return x[..., :-1].reshape(-1, x.shape[-1] - 1), (zeros, zeros.clone()), x[..., -1].reshape(-1)

    def mean_action(self, x: torch.Tensor) -> torch.Tensor:
        obs, states, starts = self._unpack(x)
        distribution, _ = self.policy.get_distribution(obs, states, starts)
        return distribution.distribution.mean.reshape(x.shape[0], x.shape[1], -1)

    def value(self, x: torch.Tensor) -> torch.Tensor:
        obs, states, starts = self._unpack(x)
        return self.policy.predict_values(obs, states, starts).reshape(x.shape[0], x.shape[1], -1)

    def student(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        state: list[tuple[torch.Tensor, torch.Tensor]] = []

        def act(obs: np.ndarray, _label: np.ndarray, starts: np.ndarray) -> np.ndarray:
            if not state:
                layers, _, units = self.policy.lstm_hidden_state_shape
                state.append((torch.zeros(layers, len(obs), units), torch.zeros(layers, len(obs), units)))
            x, starts_t = torch.as_tensor(obs, dtype=torch.float32), torch.as_tensor(starts, dtype=torch.float32)
            with torch.no_grad():
                distribution, state[0] = self.policy.get_distribution(x, state[0], starts_t)
                return distribution.distribution.mean.numpy()

        return act

    def usable(self, steps: int) -> int:
        return max(self.length, steps // self.length * self.length)

    def samples(self, feats: np.ndarray, targets: np.ndarray, dones: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sequences of (features and starts, targets): each sub-env's steps cut into pieces of ``length``."""
        pieces = len(feats) // self.length
        usable = pieces * self.length
        starts = np.zeros(dones.shape, dtype=np.float32)
        starts[1:] = dones[:-1]  # an episode starts the step after one ended
        x = np.concatenate([feats, starts[..., None]], axis=-1)[:usable]

        def cut(a: np.ndarray) -> np.ndarray:
            # (steps, envs, k) -> (envs * pieces, length, k): one sub-env's consecutive steps per sequence
            return a.reshape(pieces, self.length, a.shape[1], -1).transpose(2, 0, 1, 3).reshape(-1, self.length,
                                                                                               a.shape[-1])  # fmt: skip

        xs = cut(x)
        xs[:, 0, -1] = 0.0  # each piece starts from a zero state anyway
        return xs, cut(targets.reshape(*targets.shape[:2], 1)[:usable])
