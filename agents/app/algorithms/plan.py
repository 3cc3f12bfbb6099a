"""What a benchmark of algorithms from scratch trains: one config per algorithm, the shared budget, the runs.

Each algorithm trains its from-scratch config (:data:`SCRATCH_CONFIGS`, or a user's file laid over it) for the
same number of env steps, once per seed, in ``OUT/<algo>/seed_<s>/`` (the layout of ``train --seeds``).  A
config with a teacher (a kickstart) or a law (``base_policy`` other than ``none``) is refused: the point is
what each algorithm learns from the env alone.  ``OUT/plan.json`` keeps each algorithm's config, so that a
rerun of the same command continues the same benchmark (finished runs are skipped, interrupted ones resume)
and a rerun with another budget or config is refused instead of mixing the two.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from agents.errors import UserError
from agents.files import atomic_write_json
from agents.learning.algorithms import canonical_algo, is_off_policy
from agents.learning.config import DEFAULT_CONFIG_PATH, MAX_TIMESTEPS, TrainConfig, load_config
from agents.learning.sweep import Trial, plan_seed, run_trials

CONFIGS_DIR = DEFAULT_CONFIG_PATH.parent
SCRATCH_CONFIGS = {
    "PPO": "ppo_scratch.yaml",
    "SAC": "sac.yaml",
    "TQC": "tqc.yaml",
    "CrossQ": "crossq.yaml",
    "RecurrentPPO": "recurrent_ppo.yaml",
}
"""Each algorithm's from-scratch config in ``agents/configs/``, laid over ``ppo_default.yaml`` (PPO's own shipped
config kickstarts from the pump law and hands over to the yo-yo law, so PPO has a file of its own here)."""
PLAN_FILE = "plan.json"
DEFAULT_TIMESTEPS = 500_000
DEFAULT_SEEDS = 5
EVAL_POINTS = 10
"""Validation evaluations per run by default (every ``budget / EVAL_POINTS`` env steps): the learning curves'
points, and the candidates for each run's validation-best model."""


@dataclass(frozen=True)
class Budget:
    """The env steps every run trains: ``asked`` rounded up to whole rollouts of every algorithm."""

    asked: int
    timesteps: int
    rollout: int
    """The least common multiple of the algorithms' rollouts (``n_steps x n_envs``, ``train_freq x n_envs``)."""

    def to_dict(self) -> dict[str, int]:
        return {"timesteps_asked": self.asked, "timesteps": self.timesteps, "common_rollout": self.rollout}

    def describe(self) -> str:
        rounded = "" if self.timesteps == self.asked else (
            f" (asked {self.asked:,}; rounded up to whole rollouts of every algorithm, {self.rollout:,})")  # fmt: skip
        return f"{self.timesteps:,} env steps per run{rounded}"


def scratch_config(algo: str, path: Path | None = None) -> TrainConfig:
    """``algo``'s from-scratch config, or the file ``path`` laid over it (ValueError, one line, if bad)."""
    base = load_config(DEFAULT_CONFIG_PATH)
    base = load_config(CONFIGS_DIR / SCRATCH_CONFIGS[algo], base=base)
    return base if path is None else load_config(path, base=base)


def _rollout(config: TrainConfig) -> int:
    return (config.train_freq if is_off_policy(config.algo) else config.n_steps) * config.n_envs


def check_from_scratch(config: TrainConfig, where: str) -> None:
    """UserError (one line) for a config with a teacher or a law."""
    if config.kickstart != "none" or config.kickstart_reference:
        raise UserError(f"{where}: kickstart {config.kickstart!r} is a teacher; the benchmark learns from scratch "
                        "(kickstart: none)")  # fmt: skip
    if config.base_policy != "none":
        raise UserError(f"{where}: base_policy {config.base_policy!r} flies a law; the benchmark learns from "
                        "scratch (base_policy: none)")  # fmt: skip


def algorithm_configs(algos: Sequence[str], config_files: Sequence[Path]) -> dict[str, TrainConfig]:
    """The config of each algorithm: its from-scratch one, or the ``--config`` file of that algorithm laid over it.

    A file's algorithm is its ``algo`` key (PPO if none).  UserError for an unknown algorithm, a file of an
    algorithm not benchmarked, two files of one algorithm, a teacher or a law, or algorithms that would be
    judged on different tethers or sensing (they share the benchmark's episodes)."""
    try:
        chosen = list(dict.fromkeys(canonical_algo(a) for a in algos))
    except ValueError as exc:
        raise UserError(f"--algos: {exc}") from None
    files: dict[str, Path] = {}
    for path in config_files:
        algo = _algo_of_file(Path(path))
        if algo not in chosen:
            raise UserError(f"--config {path} is a {algo} config, and {algo} is not in --algos {','.join(chosen)}")
        if algo in files:
            raise UserError(f"--config: two {algo} configs ({files[algo]} and {path}); give one per algorithm")
        files[algo] = Path(path)
    configs = {}
    for algo in chosen:
        where = f"--config {files[algo]}" if algo in files else f"the {algo} config {SCRATCH_CONFIGS[algo]}"
        try:
            configs[algo] = scratch_config(algo, files.get(algo))
        except ValueError as exc:
            raise UserError(str(exc)) from None
        check_from_scratch(configs[algo], where)
    first = configs[chosen[0]]
    for algo, config in configs.items():
        if config.params() != first.params() or config.sensing() != first.sensing():
            raise UserError(f"{chosen[0]} and {algo} train on different tethers or sensing (env, env_id, "
                            "observation_mode, sensor); the algorithms share the benchmark's episodes")  # fmt: skip
    return configs


