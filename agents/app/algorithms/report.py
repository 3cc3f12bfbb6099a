"""Each run of a benchmark of algorithms on the benchmark's episodes, the statistics over seeds, results.json.

Every run's validation-best model (its final model if it never evaluated) and the yo-yo law fly the same
episodes (``episodes`` initial states from ``episode_seed``, the ``tether-rl benchmark`` ones by default), on
the tether and sensing the algorithms trained on, judged to the horizon with no early end at a held capture.
Each evaluation is kept next to what it evaluated (``seed_<s>/benchmark_episodes.json``, ``yoyo_episodes.json``)
and read back when the episodes are the same, so a rerun only evaluates what is new.  Per algorithm, with
rliable's stratified bootstrap (95 % CIs, :func:`agents.learning.seeds_report.aggregate`): the IQM over seeds of
the success rate and of the tension violations per episode, the IQM over seeds x episodes of the capture time (a
failure scores the horizon), and the probability of improvement over the law (that a seed captures an episode
sooner than the law does).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.app.algorithms.curves import plot_learning_curves
from agents.app.algorithms.plan import Budget, algo_dir
from agents.app.algorithms.table import results_markdown
from agents.evaluation import EpisodeRecord, EvaluationResult, evaluate_policy
from agents.files import atomic_write_text, dumps
from agents.learning.config import TrainConfig
from agents.learning.policies import load_policy
from agents.learning.seeds_report import BOOTSTRAP_REPS, aggregate
from agents.learning.sweep import seed_dir
from agents.runinfo import git_commit, library_versions, now_iso, package_version

RESULTS = "results.json"
TABLE = "table.md"
CURVES = "learning_curves.png"
RUN_EPISODES = "benchmark_episodes.json"
YOYO_EPISODES = "yoyo_episodes.json"


def evaluated_model(run_dir: Path) -> Path:
    """The model a run is judged by: its validation-best, else its final one."""
    best = Path(run_dir) / "best_model"
    return best if best.is_dir() else Path(run_dir) / "model"


def cached_evaluation(path: Path, key: dict[str, Any], run: Callable[[], EvaluationResult]) -> EvaluationResult:
    """The evaluation stored in ``path`` if it was made with ``key`` (the episodes, the model), else ``run()``'s,
    stored there."""
    if path.is_file():
        try:
            stored = json.loads(path.read_text())
            if stored.get("key") == key:
                episodes = [EpisodeRecord(**e) for e in stored["episodes"]]
                return EvaluationResult(stored["policy"], stored["scenario"], int(stored["seed"]), episodes,
                                        float(stored["orbit_period"]))  # fmt: skip
        except (OSError, json.JSONDecodeError, KeyError, TypeError):
            pass  # a torn or older file: evaluate again
    result = run()
    record = {"key": key, "orbit_period": result.orbit_period, **result.to_dict()}
    atomic_write_text(path, dumps(record, indent=1))
    return result


def _iqm_estimate(scores: np.ndarray, seed: int) -> dict[str, Any]:
    """rliable's IQM of (runs, 1) scores with its 95 % stratified-bootstrap CI."""
    from rliable import library, metrics

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=FutureWarning)  # arch: random_state -> generator
        point, interval = library.get_interval_estimates(
            {"x": scores}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=BOOTSTRAP_REPS,
            random_state=np.random.RandomState(seed),
        )  # fmt: skip
    return {"point": float(point["x"][0]), "ci95": [float(interval["x"][0][0]), float(interval["x"][1][0])]}


def algorithm_statistics(results: Sequence[EvaluationResult], yoyo: EvaluationResult,
                         horizon_orbits: float) -> dict[str, Any]:  # fmt: skip
    """The aggregate of one algorithm's seeds (see the module docs)."""
    stats = aggregate(results, yoyo, horizon_orbits)
    rates = np.array([[r.summary()["tension_violations"] / len(r.episodes)] for r in results])
    return {
        "success_rate_iqm": stats["success_rate_iqm"],
        "capture_time_iqm_orbits": stats["capture_time_iqm_orbits"],
        "tension_violations_per_episode_iqm": _iqm_estimate(rates, 0),
        "probability_of_improvement_over_yoyo": stats["probability_of_improvement_over_yoyo"],
        "median_capture_ratio_iqm": stats["median_capture_ratio_iqm"],
        "n_seeds": stats["n_seeds"],
        "n_episodes": stats["n_episodes"],
        "failure_score_orbits": stats["failure_score_orbits"],
    }


def _yoyo_entry(result: EvaluationResult, horizon_orbits: float) -> dict[str, Any]:
    from rliable import metrics

    summary = result.summary()
    captures = [e.capture_time_orbits if e.success else horizon_orbits for e in result.episodes]
    return {
        "success_rate": summary["success_rate"],
        "capture_time_orbits": summary["capture_time_orbits"],
        "capture_time_iqm_orbits": float(metrics.aggregate_iqm(np.array([captures]))),
        "tension_violations": summary["tension_violations"],
        "tension_violations_per_episode": summary["tension_violations"] / len(result.episodes),
    }


