"""Statistics over the seeds of a sweep: each seed on the benchmark, the aggregate with rliable, learning curves.

For a sweep directory (:mod:`agents.learning.sweep`), :func:`report_seeds` writes ``seeds.json``, ``seeds.md`` and
``learning_curves.png``:

* per seed: its validation-best model on the benchmark's episodes (the same initial states as
  ``tether-rl benchmark``), whether it meets the goal there (success at least the yo-yo law's, median
  capture time at most 0.7x the law's, no tension violation), and ``time_to_goal_s``: the wall time from
  the start of its training until its validation set first met the same goal (None if never);
* the aggregate with rliable (stratified bootstrap, 95 % CIs): the interquartile mean (IQM) of the
  capture time over seeds x episodes (an episode not captured scores the 12-orbit horizon), the IQM over
  seeds of the success rate and of the median-capture ratio to the yo-yo law, and the probability that a
  seed captures an episode sooner than the yo-yo law (rliable's probability of improvement);
* learning curves: validation success and median capture time against training time, the mean over seeds
  with a 95 % bootstrap band.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation import EvaluationResult, evaluate_policy
from agents.files import atomic_write_text, dumps
from agents.learning.policies import load_policy
from agents.learning.sweep import seed_dir
from agents.plots import pyplot, save_figure
from agents.sensing import STATE, Sensing
from tether_env import TetherParams

GOAL_RATIO = 0.7
BOOTSTRAP_REPS = 5000


def meets_goal(
    success: float, median: float | None, violations: int, ref_success: float, ref_median: float | None
) -> bool:
    """The goal: success at least the reference's, median capture at most 0.7x its, no tension violation."""
    if median is None or ref_median is None:
        return False
    return bool(success >= ref_success and median <= GOAL_RATIO * ref_median and violations == 0)


def time_to_goal(run_dir: Path, ref: dict[str, Any]) -> tuple[float | None, int | None]:
    """(wall time s, timesteps) of the first validation row of a run that meets the goal against ``ref``
    (the yo-yo law's validation summary); (None, None) if none does."""
    path = run_dir / "evaluations.jsonl"
    if not path.is_file():
        return None, None
    ref_median = ref["capture_time_orbits"]["median"]
    for line in path.read_text().splitlines():
        row = json.loads(line)
        if meets_goal(
            row["success_rate"],
            row["capture_time_median_orbits"],
            row["tension_violations"],
            ref["success_rate"],
            ref_median,
        ):
            return float(row["wall_time_s"]), int(row["timesteps"])
    return None, None


def _capture_matrix(results: Sequence[EvaluationResult], horizon_orbits: float) -> np.ndarray:
    return np.array([[e.capture_time_orbits if e.success else horizon_orbits for e in r.episodes] for r in results])


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """rliable's ``metrics.probability_of_improvement`` (P(X > Y) + P(X = Y) / 2 per task, averaged over tasks).

    Computed by broadcasting over the runs x runs x tasks comparisons instead of one SciPy Mann-Whitney test per
    task: with the 1,000 benchmark episodes as tasks, rliable's loop takes about a second per bootstrap sample.
    ``x`` and ``y`` are (runs, tasks) scores, higher is better.
    """
    diff = x[:, None, :] - y[None, :, :]
    return float(np.mean((diff > 0) + 0.5 * (diff == 0)))


def aggregate(
    results: Sequence[EvaluationResult], reference: EvaluationResult, horizon_orbits: float, seed: int = 0
) -> dict[str, Any]:
    """rliable's aggregates of the seeds' benchmark results against the reference (see the module docs)."""
    from rliable import library, metrics

    rng = np.random.RandomState(seed)
    captures = _capture_matrix(results, horizon_orbits)
    ref_captures = _capture_matrix([reference], horizon_orbits)
    ref_median = reference.summary()["capture_time_orbits"]["median"]
    per_seed = np.array([[r.summary()["success_rate"]] for r in results])
    medians = [r.summary()["capture_time_orbits"]["median"] for r in results]
    # No ratio to a reference that captured nothing (median None).
    ref_scale = math.nan if ref_median is None else ref_median
    ratios = np.array([[(m if m is not None else math.inf) / ref_scale] for m in medians])

    def iqm(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x)])

    def estimate(scores: Any, func: Callable[..., np.ndarray]) -> dict[str, Any]:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning)  # arch: random_state -> generator
            point, interval = library.get_interval_estimates({"x": scores}, func, reps=BOOTSTRAP_REPS, random_state=rng)
        return {"point": float(point["x"][0]), "ci95": [float(interval["x"][0][0]), float(interval["x"][1][0])]}

    improvement = estimate([-captures, -ref_captures], lambda x, y: np.array([probability_of_improvement(x, y)]))
    return {
        "capture_time_iqm_orbits": estimate(captures, iqm),
        "success_rate_iqm": estimate(per_seed, iqm),
        "median_capture_ratio_iqm": estimate(ratios, iqm) if np.all(np.isfinite(ratios)) else None,
        "probability_of_improvement_over_yoyo": improvement,
        "n_seeds": len(results),
        "n_episodes": int(captures.shape[1]),
        "failure_score_orbits": horizon_orbits,
    }


