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

from agents.learning.algorithms import canonical_algo
from agents.learning.config_checks import KICKSTART_TEACHERS as KICKSTART_TEACHERS
from agents.learning.config_checks import MAX_N_ENVS as MAX_N_ENVS
from agents.learning.config_checks import MAX_SEED as MAX_SEED
from agents.learning.config_checks import MAX_TIMESTEPS as MAX_TIMESTEPS
from agents.learning.config_checks import check_algorithm, check_interface, check_run_settings
from agents.learning.config_values import TABLES, build_params, check, coerce, renamed_keys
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
from tether_env.task.models import tether_model_of

ENV_IDS = (ENV_ID, ENV_ID_CAPTURE)
"""``TrainConfig.env_id`` values."""

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parents[1] / "configs" / "ppo_default.yaml"
"""The shipped configuration (the one that trains the shipped model), every key listed; a test pins it
equal to ``TrainConfig()``."""

SHIPPED_CONFIGS = {
    "PPO": "ppo_default.yaml",
    "SAC": "sac.yaml",
    "TQC": "tqc.yaml",
    "CrossQ": "crossq.yaml",
    "RecurrentPPO": "recurrent_ppo.yaml",
}
"""Each algorithm's shipped config, in ``agents/configs/``: the defaults of a run of that algorithm (a file
other than PPO's is laid over PPO's, :func:`default_config`)."""

BASE_POLICIES = ("none", "yoyo_finish")
"""``TrainConfig.base_policy`` values."""

