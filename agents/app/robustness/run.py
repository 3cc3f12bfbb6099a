"""Every policy under sensor noise: a sweep of the angle noise for each policy and estimator.

:func:`run_robustness` evaluates each policy on the same episodes (episode ``i`` starts where a single
env reset with ``seed + i`` starts, and its sensor is seeded from the same number) once on the exact
state and then, for each estimator, at each white angle-noise level on measured angles (the other
sensor fields as given), and writes into ``out_dir``:

* ``results.json``: the settings, one summary per run (the metrics of :mod:`agents.evaluation`) and,
  per policy and estimator, where its success first falls below 90 %;
* ``robustness.md``: the table (success, median capture time, tension violations per noise level);
* ``robustness.png``: success rate and median capture time against the angle noise (log axis; zero
  noise is drawn a decade below the smallest noise, and the exact state left of it).

Both are rewritten after every run, so an interrupted sweep leaves its finished runs.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from agents.app.benchmark.run import unique_labels
from agents.app.robustness.summary import EXACT, plot_robustness, robustness_markdown
from agents.errors import UserError
from agents.evaluation import PartialEvaluation, evaluate_policy
from agents.files import atomic_write_text, check_output_dir, dumps
from agents.learning.policies import load_policy
from agents.progress import progress_bar
from agents.runinfo import command_line, git_commit, library_versions, now_iso, package_version
from agents.sensing import STATE, Sensing
from tether_env import ESTIMATORS, SensorParams, TetherParams, get_scenario

DEFAULT_NOISES = (0.0, 1e-4, 3e-4, 1e-3, 3e-3)
"""White angle-noise levels of the sweep (rad)."""
DEFAULT_POLICIES = ("yoyo", "ppo", "zero")
BREAK_SUCCESS = 0.9
"""A policy "breaks" where its success rate falls below this."""
SUMMARY_KEYS = ("success_rate", "capture_time_orbits", "tension_violations", "terminations", "min_tension",
                "final_roll_amplitude", "final_pitch_amplitude", "final_length_error", "tether_travel_m")  # fmt: skip


class RobustnessInterrupted(KeyboardInterrupt):
    """Ctrl-C during the sweep: the finished runs were written to ``out_dir``."""

    def __init__(self, out_dir: Path, runs: int) -> None:
        super().__init__("robustness sweep interrupted")
        self.out_dir = out_dir
        self.runs = runs


@dataclass
class Sweep:
    """The settings of a sweep and its finished runs."""

    policies: dict[str, str]
    """Label -> policy spec."""
    noises: list[float]
    estimators: list[str]
    sensor: SensorParams
    """The sensor fields other than the angle noise."""
    episodes: int
    seed: int
    scenario: str
    params: TetherParams
    command: str
    runs: list[dict[str, Any]] = field(default_factory=list)
    partial: bool = False
    notes: dict[str, list[str]] = field(default_factory=dict)
    measured_only: set[str] = field(default_factory=set)
    """Policies trained on measured angles (no exact-state run)."""

    def sensings(self, label: str) -> list[Sensing]:
        """The runs of one policy: the exact state (unless it was trained on measurements), then every
        estimator at every noise level."""
        out = [] if label in self.measured_only else [STATE]
        for estimator in self.estimators:
            for noise in self.noises:
                sensor = SensorParams(**{**asdict(self.sensor), "angle_noise_std": noise})
                out.append(Sensing("measured", sensor, estimator))
        return out


def run_robustness(
    policies: Sequence[str] = DEFAULT_POLICIES,
    *,
    out_dir: str | Path,
    episodes: int = 1000,
    seed: int = 10_000,
    noises: Sequence[float] = DEFAULT_NOISES,
    estimators: Sequence[str] = ESTIMATORS,
    sensor: SensorParams | None = None,
    scenario: str = "paper",
    params: TetherParams | None = None,
    progress: bool = True,
    command: Sequence[str] | str | None = None,
) -> Sweep:
    """Run the sweep (see the module docs).  Every policy is loaded and checked before any episode;
    Ctrl-C writes the finished runs and raises :class:`RobustnessInterrupted`."""
    sweep = _prepare(policies, out_dir, episodes, seed, noises, estimators, sensor, scenario, params, command)
    out = Path(out_dir)
    loaded = {label: _load(spec, sweep) for label, spec in sweep.policies.items()}
    for label in sweep.policies:
        for sensing in sweep.sensings(label):
            policy = loaded[label][sensing.measured]
            t0 = time.perf_counter()
            bar, update = progress_bar(progress, total=episodes * sweep.params.max_episode_steps,
                                       desc=f"{label} {sensing.label()}")  # fmt: skip
            try:
                result = evaluate_policy(
                    policy, n_episodes=episodes, seed=seed, scenario=scenario, params=sweep.params,
                    policy_name=label, progress=update, sensing=sensing,
                )  # fmt: skip
            except PartialEvaluation:
                sweep.partial = True
                write_outputs(sweep, out)
                raise RobustnessInterrupted(out, len(sweep.runs)) from None
            finally:
                if bar is not None:
                    bar.close()
            sweep.runs.append(_run_record(label, sensing, result.summary(), time.perf_counter() - t0))
            write_outputs(sweep, out, plot=False)
    write_outputs(sweep, out)
    return sweep


def _prepare(policies: Sequence[str], out_dir: str | Path, episodes: int, seed: int, noises: Sequence[float],
             estimators: Sequence[str], sensor: SensorParams | None, scenario: str, params: TetherParams | None,
             command: Sequence[str] | str | None) -> Sweep:  # fmt: skip
    """The checked settings (ValueError for impossible ones, before any work)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if not policies:
        raise ValueError("no policies to sweep")
    if not noises or any(not (n >= 0 and n < float("inf")) for n in noises):
        raise ValueError(f"noise levels must be finite numbers >= 0, got {list(noises)}")
    bad = [e for e in estimators if e not in ESTIMATORS]
    if not estimators or bad:
        raise ValueError(f"estimators must be some of {ESTIMATORS}, got {list(estimators)}")
    params = params or TetherParams()
    get_scenario(scenario).check_fits(params)
    check_output_dir(Path(out_dir))
    specs = [str(p) for p in policies]
    return Sweep(
        policies=dict(zip(unique_labels(specs), specs, strict=True)),
        noises=sorted(set(float(n) for n in noises)),
        estimators=list(dict.fromkeys(estimators)),
        sensor=sensor or SensorParams(),
        episodes=episodes,
        seed=seed,
        scenario=scenario,
        params=params,
        command=command if isinstance(command, str) else command_line(command),
    )