def report_seeds(
    out_dir: Path,
    seeds: Sequence[int],
    *,
    episodes: int = 1000,
    benchmark_seed: int = 10_000,
    params: TetherParams | None = None,
    sensing: Sensing = STATE,
    say: Callable[[str], None] = lambda _: None,
) -> dict[str, Any]:
    """Benchmark each seed's validation-best model, aggregate, plot; write seeds.json and seeds.md.

    ``params`` and ``sensing``: the tether and what the policies are shown, for the yo-yo law and every seed
    alike (the run's own: ``TrainConfig.params()`` and ``.sensing()``); judged to the horizon with no early end
    at a held capture, as the benchmark and the training's validation judge."""
    params = replace(params or TetherParams(), capture_hold_orbits=0.0)
    out_dir = Path(out_dir)
    runs = [seed_dir(out_dir, s) for s in seeds]
    config = json.loads((runs[0] / "run.json").read_text())["config"]
    val_seed, val_episodes = int(config["eval_seed"]), int(config["eval_episodes"])

    def run(spec: str | Path, n: int, seed: int, name: str, scenario: str = "paper") -> EvaluationResult:
        policy = load_policy(spec, params, sensing)
        return evaluate_policy(
            policy, n_episodes=n, seed=seed, scenario=scenario, params=params, policy_name=name, sensing=sensing
        )

    say("yo-yo law on the validation set and the benchmark")
    yoyo_val = run("yoyo", val_episodes, val_seed, "yoyo", str(config["scenario"])).summary()
    yoyo = run("yoyo", episodes, benchmark_seed, "yoyo")
    ref = yoyo.summary()
    entries, results = [], []
    for s, run_dir in zip(seeds, runs, strict=True):
        say(f"seed {s}: benchmark of {run_dir / 'best_model'}")
        result = run(run_dir / "best_model", episodes, benchmark_seed, f"seed_{s}")
        results.append(result)
        entries.append(_seed_entry(s, run_dir, result.summary(), ref, yoyo_val))
    walls = [e["time_to_goal_s"] for e in entries]
    data = {
        "goal": f"success >= the yo-yo law's, median capture <= {GOAL_RATIO}x the law's, 0 tension violations",
        "benchmark": {
            "episodes": episodes,
            "seed": benchmark_seed,
            "env_params": asdict(params),
            "sensing": sensing.describe(),
        },
        "validation": {"episodes": val_episodes, "seed": val_seed, "yoyo": yoyo_val},
        "yoyo": {
            "success_rate": ref["success_rate"],
            "capture_time_orbits": ref["capture_time_orbits"],
            "tension_violations": ref["tension_violations"],
        },
        "seeds": entries,
        "all_meet_goal": all(e["meets_goal"] for e in entries),
        "time_to_goal_median_s": None if None in walls else float(np.median(walls)),
        "aggregate": aggregate(results, yoyo, params.horizon_orbits),
        "config": config,
    }
    atomic_write_text(out_dir / "seeds.json", dumps(data, indent=2))
    atomic_write_text(out_dir / "seeds.md", seeds_markdown(data))
    plot_learning_curves(runs, out_dir / "learning_curves.png", yoyo_val)
    return data


def _seed_entry(
    seed: int, run_dir: Path, summary: dict[str, Any], ref: dict[str, Any], yoyo_val: dict[str, Any]
) -> dict[str, Any]:
    """One seed's row of seeds.json: its benchmark summary against the yo-yo law's ``ref``, its training."""
    median = summary["capture_time_orbits"]["median"]
    ref_median = ref["capture_time_orbits"]["median"]
    wall, steps = time_to_goal(run_dir, yoyo_val)
    record = json.loads((run_dir / "run.json").read_text())
    return {
        "seed": seed,
        "run_dir": str(run_dir),
        "meets_goal": meets_goal(
            summary["success_rate"], median, summary["tension_violations"], ref["success_rate"], ref_median
        ),
        "time_to_goal_s": wall,
        "timesteps_to_goal": steps,
        "wall_time_s": record["wall_time_s"],
        "timesteps": record["timesteps_done"],
        "benchmark": {
            "success_rate": summary["success_rate"],
            "capture_time_orbits": summary["capture_time_orbits"],
            "median_ratio_to_yoyo": None if median is None or ref_median is None else median / ref_median,
            "tension_violations": summary["tension_violations"],
            "min_tension": summary["min_tension"],
        },
    }