#: RewardConfig overrides of the shipped run (they score its validation runs).
SHIPPED_REWARD = {"roll_weight": 0.35, "pitch_weight": 0.15, "length_weight": 0.1, "uncaptured_weight": 0.4}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run; the defaults are the shipped (PPO) run.

    Frozen: change a field with :meth:`replace` (which validates again).
    """

    # -- run ---------------------------------------------------------------------------------
    total_timesteps: int = 2_000_000
    """Environment steps (summed over the parallel sub-envs) to train for.  SB3 trains whole
    rollouts, so a run stops at the first multiple of ``n_steps * n_envs`` at or above this."""
    seed: int = 0
    """Seed of the algorithm (torch, numpy) and of the training envs: sub-env ``i`` draws its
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
    target_range: float = 200.0
    """``AgentInterface.target_range`` (m): the target-length kind's output +-1 asks for L_nom +- this."""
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
    policy's returns; ``"none"``: PPO from scratch.  PPO and RecurrentPPO only: the off-policy algorithms
    need ``"none"``."""
    kickstart_reference: str = ""
    """``kickstart: optimal`` only: the output directory of ``tether-rl optimal --reference flyable`` on
    training states (seeds apart from the benchmark's and the validation's)."""
    kickstart_steps: int = 4096
    """Control steps per sub-env of each of the two kickstart rollouts (teacher, then student)."""
    kickstart_epochs: int = 20
    """Passes of the kickstart fits over their samples."""

    # -- algorithm -------------------------------------------------------------------------------
    algo: str = "PPO"
    """The learning algorithm (``agents.learning.algorithms``): ``"PPO"`` or ``"SAC"`` (Stable-Baselines3),
    ``"TQC"``, ``"CrossQ"`` or ``"RecurrentPPO"`` (sb3-contrib); any case.  A key that only some algorithms
    use (``ALGO_KEYS``; its docstring says which) must keep its default under the others."""

    # -- PPO and RecurrentPPO (the keys that name no algorithm are every algorithm's) ---------------
    n_steps: int = 512
    """PPO, RecurrentPPO: steps per sub-env per rollout (rollout size is ``n_steps * n_envs``)."""
    batch_size: int = 2048
    """Minibatch size: of the PPO update (at most the rollout size), or of each off-policy gradient step
    (transitions sampled from the replay buffer)."""
    n_epochs: int = 5
    """PPO, RecurrentPPO: passes over each rollout in the update."""
    gamma: float = 0.999
    """Discount factor per control step."""
    gae_lambda: float = 0.98
    """PPO, RecurrentPPO: GAE lambda (bias/variance trade-off of the advantage)."""
    learning_rate: float = 3e-4
    """Adam learning rate of every network (constant, or at the start with ``learning_rate_half_life``)."""
    learning_rate_half_life: int = 0
    """Timesteps over which the learning rate halves (exponential decay; 0: constant), counted from the run's
    start, so a longer run only adds updates that shrink: see :func:`agents.learning.training.envs.learning_rate_at`."""
    clip_range: float = 0.2
    """PPO, RecurrentPPO: clipping range of the probability ratio."""
    ent_coef: float | str = 0.0
    """Entropy coefficient: PPO's entropy bonus, a number >= 0; the off-policy algorithms' temperature, a
    number > 0 (fixed), ``"auto"`` (learned toward ``target_entropy``, from 1) or ``"auto_0.1"`` (learned,
    from 0.1)."""
    vf_coef: float = 0.5
    """PPO, RecurrentPPO: value-loss coefficient."""
    max_grad_norm: float = 0.5
    """PPO, RecurrentPPO: gradient-norm clipping."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the policy and value MLPs (separate networks): PPO's; RecurrentPPO's after its
    LSTMs; the off-policy actor's and each of its Q-networks'."""
    log_std_init: float = -2.0
    """PPO, RecurrentPPO: initial log standard deviation of the Gaussian policy (-2: exploration moves the
    target length by about 27 m).  (The off-policy actors output their log std.)"""

    # -- RecurrentPPO ------------------------------------------------------------------------------
    lstm_hidden_size: int = 256
    """RecurrentPPO: units of the policy's LSTM (and of the value's own LSTM)."""
    n_lstm_layers: int = 1
    """RecurrentPPO: stacked LSTM layers."""

    # -- off-policy: SAC, TQC, CrossQ --------------------------------------------------------------
    buffer_size: int = 1_000_000
    """SAC, TQC, CrossQ: replay buffer size, in transitions (it holds the latest ones)."""
    learning_starts: int = 100
    """SAC, TQC, CrossQ: timesteps of uniformly random actions that fill the buffer before the first update."""
    train_freq: int = 1
    """SAC, TQC, CrossQ: steps of the sub-envs between updates (``train_freq * n_envs`` transitions)."""
    gradient_steps: int = 1
    """SAC, TQC, CrossQ: gradient steps per update (-1: one per transition collected)."""
    tau: float = 0.005
    """SAC, TQC: Polyak coefficient of the target Q-networks' soft update (CrossQ has none)."""
    target_entropy: float | str = "auto"
    """SAC, TQC, CrossQ: the entropy a learned ``ent_coef`` aims at (``"auto"``: minus the action size, -1)."""
    top_quantiles_to_drop_per_net: int = 2
    """TQC: the highest of each critic's 25 quantiles dropped from the target (its overestimation control)."""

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
        object.__setattr__(self, "algo", canonical_algo(self.algo))
        check_run_settings(self)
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
        check_algorithm(self)
        check_interface(self)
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

    # -- derived objects -----------------------------------------------------------------------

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
    shipped defaults (:func:`run_config`).  Raises ``ValueError`` with a
    clear message for a missing or unreadable file, unknown keys and bad values.
    """
    path = Path(path)
    data = _read_config_file(path)
    try:
        return TrainConfig.from_dict(data, base=base)
    except ValueError as exc:
        raise ValueError(f"config file {path}: {exc}") from None


def _read_config_file(path: Path) -> Mapping[str, Any]:
    """The mapping a YAML config file holds (ValueError, one line, if it holds none)."""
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
    return data


def default_config(algo: str = "PPO") -> TrainConfig:
    """The shipped config of ``algo``: ``agents/configs/ppo_default.yaml`` for PPO (the dataclass defaults),
    another algorithm's file of :data:`SHIPPED_CONFIGS` laid over it."""
    algo = canonical_algo(algo)
    base = load_config(DEFAULT_CONFIG_PATH)
    if algo == "PPO":
        return base
    return load_config(DEFAULT_CONFIG_PATH.parent / SHIPPED_CONFIGS[algo], base=base)


def run_config(path: str | Path | None = None, algo: str | None = None) -> TrainConfig:
    """The config a run trains with: the file ``path`` (if any) laid over the shipped config of its algorithm.

    The algorithm is ``algo`` when given (it replaces the file's ``algo`` key, as a command-line flag does),
    else the file's ``algo``, else PPO; its shipped config (:func:`default_config`) fills the keys the file
    leaves out, so that ``algo: SAC`` alone trains the shipped SAC run.
    """
    data: Mapping[str, Any] = {} if path is None else _read_config_file(Path(path))
    where = f"config file {path}: " if path is not None else ""
    stated = data.get("algo")
    chosen = algo if algo is not None else stated if isinstance(stated, str) else "PPO"
    try:
        chosen = canonical_algo(chosen)
        base = default_config(chosen)
        return TrainConfig.from_dict({**data, **({"algo": chosen} if algo is not None else {})}, base=base)
    except ValueError as exc:
        raise ValueError(f"{where}{exc}") from None


def env_params(overrides: Mapping[str, Any]) -> TetherParams:
    """:class:`~tether_env.TetherParams` with ``overrides`` (names checked, values validated)."""
    return build_params(TetherParams, overrides, "env")