def _load(spec: str, sweep: Sweep) -> dict[bool, Any]:
    """The policy for the exact-state runs (False) and for the measured runs (True)."""
    measured = Sensing("measured", sweep.sensor, sweep.estimators[0])
    label = next(k for k, v in sweep.policies.items() if v == spec)
    policy = load_policy(spec, sweep.params, measured)
    sweep.notes[label] = list(getattr(policy, "notes", []))
    try:
        exact = load_policy(spec, sweep.params, STATE)
    except UserError:  # trained on measured angles: no exact-state run
        sweep.measured_only.add(label)
        exact = None
    return {True: policy, False: exact}


def _run_record(label: str, sensing: Sensing, summary: dict[str, Any], wall: float) -> dict[str, Any]:
    assert sensing.sensor is not None or not sensing.measured
    return {
        "policy": label,
        "estimator": sensing.estimator if sensing.measured else EXACT,
        "angle_noise_std": sensing.sensor.angle_noise_std if sensing.sensor is not None else None,
        **{key: summary[key] for key in SUMMARY_KEYS},
        "wall_time_s": round(wall, 3),
    }


def break_points(runs: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, float | None]]]:
    """Per policy and estimator: ``below_90``, the lowest noise whose success is below 90 % (None: none
    in the sweep), and ``last_at_or_above_90``, the highest noise under it with success at or above 90 %."""
    levels: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for r in runs:
        if r["estimator"] != EXACT:
            levels.setdefault((r["policy"], r["estimator"]), []).append((r["angle_noise_std"], r["success_rate"]))
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for (policy, estimator), points in levels.items():
        below = min((n for n, s in points if s < BREAK_SUCCESS), default=None)
        held = [n for n, s in points if s >= BREAK_SUCCESS and (below is None or n < below)]
        out.setdefault(policy, {})[estimator] = {"below_90": below, "last_at_or_above_90": max(held, default=None)}
    return out


def write_outputs(sweep: Sweep, out: Path, plot: bool = True) -> list[Path]:
    """Write results.json, robustness.md and (``plot``) robustness.png; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    commit = git_commit()
    header = {
        "episodes": sweep.episodes, "seed": sweep.seed, "scenario": sweep.scenario,
        "policies": sweep.policies, "angle_noise_std": sweep.noises, "estimators": sweep.estimators,
        "sensor": asdict(sweep.sensor), "env_params": asdict(sweep.params), "partial": sweep.partial,
        "command": sweep.command, "package_version": package_version(), "git_commit": commit["commit"],
        "git_dirty": commit["dirty"], "libraries": library_versions(), "created_at": now_iso(),
    }  # fmt: skip
    breaks = break_points(sweep.runs)
    data = {"robustness": header, "runs": sweep.runs, "break_points": breaks, "notes": sweep.notes}
    written = [out / "results.json", out / "robustness.md"]
    atomic_write_text(written[0], dumps(data))
    atomic_write_text(written[1], robustness_markdown(sweep.runs, sweep.noises, header, breaks))
    if plot and sweep.runs:
        written.append(plot_robustness(sweep.runs, out / "robustness.png"))
    return written
