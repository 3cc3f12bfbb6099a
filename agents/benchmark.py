"""Evaluate several policies on the same randomized initial conditions and compare them.

:func:`run_benchmark` runs every policy on the same ``episodes`` initial
librations (episode ``i`` starts where a single env reset with
``seed=seed + i`` starts) and writes, into ``out_dir``:

* ``results.json``: per policy the metrics of :mod:`agents.evaluation` and a
  record per episode with its initial condition, plus the comparison with the
  yo-yo law and the provenance (command, versions, git commit);
* ``summary.md``: the table, the ratios against the yo-yo law and a plain
  sentence on which policy wins on what;
* ``capture_times.png``, ``success_vs_amplitude.png``, ``example_trajectory.png``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from agents.evaluation import EvaluationResult, PartialEvaluation, evaluate_policy
from agents.policies import SHIPPED_NAME, load_policy, policy_label
from agents.runinfo import command_line, git_commit, library_versions, now_iso, package_version
from tether_env import TetherParams, get_scenario

DEFAULT_POLICIES = ("yoyo", SHIPPED_NAME, "zero")
"""The yo-yo law, the shipped PPO model and zero control."""
DEFAULT_EPISODES = 1000
DEFAULT_SEED = 10_000
"""Benchmark initial conditions: seeds 10,000 ... 10,999, apart from the training
seeds (0 ... n_envs-1 by default) and the validation set (900,000 ...)."""
REFERENCE = "yoyo"

_GOAL = "success rate at least the yo-yo's, median capture time at most 0.7x the yo-yo's, zero tension violations"


class BenchmarkInterrupted(KeyboardInterrupt):
    """Ctrl-C during a benchmark: the partial results were written to ``out_dir``."""

    def __init__(self, out_dir: Path, done: list[str]) -> None:
        super().__init__("benchmark interrupted")
        self.out_dir = out_dir
        self.done = done


@dataclass
class BenchmarkResult:
    """The evaluations of a benchmark and where they were written."""

    out_dir: Path
    results: dict[str, EvaluationResult]
    specs: dict[str, str]
    wall_time_s: float
    partial: bool = False
    policy_wall_time_s: dict[str, float] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    notes: dict[str, list[str]] = field(default_factory=dict)
    """Allowed differences between a model's training env and the benchmark env."""


def unique_labels(specs: Sequence[str]) -> list[str]:
    """Short, distinct labels for policy specs (a path's directory name, made unique)."""
    labels: list[str] = []
    for spec in specs:
        label = policy_label(spec)
        base, k = label, 2
        while label in labels:
            label = f"{base}-{k}"
            k += 1
        labels.append(label)
    return labels


