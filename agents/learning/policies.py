"""Policies by name or path, all with Stable-Baselines3's ``predict`` acting in the env's action units.

:func:`load_policy` turns a spec into an object with
``predict(obs, state=None, episode_start=None, deterministic=True)`` that returns the *env's*
normalized action, float32, shape ``(n, 1)`` (or ``(1,)`` for one observation):

* ``"yoyo"``: the note's yo-yo law (:class:`baselines.YoYoPolicy`);
* ``"pump"``: the smooth pump law (:class:`baselines.PumpPolicy`);
* ``"yoyo"``: the note's yo-yo law (:class:`baselines.YoYoPolicy`; on an elastic tether with its
  stretch limits that keep the elastic tether taut);
* ``"yoyo_unlimited"``, ``"yoyo_limited"``: the law without / with the stretch limits on either tether;
* ``"zero"``: no reeling (:class:`baselines.ZeroPolicy`);
* ``"ppo"``: the shipped PPO hybrid, ``agents/models/ppo_default/``; ``"ppo_e2e"``: the shipped end-to-end
  PPO policy, ``agents/models/ppo_e2e/``; ``"ppo_elastic"``: the hybrid trained on the elastic tether,
  ``agents/models/ppo_elastic/``; ``"ppo_measured"``: the hybrid trained on measured angles (1e-3 rad, through
  the Kalman filter), ``agents/models/ppo_measured/``;
* a path to a model directory (:mod:`agents.learning.model_dir`), or to the ``model.zip`` inside one.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from agents.errors import UserError
from agents.learning.hybrid import YoYoFinisher
from agents.learning.model_dir import (
    META_FILE,
    MODEL_FILE,
    check_compatible,
    check_sensing,
    load_policy_network,
    read_model_meta,
    resolve_model_dir,
)
from agents.learning.model_schema import check_interface
from agents.sensing import STATE, Sensing
from baselines import PumpPolicy, YoYoPolicy, ZeroPolicy
from baselines.policy import Acted, BatchedPolicy, Observations, SB3Policy, Starts
from tether_env import TetherParams, params_of
from tether_env.envs.interface import AgentInterface

if TYPE_CHECKING:
    from stable_baselines3.common.policies import BasePolicy

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
SHIPPED_MODELS = {
    "ppo": "ppo_default",
    "ppo_e2e": "ppo_e2e",
    "ppo_elastic": "ppo_elastic",
    "ppo_measured": "ppo_measured",
}
"""The shipped learned policies by name: their model directories under ``agents/models/``."""


def _yoyo_unlimited(env: Any) -> YoYoPolicy:
    return YoYoPolicy(env, stretch_limits=False)


def _yoyo_limited(env: Any) -> YoYoPolicy:
    return YoYoPolicy(env, stretch_limits=True)


BASELINES: dict[str, Callable[[Any], BatchedPolicy]] = {
    "yoyo": YoYoPolicy,
    "yoyo_unlimited": _yoyo_unlimited,
    "yoyo_limited": _yoyo_limited,
    "pump": PumpPolicy,
    "zero": ZeroPolicy,
}
SHIPPED_NAME = "ppo"
POLICY_NAMES = ("yoyo", "pump", "zero", *SHIPPED_MODELS, "yoyo_unlimited", "yoyo_limited")
"""Every policy name, the common ones first."""


class RecurrentState(NamedTuple):
    """A recurrent policy's ``state`` between steps: its LSTM's hidden and cell states, each
    ``(layers, n, units)``, and what a non-recurrent one would carry (the step limit's last command)."""

    lstm: tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]
    carried: Any


