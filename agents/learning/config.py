"""Training configuration: one documented dataclass, read from YAML.

The defaults of :class:`TrainConfig` are the shipped run; ``agents/configs/ppo_default.yaml``
lists the same values, key by key (a test pins the two equal), and ``tether-rl train`` with no
options trains with it.  A user's YAML file
(``--config``) is laid over those defaults: keys it leaves out keep the
shipped values, and the ``env`` and ``reward`` tables are merged key by key.
Unknown keys and impossible values raise ``ValueError`` with a message that
names the key.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from agents.learning.config_values import TABLES, build_params, check, coerce, renamed_keys
from agents.learning.model_schema import check_log_std_init, check_net_arch
from agents.sensing import Sensing
from tether_env import (
    ENV_ID,
    ENV_ID_CAPTURE,
    ESTIMATORS,
    OBSERVATION_MODES,
    SCENARIOS,
    RewardConfig,
    Scenario,
    SensorParams,
    TetherParams,
    get_scenario,
)
from tether_env.envs.capture import CAPTURE_REWARD, capture_params
from tether_env.envs.interface import KINDS as INTERFACE_KINDS
from tether_env.task.models import tether_model_of

ENV_IDS = (ENV_ID, ENV_ID_CAPTURE)
KICKSTART_TEACHERS = ("none", "pump", "optimal")
"""``TrainConfig.kickstart`` values."""
"""``TrainConfig.env_id`` values."""

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parents[1] / "configs" / "ppo_default.yaml"
"""The shipped configuration (the one that trains the shipped model), every key listed; a test pins it
equal to ``TrainConfig()``."""

BASE_POLICIES = ("none", "yoyo_finish")
"""``TrainConfig.base_policy`` values."""

MAX_SEED = 2**32 - 1
"""numpy's seed range, which Stable-Baselines3 seeds training with (``np.random.seed``)."""
MAX_TIMESTEPS = 1_000_000_000
"""Training timesteps: 500 times the shipped 2,000,000-step run, which took 845 s (about 2,400 steps/s),
so about 5 days; the memory does not grow with the timesteps."""
MAX_N_ENVS = 1024
"""Sub-envs of one training run: PPO collects ``n_steps * n_envs`` steps between updates."""