def _algo_of_file(path: Path) -> str:
    """The ``algo`` key of a config file (PPO if none); a file that does not read fails as ``load_config`` says."""
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        data = None
    if not isinstance(data, Mapping):
        try:
            load_config(path)  # its own one-line message: missing, unreadable, not YAML, not a mapping
        except ValueError as exc:
            raise UserError(str(exc)) from None
        data = {}
    try:
        return canonical_algo(str(data.get("algo", "PPO")))
    except ValueError as exc:
        raise UserError(f"config file {path}: {exc}") from None


def budget_of(configs: Mapping[str, TrainConfig], asked: int) -> Budget:
    """The shared budget (UserError if ``asked`` is less than one rollout of some algorithm)."""
    for algo, config in configs.items():
        if asked < _rollout(config):
            words = "train_freq x n_envs" if is_off_policy(algo) else "n_steps x n_envs"
            raise UserError(f"--timesteps {asked:,} is less than one rollout of {algo} ({words} = "
                            f"{_rollout(config):,}); every algorithm trains whole rollouts")  # fmt: skip
    rollout = math.lcm(*(_rollout(c) for c in configs.values()))
    timesteps = math.ceil(asked / rollout) * rollout
    if timesteps > MAX_TIMESTEPS:
        raise UserError(f"--timesteps {asked:,} rounds up to {timesteps:,} (whole rollouts of every algorithm, "
                        f"{rollout:,}), above {MAX_TIMESTEPS:,}")  # fmt: skip
    return Budget(asked, timesteps, rollout)


def run_configs(configs: Mapping[str, TrainConfig], budget: Budget, eval_every: int | None) -> dict[str, TrainConfig]:
    """Each algorithm's config with the shared budget and validation interval (UserError if impossible)."""
    every = eval_every if eval_every is not None else max(1, budget.timesteps // EVAL_POINTS)
    if every > budget.timesteps:
        raise UserError(f"--eval-every {every:,} is above the budget, {budget.timesteps:,} env steps")
    try:
        return {a: c.replace(total_timesteps=budget.timesteps, eval_every=every) for a, c in configs.items()}
    except ValueError as exc:
        raise UserError(str(exc)) from None


def check_plan(out_dir: Path, configs: Mapping[str, TrainConfig]) -> None:
    """UserError if ``OUT/plan.json`` holds another config for one of these algorithms (a rerun must continue
    the same benchmark)."""
    path = Path(out_dir) / PLAN_FILE
    if not path.is_file():
        return
    try:
        stored = json.loads(path.read_text())["configs"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError):
        raise UserError(f"{path} does not read as a benchmark plan; choose another --out") from None
    for algo, config in configs.items():
        if algo in stored and stored[algo] != config.to_dict():
            diff = sorted(k for k, v in config.to_dict().items() if stored[algo].get(k) != v)
            raise UserError(f"{out_dir} holds a benchmark whose {algo} config differs in {diff}; rerun it with the "
                            "same options to continue it, or choose another --out")  # fmt: skip


def write_plan(out_dir: Path, configs: Mapping[str, TrainConfig]) -> None:
    """Record each algorithm's config in ``OUT/plan.json`` (with those of earlier runs of other algorithms)."""
    path = Path(out_dir) / PLAN_FILE
    stored = json.loads(path.read_text())["configs"] if path.is_file() else {}
    stored.update({algo: config.to_dict() for algo, config in configs.items()})
    atomic_write_json(path, {"configs": stored})


def algo_dir(out_dir: Path, algo: str) -> Path:
    """The folder of one algorithm's seeds (its ``seed_<s>/`` run directories)."""
    return Path(out_dir) / algo


def plan_lines(out_dir: Path, configs: Mapping[str, TrainConfig], seeds: Sequence[int]) -> list[str]:
    """One line per algorithm: what each of its seeds will do (done, resume, start)."""
    return [f"{algo}: " + ", ".join(f"seed {s} {plan_seed(algo_dir(out_dir, algo), s).action}" for s in seeds)
            for algo in configs]  # fmt: skip


def train_all(out_dir: Path, configs: Mapping[str, TrainConfig], seeds: Sequence[int], *, address: str | None,
              workers: int | None, command: str) -> None:  # fmt: skip
    """Train every (algorithm, seed) run that has not completed: on Ray (``address``: a cluster), ``workers`` at
    a time (default: one per CPU); ``workers`` 1 without ``address``: one after another in this process."""
    out_dir = Path(out_dir).resolve()
    trials = [Trial(config, algo_dir(out_dir, algo), s) for algo, config in configs.items() for s in seeds]
    in_process = workers == 1 and address is None
    run_trials(trials, out_dir / "ray", address=address, max_concurrent=workers, command=command,
               in_process=in_process)  # fmt: skip


__all__ = ["Budget", "algorithm_configs", "budget_of", "check_plan", "run_configs", "train_all", "write_plan"]