def run_benchmark(
    policies: Sequence[str] = DEFAULT_POLICIES,
    *,
    out_dir: str | Path,
    episodes: int = DEFAULT_EPISODES,
    seed: int = DEFAULT_SEED,
    scenario: str = "paper",
    params: TetherParams | None = None,
    progress: bool = True,
    command: Sequence[str] | str | None = None,
    plots: bool = True,
) -> BenchmarkResult:
    """Evaluate ``policies`` on the same initial conditions and write the outputs (see the module doc).

    Every policy is loaded (and checked against the env) before any runs.
    Ctrl-C writes what is finished and raises :class:`BenchmarkInterrupted`.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if not policies:
        raise ValueError("no policies to benchmark")
    scen = get_scenario(scenario)
    params = params or TetherParams()
    scen.check_fits(params)
    out = Path(out_dir)
    specs = [str(p) for p in policies]
    labels = unique_labels(specs)
    loaded = {label: load_policy(spec, params) for label, spec in zip(labels, specs, strict=True)}
    cmd = command if isinstance(command, str) else command_line(command)
    start = time.perf_counter()
    results: dict[str, EvaluationResult] = {}
    timings: dict[str, float] = {}
    partial = False
    for label, policy in loaded.items():
        t0 = time.perf_counter()
        bar, update = _progress_bar(progress, total=episodes * params.max_episode_steps, desc=label)
        try:
            results[label] = evaluate_policy(
                policy, n_episodes=episodes, seed=seed, scenario=scen, params=params, policy_name=label,
                progress=update,
            )  # fmt: skip
        except PartialEvaluation as exc:
            partial = True
            if exc.result.episodes:
                results[label] = exc.result
        finally:
            if bar is not None:
                bar.close()
        timings[label] = time.perf_counter() - t0
        if partial:
            break
    result = BenchmarkResult(
        out_dir=out,
        results=results,
        specs=dict(zip(labels, specs, strict=True)),
        wall_time_s=time.perf_counter() - start,
        partial=partial,
        policy_wall_time_s=timings,
        notes={label: list(getattr(p, "notes", [])) for label, p in loaded.items()},
    )
    result.files = write_outputs(result, loaded, scen.name, seed, episodes, params, cmd, plots=plots)
    if partial:
        raise BenchmarkInterrupted(out, list(results))
    return result


def _progress_bar(enabled: bool, total: int, desc: str) -> tuple[Any, Callable[[int], None] | None]:
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, desc=f"{desc:>12}", unit="step", unit_scale=True, leave=True, dynamic_ncols=True)
    return bar, bar.update


# -- outputs -----------------------------------------------------------------------------------


def comparison(results: dict[str, EvaluationResult], reference: str = REFERENCE) -> dict[str, dict[str, Any]]:
    """Each policy against the reference (the yo-yo law): ratios and differences."""
    if reference not in results:
        return {}
    ref = results[reference].summary()
    out: dict[str, dict[str, Any]] = {}
    rc = ref["capture_time_orbits"]
    for label, r in results.items():
        s = r.summary()
        c = s["capture_time_orbits"]
        out[label] = {
            "capture_time_median_ratio": _ratio(c["median"], rc["median"]),
            "capture_time_p90_ratio": _ratio(c["p90"], rc["p90"]),
            "success_rate_difference": s["success_rate"] - ref["success_rate"],
            "tension_violations_difference": s["tension_violations"] - ref["tension_violations"],
            "tether_travel_ratio": _ratio(s["tether_travel_m"], ref["tether_travel_m"]),
            "meets_goal": _meets_goal(s, ref) if label != reference else None,
        }
    return out


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _meets_goal(s: dict[str, Any], ref: dict[str, Any]) -> bool:
    ratio = _ratio(s["capture_time_orbits"]["median"], ref["capture_time_orbits"]["median"])
    return bool(
        s["success_rate"] >= ref["success_rate"] and ratio is not None and ratio <= 0.7 and s["tension_violations"] == 0
    )


def write_outputs(
    result: BenchmarkResult,
    loaded: dict[str, Any],
    scenario: str,
    seed: int,
    episodes: int,
    params: TetherParams,
    command: str,
    plots: bool = True,
) -> list[Path]:
    """Write results.json, summary.md and the PNG plots; returns the paths written."""
    from agents import plots as figs

    out = result.out_dir
    out.mkdir(parents=True, exist_ok=True)
    results = result.results
    commit = git_commit()
    header = {
        "scenario": scenario,
        "seed": seed,
        "episodes": episodes,
        "policies": list(result.specs),
        "policy_specs": result.specs,
        "partial": result.partial,
        "env_params": asdict(params),
        "command": command,
        "package_version": package_version(),
        "git_commit": commit["commit"],
        "git_dirty": commit["dirty"],
        "libraries": library_versions(),
        "created_at": now_iso(),
        "wall_time_s": round(result.wall_time_s, 3),
        "policy_wall_time_s": {k: round(v, 3) for k, v in result.policy_wall_time_s.items()},
    }
    policies: dict[str, Any] = {}
    for label, r in results.items():
        entry = r.to_dict()
        entry["policy_spec"] = result.specs[label]
        meta = getattr(loaded.get(label), "meta", None)
        if meta:
            training = meta.get("training", {})
            entry["model"] = {
                "action_map": meta.get("action_map"),
                "timesteps": training.get("timesteps"),
                "seed": training.get("seed"),
                "git_commit": training.get("git_commit"),
                "package_version": meta.get("package_version"),
            }
        notes = getattr(loaded.get(label), "notes", None)
        if notes:
            entry["notes"] = notes
        policies[label] = entry
    data = {"benchmark": header, "policies": policies, "comparison_vs_yoyo": comparison(results)}
    written = []
    path = out / "results.json"
    path.write_text(json.dumps(_finite(data), indent=1, allow_nan=False) + "\n")
    written.append(path)
    path = out / "summary.md"
    path.write_text(summary_markdown(results, scenario, seed, episodes, command, result.partial, params))
    written.append(path)
    if plots and results:
        written.append(figs.plot_capture_times(results, out / "capture_times.png"))
        written.append(figs.plot_success_vs_amplitude(results, out / "success_vs_amplitude.png"))
        written.append(figs.plot_trajectories(results, out / "example_trajectory.png"))
    return written


def _finite(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _fmt(x: float | None, digits: int = 2) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def summary_table(results: dict[str, EvaluationResult]) -> str:
    """The Markdown table of the metrics, with the median capture-time ratio against the yo-yo law."""
    comp = comparison(results)
    lines = [
        "| policy | success | capture median (orbits) | p90 | mean | median vs yo-yo | tension violations "
        "| min tension (N/kg) | final roll (rad) | final pitch (rad) | final length error (m) | tether travel (m) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, r in results.items():
        s = r.summary()
        c = s["capture_time_orbits"]
        ratio = comp.get(label, {}).get("capture_time_median_ratio")
        lines.append(
            f"| {label} | {100 * s['success_rate']:.1f}% | {_fmt(c['median'])} | {_fmt(c['p90'])} | {_fmt(c['mean'])} "
            f"| {'-' if ratio is None else f'{ratio:.2f}x'} | {s['tension_violations']} | {s['min_tension']:.2e} "
            f"| {s['final_roll_amplitude']:.4f} | {s['final_pitch_amplitude']:.4f} | {s['final_length_error']:.2f} "
            f"| {s['tether_travel_m']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def verdict(results: dict[str, EvaluationResult], reference: str = REFERENCE) -> str:
    """Plain sentences: which policy wins on what, against the yo-yo law."""
    if not results:
        return "No policy finished."
    if reference not in results:
        best = max(results, key=lambda k: results[k].summary()["success_rate"])
        return f"Without the yo-yo law in the run there is no reference; the highest success rate is {best}'s."
    ref = results[reference].summary()
    sentences = []
    for label, r in results.items():
        if label == reference:
            continue
        s = r.summary()
        groups: dict[str, list[str]] = {"better": [], "worse": [], "equal": []}

        def compare(name: str, mine: float | None, theirs: float | None, text: str, lower_is_better: bool) -> None:
            kind = _compare(mine, theirs, lower_is_better)
            if kind is not None:
                groups[kind].append(f"{name} ({text})")  # noqa: B023 - used within the iteration

        sr, rsr = s["success_rate"], ref["success_rate"]
        compare("success rate", sr, rsr, f"{100 * sr:.1f}% vs {100 * rsr:.1f}%", lower_is_better=False)
        m, rm = s["capture_time_orbits"]["median"], ref["capture_time_orbits"]["median"]
        ratio = _ratio(m, rm)
        text = f"{ratio:.2f}x the yo-yo's" if ratio is not None else f"{_fmt(m)} vs {_fmt(rm)} orbits"
        compare("median capture time", m, rm, text, lower_is_better=True)
        tv, rtv = s["tension_violations"], ref["tension_violations"]
        compare("tension violations", tv, rtv, f"{tv} vs {rtv}", lower_is_better=True)
        tt, rtt = s["tether_travel_m"], ref["tether_travel_m"]
        compare("tether travel", tt, rtt, f"{tt:.0f} m vs {rtt:.0f} m", lower_is_better=True)
        parts = [f"{kind} on {_join(items)}" for kind, items in groups.items() if items]
        sentence = f"**{label}** against the yo-yo law: " + "; ".join(parts) + "."
        if label not in ("zero",):
            sentence += f" It {'meets' if _meets_goal(s, ref) else 'does not meet'} the goal ({_GOAL})."
        sentences.append(sentence)
    return "\n\n".join(sentences) if sentences else "Only the yo-yo law was run."


def _compare(mine: float | None, theirs: float | None, lower_is_better: bool) -> str | None:
    """'better', 'worse' or 'equal' for one metric (None: neither has a value)."""
    if mine is None and theirs is None:
        return None
    if mine is None or theirs is None:
        return "worse" if mine is None else "better"
    if math.isclose(mine, theirs, rel_tol=1e-9, abs_tol=1e-12):
        return "equal"
    return "better" if (mine < theirs) == lower_is_better else "worse"


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def summary_markdown(
    results: dict[str, EvaluationResult],
    scenario: str,
    seed: int,
    episodes: int,
    command: str,
    partial: bool,
    params: TetherParams | None = None,
) -> str:
    """The content of ``summary.md``."""
    n = {label: len(r.episodes) for label, r in results.items()}
    lines = [
        f"# Benchmark: scenario {scenario!r}, {episodes} episodes, seed {seed}",
        "",
        f"Made by `{command}`. Every policy starts from the same initial conditions "
        f"(episode i: a single env reset with seed {seed} + i).",
        "",
    ]
    if partial:
        lines += [
            "**Partial results: the run was interrupted.** Episodes finished per policy: "
            + ", ".join(f"{k} {v}" for k, v in n.items()),
            "",
        ]
    lines += [summary_table(results), verdict(results), ""]
    p = params or TetherParams()
    lines += [
        "Capture time: the earliest time from which the roll and pitch equivalent amplitudes stay within "
        f"{p.capture_roll_amplitude:g} and {p.capture_pitch_amplitude:g} rad and the length error within "
        f"{p.capture_length_error:g} m until the end of the episode (horizon {p.horizon_orbits:g} orbits); "
        "success: captured with no termination. "
        "Median and p90 count failures as never captured; the mean is over successes. Final amplitudes and "
        "length error are medians over episodes; tether travel is the mean total reeled length per episode.",
        "",
    ]
    return "\n".join(lines)