#: RewardConfig overrides of the shipped run (they score its validation runs).
SHIPPED_REWARD = {"roll_weight": 0.35, "pitch_weight": 0.15, "length_weight": 0.1, "uncaptured_weight": 0.4}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a PPO training run; the defaults are the shipped run.

    Frozen: change a field with :meth:`replace` (which validates again).
    """

    # -- run ---------------------------------------------------------------------------------
    total_timesteps: int = 2_000_000
    """Environment steps (summed over the parallel sub-envs) to train for.  SB3 trains whole
    rollouts, so a run stops at the first multiple of ``n_steps * n_envs`` at or above this."""
    seed: int = 0
    """Seed of PPO (torch, numpy) and of the training envs: sub-env ``i`` draws its
    initial librations from a generator seeded with ``seed + i``."""
    n_envs: int = 32
    """Parallel sub-environments of the batched env (all stepped in one compiled call)."""
    scenario: str = "paper"
    """Named scenario of initial librations to train on (``tether_env.SCENARIOS``)."""
    env_id: str = "TetherLibration-v0"
    """The registered env to train on: ``TetherLibration-v0`` (the hybrid: its objective is the
    ``yoyo_finish`` wrapper) or ``TetherLibrationCapture-v0`` (the end-to-end problem: the env's own capture-time
    reward and held-capture episode end; ``base_policy`` must be ``"none"``).  ``env`` and ``reward`` are
    overrides of that env's own defaults."""
    base_policy: str = "yoyo_finish"
    """``"yoyo_finish"``: the hybrid: the agent pumps roll down and the yo-yo law takes over at its
    roll barrier (0.01 rad) to finish pitch and length; the agent learns the capture time
    (``agents.learning.hybrid.HandoverObjective``).  ``"none"``: the agent commands the env alone and learns
    the env's own reward."""
    roll_cost: float = 3.0
    """``"yoyo_finish"`` only: :attr:`tether_env.RewardConfig.roll_cost` of the hybrid's capture-time objective
    (:meth:`handover_objective`): weight k of the per-step charge ``k dt ln(A_roll / A_capture)`` (orbits;
    A_capture = 0.01 rad) while the agent acts; a dense signal toward the capture time.  (The end-to-end
    env's objective is its ``reward`` table's.)"""
    termination_penalty: float = 12.0
    """``"yoyo_finish"`` only: :attr:`tether_env.RewardConfig.termination_penalty` of the hybrid's objective:
    extra cost (orbits) of an episode that ends early (slack tether, length stop, angle limit), on top of
    the remaining horizon it then loses."""
    accel_step_limit: float = 0.0
    """Largest change of the agent's commanded reel acceleration from one control step to the next (m/s^2;
    0: none; ``tether_env.envs.interface.AgentInterface.accel_step_limit``): for the elastic tether, where each
    step rings the axial mode (``baselines.stretch_limits.interface_step_limit`` derives a safe value)."""
    interface_kind: str = "target_length"
    """The agent interface's kind (``AgentInterface.kind``, ``interface.kind`` in model.json):
    ``"target_length"``, a length the PD law tracks; ``"reel_command"``, the env's reel command itself, the
    action a time-optimal trajectory needs."""
    cap_share: float = 0.75
    """``AgentInterface.cap_share``: share of the static tension (the tension with Lddot = 0, from the
    observation) that a deployment command may use up."""
    torch_threads: int = 1
    """torch intra-op threads; 1 is fastest for this small MLP on a 2-core machine."""
    kickstart: str = "pump"
    """``"pump"``: before the first PPO update, fit the policy's mean to the smooth pump law
    (:class:`baselines.PumpPolicy`) and the value to its returns on the training env, then learn from the
    env's reward alone (``agents.learning.training.kickstart``); ``"optimal"``: fit the policy's mean to
    the trajectories of an optimal reference run (:attr:`kickstart_reference`), the value to the fitted
    policy's returns; ``"none"``: PPO from scratch."""
    kickstart_reference: str = ""
    """``kickstart: optimal`` only: the output directory of ``tether-rl optimal --reference flyable`` on
    training states (seeds apart from the benchmark's and the validation's)."""
    kickstart_steps: int = 4096
    """Control steps per sub-env of each of the two kickstart rollouts (teacher, then student)."""
    kickstart_epochs: int = 20
    """Passes of the kickstart fits over their samples."""

    # -- PPO -------------------------------------------------------------------------------------
    n_steps: int = 512
    """Steps per sub-env per rollout (rollout size is ``n_steps * n_envs``)."""
    batch_size: int = 2048
    """Minibatch size of the PPO update; at most the rollout size."""
    n_epochs: int = 5
    """Passes over each rollout in the PPO update."""
    gamma: float = 0.999
    """Discount factor per control step."""
    gae_lambda: float = 0.98
    """GAE lambda (bias/variance trade-off of the advantage)."""
    learning_rate: float = 3e-4
    """Adam learning rate (constant, or at the start with ``learning_rate_half_life``)."""
    learning_rate_half_life: int = 0
    """Timesteps over which the learning rate halves (exponential decay; 0: constant), counted from the run's
    start, so a longer run only adds updates that shrink: see :func:`agents.learning.training.envs.learning_rate_at`."""
    clip_range: float = 0.2
    """PPO clipping range of the probability ratio."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient."""
    vf_coef: float = 0.5
    """Value-loss coefficient."""
    max_grad_norm: float = 0.5
    """Gradient-norm clipping."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the policy and value MLPs (separate networks)."""
    log_std_init: float = -2.0
    """Initial log standard deviation of the Gaussian policy (-2: exploration moves the target
    length by about 27 m)."""

    # -- normalization -------------------------------------------------------------------------
    normalize_reward: bool = True
    """Scale rewards by a running estimate of the discounted return's std (SB3's VecNormalize;
    the features are O(1) and are not normalized)."""
    clip_reward: float = 100.0
    """VecNormalize's clip of the normalized reward; it also caps the termination
    penalty (in units of the return's std), so keep it large enough for that."""

    # -- evaluation and checkpoints --------------------------------------------------------------
    eval_every: int = 250_000
    """Evaluate on the validation set every this many timesteps (0: never)."""
    eval_episodes: int = 100
    """Size of the fixed validation set of initial conditions."""
    eval_seed: int = 900_000
    """Seed of the validation set: episode ``i`` starts from the state a single env
    draws with ``seed=eval_seed + i``.  Must not overlap the training seeds."""
    checkpoint_every: int = 500_000
    """Save a checkpoint every this many timesteps (0: only at the end or on Ctrl-C)."""

    # -- environment -----------------------------------------------------------------------------
    env: Mapping[str, Any] = field(default_factory=dict)
    """Overrides of :class:`tether_env.TetherParams` fields (e.g. ``control_interval``)."""
    reward: Mapping[str, Any] = field(default_factory=lambda: dict(SHIPPED_REWARD))
    """Overrides of :class:`tether_env.RewardConfig` fields (weights and scales).  The hybrid learns
    its own objective; the env's reward then only scores the validation runs (``mean_return``)."""

    # -- sensing ---------------------------------------------------------------------------------
    observation_mode: str = "state"
    """What the agent is shown: ``"state"``, the exact state, or ``"measured"``: the env's measured
    angles and reel encoder (``sensor``), turned back into the state observation by ``estimator``
    (a wrapper right on the env, below the hybrid's objective and the agent interface); the
    validation runs are measured the same way."""
    sensor: Mapping[str, Any] = field(default_factory=dict)
    """``"measured"`` only: overrides of :class:`tether_env.SensorParams` fields (e.g.
    ``angle_noise_std: 1.0e-3``); the defaults are an exact sensor with a 300-s history."""
    estimator: str = "none"
    """``"measured"`` only: the state estimator, ``"kalman"`` (the extended Kalman filter) or
    ``"difference"`` (60-s slopes); ``"none"`` in state mode."""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, coerce(f.name, getattr(self, f.name)))
        check(self.total_timesteps >= 1, f"total_timesteps must be >= 1, got {self.total_timesteps}")
        check(
            self.total_timesteps <= MAX_TIMESTEPS,
            f"total_timesteps must be at most {MAX_TIMESTEPS:,} (500 times the shipped 2M-step run, about 5 days "
            f"of training), got {self.total_timesteps:,}",
        )
        check(self.seed >= 0, f"seed must be >= 0, got {self.seed}")
        check(
            self.seed <= MAX_SEED,
            f"seed must be at most {MAX_SEED:,} (the range of numpy seeds, which training is seeded with), "
            f"got {self.seed:,}",
        )
        check(
            1 <= self.n_envs <= MAX_N_ENVS,
            f"n_envs must be in [1, {MAX_N_ENVS:,}] (PPO collects n_steps x n_envs steps between updates), "
            f"got {self.n_envs}",
        )
        check(
            self.scenario in SCENARIOS,
            f"unknown scenario {self.scenario!r}; choose one of {sorted(SCENARIOS)}",
        )
        check(
            self.base_policy in BASE_POLICIES,
            f"unknown base_policy {self.base_policy!r}; choose one of {list(BASE_POLICIES)}",
        )
        check(self.env_id in ENV_IDS, f"unknown env_id {self.env_id!r}; choose one of {list(ENV_IDS)}")
        check(
            not (self.env_id == ENV_ID_CAPTURE and self.base_policy != "none"),
            f"{ENV_ID_CAPTURE} carries its own learning signal: base_policy must be 'none', got {self.base_policy!r}",
        )
        self.sensing()
        check(
            not (self.observation_mode == "measured" and self.env_id == ENV_ID_CAPTURE),
            f"observation_mode 'measured' trains on {ENV_ID} (the hybrid or base_policy none); "
            f"{ENV_ID_CAPTURE} has no measured mode yet",
        )
        check(self.roll_cost >= 0, f"roll_cost must be >= 0, got {self.roll_cost}")
        check(
            math.isfinite(self.accel_step_limit) and self.accel_step_limit >= 0,
            f"accel_step_limit must be a finite number >= 0 (m/s^2), got {self.accel_step_limit}",
        )
        check(
            not (self.env_id == ENV_ID_CAPTURE and self.accel_step_limit > 0),
            f"accel_step_limit is an option of {ENV_ID}'s agent interface; {ENV_ID_CAPTURE} has none (tried at "
            "commit 1929380: see the experiment log)",
        )
        check(self.termination_penalty >= 0, f"termination_penalty must be >= 0, got {self.termination_penalty}")
        check(self.torch_threads >= 1, f"torch_threads must be >= 1, got {self.torch_threads}")
        check(
            self.kickstart in KICKSTART_TEACHERS,
            f"unknown kickstart {self.kickstart!r}; choose one of {list(KICKSTART_TEACHERS)}",
        )
        self._check_interface()
        check(self.kickstart_steps >= 1, f"kickstart_steps must be >= 1, got {self.kickstart_steps}")
        check(self.kickstart_epochs >= 1, f"kickstart_epochs must be >= 1, got {self.kickstart_epochs}")
        self._check_ppo()
        check(self.eval_every >= 0, f"eval_every must be >= 0 (0 disables evaluation), got {self.eval_every}")
        check(self.eval_episodes >= 1, f"eval_episodes must be >= 1, got {self.eval_episodes}")
        check(self.eval_seed >= 0, f"eval_seed must be >= 0, got {self.eval_seed}")
        check(
            self.checkpoint_every >= 0,
            f"checkpoint_every must be >= 0 (0: only final and Ctrl-C checkpoints), got {self.checkpoint_every}",
        )
        train_seeds = range(self.seed, self.seed + self.n_envs)
        eval_seeds = range(self.eval_seed, self.eval_seed + self.eval_episodes)
        check(
            train_seeds.stop <= eval_seeds.start or eval_seeds.stop <= train_seeds.start,
            f"the validation seeds [{eval_seeds.start}, {eval_seeds.stop}) overlap the training seeds "
            f"[{train_seeds.start}, {train_seeds.stop}); change eval_seed or seed",
        )
        # Build the env objects once: their own validation reports bad overrides.
        params = self.params()
        check(
            not (self.observation_mode == "measured" and not tether_model_of(params).measurable),
            "observation_mode 'measured' models the rigid tether only; with env.tether_model: elastic "
            "use observation_mode: state",
        )
        self.reward_config()
        try:
            get_scenario(self.scenario).check_fits(params)
        except ValueError as exc:
            raise ValueError(f"env: {exc}") from None

    def _check_ppo(self) -> None:
        """ValueError, naming the key, for an impossible PPO setting."""
        check(self.n_steps >= 1, f"n_steps must be >= 1, got {self.n_steps}")
        check(self.batch_size >= 2, f"batch_size must be >= 2, got {self.batch_size}")
        check(
            self.batch_size <= self.n_steps * self.n_envs,
            f"batch_size ({self.batch_size}) exceeds the rollout size n_steps * n_envs "
            f"({self.n_steps} * {self.n_envs} = {self.n_steps * self.n_envs}); "
            "lower batch_size or raise n_steps/n_envs",
        )
        check(self.n_epochs >= 1, f"n_epochs must be >= 1, got {self.n_epochs}")
        check(0 < self.gamma <= 1, f"gamma must be in (0, 1], got {self.gamma}")
        check(0 <= self.gae_lambda <= 1, f"gae_lambda must be in [0, 1], got {self.gae_lambda}")
        check(self.learning_rate > 0, f"learning_rate must be > 0, got {self.learning_rate}")
        half_life = self.learning_rate_half_life
        check(half_life >= 0, f"learning_rate_half_life must be >= 0 timesteps (0: constant), got {half_life}")
        check(self.clip_range > 0, f"clip_range must be > 0, got {self.clip_range}")
        check(self.ent_coef >= 0, f"ent_coef must be >= 0, got {self.ent_coef}")
        check(self.vf_coef >= 0, f"vf_coef must be >= 0, got {self.vf_coef}")
        check(self.max_grad_norm > 0, f"max_grad_norm must be > 0, got {self.max_grad_norm}")
        # The network's limits are model.json's (one definition): a config cannot train what cannot be loaded.
        check_net_arch("net_arch", list(self.net_arch))
        check_log_std_init("log_std_init", self.log_std_init)
        check(self.clip_reward > 0, f"clip_reward must be > 0, got {self.clip_reward}")

    # -- derived objects -----------------------------------------------------------------------

    def _check_interface(self) -> None:
        """The interface's kind and cap, and the kickstart teachers each kind can use."""
        check(self.interface_kind in INTERFACE_KINDS,
              f"unknown interface_kind {self.interface_kind!r}; choose one of {list(INTERFACE_KINDS)}")  # fmt: skip
        check(0.0 < self.cap_share <= 1.0, f"cap_share must be in (0, 1], got {self.cap_share}")
        check(
            not (self.kickstart == "pump" and self.interface_kind != "target_length"),
            "kickstart 'pump' acts on a target length: it needs interface_kind 'target_length'",
        )
        check(
            not (self.kickstart == "optimal" and self.interface_kind != "reel_command"),
            "kickstart 'optimal' labels reel commands: it needs interface_kind 'reel_command'",
        )
        check(
            (self.kickstart == "optimal") == bool(self.kickstart_reference),
            "kickstart_reference is the optimal teacher's run: set it with kickstart 'optimal', and only then",
        )

    def params(self) -> TetherParams:
        """The environment parameters: the env id's defaults with ``env`` overrides."""
        params = build_params(TetherParams, self.env, "env")
        return capture_params(params) if self.env_id == ENV_ID_CAPTURE else params

    def reward_config(self) -> RewardConfig:
        """The reward: the env id's default with ``reward`` overrides."""
        base = CAPTURE_REWARD if self.env_id == ENV_ID_CAPTURE else RewardConfig()
        return build_params(RewardConfig, self.reward, "reward", base=base)

    def handover_objective(self) -> RewardConfig:
        """The ``"yoyo_finish"`` hybrid's learning objective (``agents.learning.hybrid.HandoverObjective``):
        the env's capture-time objective with this config's ``roll_cost`` and ``termination_penalty``."""
        return RewardConfig(
            objective="capture_time", roll_cost=self.roll_cost, termination_penalty=self.termination_penalty
        )

    def sensing(self) -> Sensing:
        """What the agent is shown (ValueError, naming the key, for an impossible combination)."""
        check(
            self.observation_mode in OBSERVATION_MODES,
            f"unknown observation_mode {self.observation_mode!r}; choose one of {list(OBSERVATION_MODES)}",
        )
        if self.observation_mode == "state":
            check(not self.sensor, "sensor settings need observation_mode: measured")
            check(self.estimator == "none", f"estimator {self.estimator!r} needs observation_mode: measured")
            return Sensing()
        check(
            self.estimator in ESTIMATORS,
            f"observation_mode measured needs estimator: one of {list(ESTIMATORS)}, got {self.estimator!r}",
        )
        try:
            return Sensing(self.observation_mode, build_params(SensorParams, self.sensor, "sensor"), self.estimator)
        except ValueError as exc:
            raise ValueError(f"observation_mode: {exc}") from None

    def scenario_obj(self) -> Scenario:
        """The training scenario."""
        return get_scenario(self.scenario)

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists and dicts), as written to YAML and JSON."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple):
                value = list(value)
            elif isinstance(value, Mapping):
                value = dict(value)
            out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: TrainConfig | None = None) -> TrainConfig:
        """Build from plain data; keys left out take ``base``'s values (or the dataclass defaults).

        ``env``, ``reward`` and ``sensor`` are merged key by key over ``base``'s.
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"a config must be a mapping of keys to values, got {type(data).__name__}")
        names = [f.name for f in fields(cls)]
        data = renamed_keys(data)
        unknown = sorted(str(k) for k in data if k not in names)
        if unknown:
            raise ValueError(f"unknown config key(s) {unknown}; allowed keys: {names}")
        values = base.to_dict() if base is not None else {}
        for key, value in data.items():
            if key in TABLES and isinstance(value, Mapping) and isinstance(values.get(key), Mapping):
                values[key] = {**values[key], **value}
            elif key in TABLES and value is None:
                values[key] = {}
            else:
                values[key] = value
        return cls(**values)

    def to_yaml(self) -> str:
        """The config as YAML text (loadable by :func:`load_config`)."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def load_config(path: str | Path, base: TrainConfig | None = None) -> TrainConfig:
    """Read a YAML config file; keys it leaves out take ``base``'s values.

    ``base`` defaults to the dataclass defaults; the command line passes the
    shipped defaults (:func:`default_config`).  Raises ``ValueError`` with a
    clear message for a missing or unreadable file, unknown keys and bad values.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ValueError(f"config file not found: {path}") from None
    except OSError as exc:
        raise ValueError(f"cannot read config file {path}: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"config file {path} is not valid YAML{where}") from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ValueError(f"config file {path} must hold a mapping of keys to values, got {type(data).__name__}")
    try:
        return TrainConfig.from_dict(data, base=base)
    except ValueError as exc:
        raise ValueError(f"config file {path}: {exc}") from None


def default_config() -> TrainConfig:
    """The shipped defaults, read from ``agents/configs/ppo_default.yaml``."""
    return load_config(DEFAULT_CONFIG_PATH)


def env_params(overrides: Mapping[str, Any]) -> TetherParams:
    """:class:`~tether_env.TetherParams` with ``overrides`` (names checked, values validated)."""
    return build_params(TetherParams, overrides, "env")
