"""SB3's MLP actor-critic with a leaner forward pass for the rollouts: the same numbers, fewer Python calls.

In a rollout SB3 calls the policy's ``forward`` once per batched env step, on a few dozen observations; there
the tensors are tiny and the time goes to the calls around the arithmetic (module dispatch, a ``Normal``
distribution built and its arguments validated at every step).  :class:`RolloutPolicy` is SB3's
``ActorCriticPolicy`` ("MlpPolicy", the same modules, parameters and state dict) whose ``forward`` runs the
same torch operations in the same order without them: the linear layers and tanh activations as
``nn.Linear`` and ``nn.Tanh`` compute them, the Gaussian sample and its log-probability as
``torch.distributions.Normal`` does (one ``normal_`` draw of the action's shape, so the random stream is
consumed exactly as SB3's), so that actions, values and log-probabilities are bit for bit SB3's
(``tests/agents/training/test_training_equivalence.py``).  Any other set-up (other activations, a state-dependent
exploration, another distribution or feature extractor) falls back to SB3's own ``forward``.  The PPO
update (``evaluate_actions``) and ``predict`` are SB3's.
"""

from __future__ import annotations

import math
from typing import Any, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn
from torch.nn import functional

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
"""The constant of ``torch.distributions.Normal.log_prob``, computed as it computes it."""


def _plain_mlp(net: nn.Module) -> bool:
    """``net`` is a ``Sequential`` of ``Linear`` and ``Tanh`` layers without hooks."""
    return isinstance(net, nn.Sequential) and all(
        type(layer) in (nn.Linear, nn.Tanh) and not (layer._forward_hooks or layer._forward_pre_hooks) for layer in net
    )


def _mlp(net: nn.Sequential, x: th.Tensor) -> th.Tensor:
    """``net(x)`` for a :func:`_plain_mlp`, layer by layer as the layers' own ``forward`` computes it."""
    for layer in net:
        x = functional.linear(x, layer.weight, layer.bias) if type(layer) is nn.Linear else th.tanh(x)
    return x


class RolloutPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` with the rollouts' forward pass made lean (see the module docs)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        extractor = self.mlp_extractor
        self._lean = (
            isinstance(self.action_dist, DiagGaussianDistribution)
            and not self.use_sde
            and not self.squash_output
            and self.share_features_extractor
            and type(self.features_extractor) is FlattenExtractor
            and isinstance(self.observation_space, spaces.Box)
            and not is_image_space(self.observation_space)
            and all(_plain_mlp(net) for net in (extractor.policy_net, extractor.value_net))
            and all(type(head) is nn.Linear for head in (self.action_net, self.value_net))
            and not (self._forward_hooks or self._forward_pre_hooks)
        )
        """Whether the set-up is the one the lean pass reproduces (else SB3's ``forward`` runs)."""

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        if not self._lean:
            return super().forward(obs, deterministic)
        if th.is_grad_enabled():
            return self._lean_forward(obs, deterministic)
        with th.inference_mode():  # the rollouts' no_grad, with less bookkeeping per operation
            return self._lean_forward(obs, deterministic)

    def _lean_forward(self, obs: th.Tensor, deterministic: bool) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        features = obs.float().flatten(1)  # preprocess_obs of a non-image Box, then FlattenExtractor
        latent_pi = _mlp(self.mlp_extractor.policy_net, features)
        latent_vf = _mlp(self.mlp_extractor.value_net, features)
        action_head = cast(nn.Linear, self.action_net)  # as _lean checked
        values = functional.linear(latent_vf, self.value_net.weight, self.value_net.bias)
        mean = functional.linear(latent_pi, action_head.weight, action_head.bias)
        std = th.ones_like(mean) * self.log_std.exp()  # DiagGaussianDistribution.proba_distribution
        if deterministic:
            actions = mean
        else:  # Normal.rsample
            actions = mean + th.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std
        log_prob = -((actions - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI  # Normal.log_prob
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob.sum(dim=1)  # type: ignore[misc]