class LearnedPolicy(SB3Policy):
    """A trained policy network acting in the env's action units.

    The network (any algorithm's: :mod:`agents.learning.algorithms`) sees the interface's features of the
    observation; its output (the mean action when ``deterministic``, squashed by tanh for the off-policy
    actors) goes through the interface's target-length command, and, for the ``"yoyo_finish"`` hybrid,
    through the :class:`~agents.learning.hybrid.YoYoFinisher`.  The policy and its finisher hold one
    interface: setting :attr:`interface` sets the finisher's.  A recurrent network (RecurrentPPO's) carries
    its LSTM states in SB3's ``state`` (a :class:`RecurrentState`), zeroed where ``episode_start`` says an
    episode starts (and for all envs when ``state`` is None): pass the returned state back each step.
    """

    def __init__(
        self,
        network: BasePolicy,
        interface: AgentInterface,
        base_policy: str = "none",
        name: str = "ppo",
        meta: dict[str, Any] | None = None,
        notes: list[str] | None = None,
    ) -> None:
        if base_policy not in ("none", "yoyo_finish"):
            raise ValueError(f"unknown base_policy {base_policy!r}; choose 'none' or 'yoyo_finish'")
        self.network = network
        # What the network is, by what it has: an LSTM, an off-policy actor, or PPO's actor-critic.
        self.recurrent = hasattr(network, "lstm_actor")
        self.off_policy = hasattr(network, "actor")
        self.base_policy = base_policy
        self.finisher = YoYoFinisher(interface) if base_policy == "yoyo_finish" else None
        self.interface = interface
        self.name = name
        self.meta = meta or {}
        self.notes = notes or []

    @property
    def interface(self) -> AgentInterface:
        """The agent interface: features in, target-length command out (the finisher's cap too)."""
        return self._interface

    @interface.setter
    def interface(self, interface: AgentInterface) -> None:
        self._interface = interface
        self.params = interface.params
        if self.finisher is not None:
            self.finisher.interface = interface

    def act(self, observation: Observations, state: Any, episode_start: Starts, deterministic: bool) -> Acted:
        features = self.interface.features(observation)
        lstm: Any = None
        if self.recurrent:
            lstm = state.lstm if isinstance(state, RecurrentState) else None
            state = state.carried if isinstance(state, RecurrentState) else None
            output, lstm = self._recurrent_output(features, deterministic, lstm, episode_start)
        else:
            output = self._network_output(features, deterministic)
        command = self.interface.command(output, observation)
        if self.interface.accel_step_limit > 0.0:
            # The state carries the last action per env (SB3's recurrent-state slot): the step limit's memory.
            previous = np.zeros_like(command)
            if state is not None:
                previous = np.array(state, dtype=np.float64).reshape(command.shape)
            if episode_start is not None:
                previous[episode_start] = 0.0
            command = self.interface.limit_step(command, previous, observation)
        if self.finisher is not None:
            command = self.finisher.combine(observation, command, episode_start)
        if self.interface.accel_step_limit > 0.0:
            state = command.copy()
        if self.recurrent:
            state = RecurrentState(lstm, state)
        return command.astype(np.float32), state

    def _network_output(self, features: npt.NDArray[np.float32], deterministic: bool) -> npt.NDArray[np.float64]:
        import torch

        network: Any = self.network
        with torch.no_grad():
            obs = torch.as_tensor(features)
            if self.off_policy:
                # SB3's predict without its overhead: the tanh-squashed actor (its mean when deterministic).
                raw = network.actor(obs, deterministic=deterministic).numpy()
            elif deterministic:
                # The Gaussian's mean, clipped to the action space: SB3's deterministic predict, without its overhead.
                features_t = network.extract_features(obs, network.pi_features_extractor)
                assert isinstance(features_t, torch.Tensor)
                raw = network.action_net(network.mlp_extractor.forward_actor(features_t)).numpy()
            else:
                raw = network.get_distribution(obs).sample().numpy()
        return np.clip(raw, -1.0, 1.0).astype(np.float64).reshape(-1, 1)

    def _recurrent_output(self, features: npt.NDArray[np.float32], deterministic: bool, lstm: Any,
                          episode_start: Starts) -> tuple[npt.NDArray[np.float64], Any]:  # fmt: skip
        """The LSTM policy's action for one step of ``n`` envs, and its new LSTM states."""
        import torch

        network: Any = self.network
        n = features.shape[0]
        if lstm is None or lstm[0].shape[1] != n:
            shape = network.lstm_hidden_state_shape  # (layers, 1, units)
            lstm = (np.zeros((shape[0], n, shape[2]), np.float32), np.zeros((shape[0], n, shape[2]), np.float32))
            episode_start = np.ones(n, dtype=np.bool_)
        starts = np.zeros(n, np.float32) if episode_start is None else episode_start.astype(np.float32)
        with torch.no_grad():
            states = (torch.as_tensor(lstm[0]), torch.as_tensor(lstm[1]))
            distribution, states = network.get_distribution(torch.as_tensor(features), states, torch.as_tensor(starts))
            raw = distribution.get_actions(deterministic=deterministic).numpy()
        lstm = (states[0].numpy(), states[1].numpy())
        return np.clip(raw, -1.0, 1.0).astype(np.float64).reshape(-1, 1), lstm