def run_summary(run_dir: Path) -> dict[str, Any]:
    """A completed run's record, as the results list it: timesteps, wall and CPU time, best validation."""
    record = json.loads((Path(run_dir) / "run.json").read_text())
    return {
        "timesteps": int(record["timesteps_done"]),
        "wall_time_s": float(record["wall_time_s"]),
        "cpu_time_s": float(record.get("cpu_time_s", math.nan)),
        "best_eval": record.get("best_eval"),
        "git_commit": record.get("git_commit"),
    }


def _run_entry(seed: int, run_dir: Path, result: EvaluationResult) -> dict[str, Any]:
    summary = result.summary()
    return {
        "seed": seed,
        "run_dir": str(run_dir),
        "model": evaluated_model(run_dir).name,
        **run_summary(run_dir),
        "benchmark": {
            "success_rate": summary["success_rate"],
            "capture_time_orbits": summary["capture_time_orbits"],
            "tension_violations": summary["tension_violations"],
            "terminations": summary["terminations"],
            "min_tension": summary["min_tension"],
        },
    }


def report(out_dir: Path, configs: Mapping[str, TrainConfig], seeds: Sequence[int], budget: Budget, *,
           episodes: int, episode_seed: int, command: str, wall_start: float, cpu_start: float,
           say: Callable[[str], None] = lambda _: None) -> dict[str, Any]:  # fmt: skip
    """Evaluate every completed run and the law, aggregate, write results.json, table.md and the curves."""
    out_dir = Path(out_dir)
    first = next(iter(configs.values()))
    params = replace(first.params(), capture_hold_orbits=0.0)
    sensing = first.sensing()
    key = {"episodes": episodes, "seed": episode_seed, "scenario": "paper", "env_params": asdict(params),
           "sensing": sensing.describe()}  # fmt: skip

    def evaluate(spec: str | Path, name: str) -> Callable[[], EvaluationResult]:
        return lambda: evaluate_policy(load_policy(spec, params, sensing), n_episodes=episodes, seed=episode_seed,
                                       params=params, policy_name=name, sensing=sensing)  # fmt: skip

    say(f"yo-yo law on the {episodes:,} benchmark episodes")
    yoyo = cached_evaluation(out_dir / YOYO_EPISODES, key, evaluate("yoyo", "yoyo"))
    algorithms: dict[str, Any] = {}
    for algo, config in configs.items():
        runs, results = [], []
        for s in seeds:
            run_dir = seed_dir(algo_dir(out_dir, algo), s)
            model = evaluated_model(run_dir)
            say(f"{algo} seed {s}: {model} on the benchmark episodes")
            model_key = {**key, "model": model.name, "timesteps": _model_timesteps(model)}
            result = cached_evaluation(run_dir / RUN_EPISODES, model_key, evaluate(model, f"{algo}_seed_{s}"))
            results.append(result)
            runs.append(_run_entry(s, run_dir, result))
        algorithms[algo] = {
            "runs": runs,
            "aggregate": algorithm_statistics(results, yoyo, params.horizon_orbits),
            "wall_time_s": sum(r["wall_time_s"] for r in runs),
            "cpu_time_s": sum(r["cpu_time_s"] for r in runs),
            "config": config.to_dict(),
        }
    data = _results(command, budget, seeds, key, first, yoyo, params.horizon_orbits, algorithms)
    data["report"] = {"wall_time_s": round(time.perf_counter() - wall_start, 3),
                      "cpu_time_s": round(time.process_time() - cpu_start, 3)}  # fmt: skip
    atomic_write_text(out_dir / RESULTS, dumps(data, indent=2))
    atomic_write_text(out_dir / TABLE, results_markdown(data))
    runs_of = {a: [seed_dir(algo_dir(out_dir, a), s) for s in seeds] for a in configs}
    plot_learning_curves(runs_of, out_dir / CURVES, data["yoyo"])
    return data


def _model_timesteps(model: Path) -> int | None:
    try:
        return int(json.loads((model / "model.json").read_text())["training"]["timesteps"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError):
        return None


def _results(command: str, budget: Budget, seeds: Sequence[int], key: dict[str, Any], config: TrainConfig,
             yoyo: EvaluationResult, horizon: float, algorithms: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    commit = git_commit()
    return {
        "command": command,
        "git_commit": commit["commit"],
        "git_dirty": commit["dirty"],
        "package_version": package_version(),
        "libraries": library_versions(),
        "finished_at": now_iso(),
        "budget": budget.to_dict(),
        "seeds": list(seeds),
        "benchmark": key,
        "validation": {"episodes": config.eval_episodes, "seed": config.eval_seed, "every": config.eval_every},
        "yoyo": _yoyo_entry(yoyo, horizon),
        "algorithms": algorithms,
        "training": {
            "wall_time_s": sum(a["wall_time_s"] for a in algorithms.values()),
            "cpu_time_s": sum(a["cpu_time_s"] for a in algorithms.values()),
            "cpu_time_s_per_100k_steps": {
                algo: a["cpu_time_s"] / len(a["runs"]) / budget.timesteps * 100_000
                for algo, a in algorithms.items()
                if math.isfinite(a["cpu_time_s"])
            },
        },
    }