def seeds_markdown(data: dict[str, Any]) -> str:
    """The per-seed table and the aggregate, in Markdown."""
    lines = [
        "| seed | meets goal | success | median capture (orbits) | vs yo-yo | tension violations | "
        "time to goal (s) | timesteps to goal |",
        "|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for e in data["seeds"]:
        b = e["benchmark"]
        cells = [
            str(e["seed"]),
            "yes" if e["meets_goal"] else "no",
            f"{100 * b['success_rate']:.1f}%",
            _cell(b["capture_time_orbits"]["median"], "{:.2f}"),
            _cell(b["median_ratio_to_yoyo"], "{:.2f}x"),
            str(b["tension_violations"]),
            _cell(e["time_to_goal_s"], "{:.0f}"),
            _cell(e["timesteps_to_goal"], "{:,}"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    agg = data["aggregate"]
    lines.append("")
    labels = {
        "capture_time_iqm_orbits": "capture time IQM (orbits)",
        "success_rate_iqm": "success IQM",
        "median_capture_ratio_iqm": "median-capture ratio to the yo-yo, IQM over seeds",
        "probability_of_improvement_over_yoyo": "P(a seed captures sooner than the yo-yo)",
    }
    for key, label in labels.items():
        value = agg.get(key)
        if value is not None:
            lines.append(f"- {label}: {value['point']:.3f} (95 % CI {value['ci95'][0]:.3f}-{value['ci95'][1]:.3f})")
    lines.append(
        f"- median time to goal: {data['time_to_goal_median_s']} s; every seed meets the goal: {data['all_meet_goal']}"
    )
    return "\n".join(lines) + "\n"


def _cell(value: Any, fmt: str) -> str:
    return "-" if value is None else fmt.format(value)


def plot_learning_curves(runs: Sequence[Path], path: Path, yoyo_val: dict[str, Any]) -> Path | None:
    """Validation success and median capture time against wall time, mean over seeds with a 95 % band."""
    rows = [
        [json.loads(x) for x in (r / "evaluations.jsonl").read_text().splitlines()]
        for r in runs
        if (r / "evaluations.jsonl").is_file()
    ]
    if not rows:
        return None
    n = min(len(r) for r in rows)
    wall = np.array([[row["wall_time_s"] for row in r[:n]] for r in rows]) / 60.0
    success = np.array([[row["success_rate"] for row in r[:n]] for r in rows])
    median = np.array([[row["capture_time_median_orbits"] or np.nan for row in r[:n]] for r in rows])
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    t = wall.mean(axis=0)
    for ax, values, label in ((ax1, success, "validation success"), (ax2, median, "median capture (orbits)")):
        mean, low, high = bootstrap_band(values)
        ax.plot(t, mean, color="C0", label=f"mean of {len(rows)} seeds")
        ax.fill_between(t, low, high, color="C0", alpha=0.25, label="95 % bootstrap band")
        for seed_values in values:
            ax.plot(t, seed_values, color="C0", lw=0.5, alpha=0.4)
        ax.set_xlabel("training wall time (min)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ref = yoyo_val["capture_time_orbits"]["median"]
    if ref is not None:  # None: the law captured nothing on the validation set
        goal_label = f"goal: {GOAL_RATIO} x yo-yo ({GOAL_RATIO * ref:.2f})"
        ax2.axhline(GOAL_RATIO * ref, color="r", lw=0.8, ls="--", label=goal_label)
        ax2.axhline(ref, color="k", lw=0.8, ls=":", label=f"yo-yo law ({ref:.2f})")
    ax1.legend(loc="lower right", fontsize=8)
    ax2.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path)


def bootstrap_band(values: np.ndarray, reps: int = 2000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (rows) and a 95 % percentile bootstrap band, per column (NaN ignored)."""
    rng = np.random.default_rng(0)
    picks = rng.integers(0, values.shape[0], size=(reps, values.shape[0]))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # evaluation points where no seed has a capture time
        boots = np.nanmean(values[picks], axis=1)
        return np.nanmean(values, axis=0), np.nanpercentile(boots, 2.5, axis=0), np.nanpercentile(boots, 97.5, axis=0)