class BaselinePolicy(SB3Policy):
    """A scripted baseline (``baselines.YoYoPolicy`` or ``ZeroPolicy``) under its policy name."""

    def __init__(self, name: str, factory: Callable[[Any], BatchedPolicy], params: TetherParams) -> None:
        self.name = name
        self.params = params
        self.notes: list[str] = []
        self.inner = factory(params)

    def act(self, observation: Observations, state: Any, episode_start: Starts, deterministic: bool) -> Acted:
        return self.inner.act(observation, state, episode_start, deterministic)


def interface_of(meta: dict[str, Any], params: TetherParams) -> AgentInterface:
    """The :class:`AgentInterface` a model was trained with, for an env with ``params``.

    The interface record of ``meta`` (``model.json``) is checked against the schema first
    (:mod:`agents.learning.model_schema`): a bad one gets one line naming the field.
    """
    spec = meta.get("interface")
    try:
        check_interface("interface", spec)
    except ValueError as exc:
        raise UserError(f"{META_FILE}: {exc}") from None
    assert isinstance(spec, dict)
    return AgentInterface(
        params,
        target_range=float(spec["target_range"]),
        tracking_rate=float(spec["tracking_rate"]),
        cap_share=float(spec["cap_share"]),
        target_shape=str(spec.get("target_shape", "linear")),
        accel_step_limit=float(spec.get("accel_step_limit", 0.0)),
        kind=str(spec["kind"]),
        stop_margin=float(spec.get("stop_margin", AgentInterface.stop_margin)),
    )


def policy_label(spec: str | Path) -> str:
    """Short name of a policy spec for tables and plots."""
    text = str(spec)
    if text in POLICY_NAMES:
        return text
    path = Path(text)
    if path.suffix == ".zip":
        path = path.parent
    if path.name in ("model", "best_model") or path.parent.name == "checkpoints":
        # RUN/model, RUN/best_model, RUN/checkpoints/step_N: name the run too
        run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
        if run.name:
            return f"{run.name}/{path.name}"
    return path.name or text


def load_policy(spec: str | Path, env_or_params: Any = None, sensing: Sensing = STATE) -> Any:
    """A policy with SB3's ``predict`` interface, acting in the env's action units.

    ``spec``: a name of :data:`POLICY_NAMES` (a baseline or a shipped model) or a path to a model directory or
    its ``model.zip``.  ``env_or_params``: the evaluation env (single, vector or SB3 adapter) or its
    :class:`~tether_env.TetherParams` (default parameters if None).  ``sensing``: what the policy will be
    shown (default: the exact state).  Raises :class:`~agents.errors.UserError` for an unknown name, a
    missing or corrupt model, or a model trained for another env or on measured angles for an exact one.
    """
    params = TetherParams() if env_or_params is None else params_of(env_or_params)
    text = str(spec)
    if text in BASELINES:
        return BaselinePolicy(text, BASELINES[text], params)
    if text in SHIPPED_MODELS:
        model_dir = MODELS_DIR / SHIPPED_MODELS[text]
        if not (model_dir / MODEL_FILE).is_file():
            raise UserError(
                f"the shipped {text} model is missing ({model_dir}); train one with `tether-rl train` "
                "and pass its model directory, or choose other policies (e.g. --policies yoyo,zero)"
            )
        return load_model_dir(model_dir, params, name=text, sensing=sensing)
    path = Path(text).expanduser()
    if not path.exists() and not _looks_like_path(text):
        raise UserError(
            f"unknown policy {text!r}; choose one of {', '.join(POLICY_NAMES)} or give a path to a model "
            f"directory or its {MODEL_FILE}"
        )
    zip_path = path if path.is_file() and path.suffix == ".zip" else None
    return load_model_dir(resolve_model_dir(path), params, name=policy_label(text), zip_path=zip_path, sensing=sensing)


def _looks_like_path(text: str) -> bool:
    return "/" in text or "\\" in text or text.endswith(".zip") or text.startswith((".", "~"))


def load_model_dir(
    model_dir: Path,
    params: TetherParams,
    name: str = "ppo",
    zip_path: Path | None = None,
    sensing: Sensing = STATE,
) -> LearnedPolicy:
    """Load a model directory as a :class:`LearnedPolicy` for an env with ``params``, shown ``sensing``.

    ``zip_path``: the SB3 zip to read the weights from, if not the directory's ``model.zip``.
    """
    meta = read_model_meta(model_dir)
    notes = check_compatible(meta, params, where=f"model {model_dir}")
    notes += check_sensing(meta, sensing, where=f"model {model_dir}")
    interface = interface_of(meta, params)
    network = load_policy_network(model_dir, meta, interface, zip_path)
    return LearnedPolicy(network, interface, base_policy=meta["base_policy"], name=name, meta=meta, notes=notes)
