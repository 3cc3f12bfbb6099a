"""The training algorithms: their names, the config keys each one uses, and the networks they build.

Five algorithms train on the same env stack: PPO and SAC (Stable-Baselines3), TQC, CrossQ and RecurrentPPO
(sb3-contrib).  PPO and RecurrentPPO learn on-policy from rollouts of ``n_steps x n_envs`` steps; SAC, TQC and
CrossQ learn off-policy from a replay buffer, ``gradient_steps`` updates every ``train_freq`` steps of the
``n_envs`` sub-envs.  A config key that only some of them use is listed in :data:`ALGO_KEYS`;
:class:`~agents.learning.config.TrainConfig` refuses a value other than the key's default under any other
algorithm (a value equal to the default is taken as not set).

The policy record of a ``model.json`` (:func:`network_kwargs`) says what network was built, so that loading
rebuilds the same one from the record alone (:func:`agents.learning.model_dir.build_policy`), with the same
keyword arguments training built it with (:func:`agents.learning.training.envs.make_model`).  Nothing here
imports Stable-Baselines3 until a class is asked for.
"""

from __future__ import annotations

from typing import Any

ALGOS = ("PPO", "SAC", "TQC", "CrossQ", "RecurrentPPO")
"""``TrainConfig.algo`` values: the Stable-Baselines3 / sb3-contrib class names."""
ON_POLICY = ("PPO", "RecurrentPPO")
OFF_POLICY = ("SAC", "TQC", "CrossQ")
RECURRENT = ("RecurrentPPO",)
KICKSTART_ALGOS = ON_POLICY
"""The algorithms the kickstart fits (an actor-critic's policy mean and state value; see
:mod:`agents.learning.training.kickstart`).  The off-policy critics are Q-functions of a state and an
action, which the teacher's returns do not fit without an off-policy evaluation: those learn from scratch."""

ALGO_KEYS: dict[str, tuple[str, ...]] = {
    "n_steps": ON_POLICY,
    "n_epochs": ON_POLICY,
    "gae_lambda": ON_POLICY,
    "clip_range": ON_POLICY,
    "vf_coef": ON_POLICY,
    "max_grad_norm": ON_POLICY,
    # SB3's off-policy actors output their log std (a layer); an initial one is for gSDE, not used here.
    "log_std_init": ON_POLICY,
    "lstm_hidden_size": RECURRENT,
    "n_lstm_layers": RECURRENT,
    "buffer_size": OFF_POLICY,
    "learning_starts": OFF_POLICY,
    "train_freq": OFF_POLICY,
    "gradient_steps": OFF_POLICY,
    "target_entropy": OFF_POLICY,
    "tau": ("SAC", "TQC"),  # CrossQ has no target networks
    "top_quantiles_to_drop_per_net": ("TQC",),
}
"""Config keys that only some algorithms use, with the algorithms that use them."""

OPTIMIZERS = {algo: ("policy.optimizer",) if algo in ON_POLICY else ("actor.optimizer", "critic.optimizer")
              for algo in ALGOS}  # fmt: skip
"""The optimizers each algorithm's SB3 zip always holds (``<name>.pth``; the off-policy ones also hold the
entropy coefficient's when it is learned)."""

#: TQC's distributional critics, sb3-contrib's defaults (recorded in model.json: they shape the network).
TQC_N_QUANTILES = 25
TQC_N_CRITICS = 2

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU"}
"""``model.json`` ``policy.activation`` values and their torch module names."""


def canonical_algo(name: str) -> str:
    """The spelling of :data:`ALGOS` that ``name`` is, in any case (ValueError, one line, if none)."""
    for algo in ALGOS:
        if name.lower() == algo.lower():
            return algo
    raise ValueError(f"unknown algo {name!r}; choose one of {list(ALGOS)} (any case)")


def is_off_policy(algo: str) -> bool:
    return algo in OFF_POLICY


def activation_of(algo: str) -> str:
    """The hidden layers' activation Stable-Baselines3 gives the algorithm's MLP policy."""
    return "tanh" if algo in ON_POLICY else "relu"


def policy_record(algo: str, net_arch: tuple[int, ...], log_std_init: float, lstm_hidden_size: int,
                  n_lstm_layers: int) -> dict[str, Any]:  # fmt: skip
    """The ``policy`` record of ``model.json`` for a network of ``algo`` with these settings."""
    record: dict[str, Any] = {"net_arch": list(net_arch)}
    if algo in ON_POLICY:
        record["log_std_init"] = log_std_init
    record["activation"] = activation_of(algo)
    if algo in RECURRENT:
        record.update(lstm_hidden_size=lstm_hidden_size, n_lstm_layers=n_lstm_layers)
    if algo == "TQC":
        record.update(n_quantiles=TQC_N_QUANTILES, n_critics=TQC_N_CRITICS)
    return record


def network_kwargs(algo: str, record: dict[str, Any]) -> dict[str, Any]:
    """The policy keyword arguments (SB3's ``policy_kwargs``) of the network a policy record describes."""
    arch = list(record["net_arch"])
    if algo in ON_POLICY:
        kwargs: dict[str, Any] = {"net_arch": {"pi": arch, "vf": arch}, "log_std_init": float(record["log_std_init"])}
        if algo in RECURRENT:
            kwargs.update(lstm_hidden_size=int(record["lstm_hidden_size"]), n_lstm_layers=int(record["n_lstm_layers"]))
        return kwargs
    kwargs = {"net_arch": {"pi": arch, "qf": arch}}
    if algo == "TQC":
        kwargs.update(n_quantiles=int(record["n_quantiles"]), n_critics=int(record["n_critics"]))
    return kwargs


def algorithm_class(algo: str) -> Any:
    """The Stable-Baselines3 or sb3-contrib class of ``algo``."""
    if algo in ("PPO", "SAC"):
        import stable_baselines3

        return getattr(stable_baselines3, algo)
    import sb3_contrib

    return getattr(sb3_contrib, algo)


def policy_name(algo: str) -> str:
    """The policy alias the algorithm is built with: an MLP (an LSTM before it for RecurrentPPO)."""
    return "MlpLstmPolicy" if algo in RECURRENT else "MlpPolicy"


def policy_class(algo: str) -> Any:
    """The policy class :func:`policy_name` stands for in ``algo``'s class."""
    return algorithm_class(algo).policy_aliases[policy_name(algo)]
