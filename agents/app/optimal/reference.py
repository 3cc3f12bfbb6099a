"""The outputs of ``tether-rl optimal``: ``results.json``, the table ``optimal.md`` and ``optimal_ratios.png``.

Ratios are a policy's capture time over the optimum on the same state; a
policy failure has an infinite ratio (it counts, as the slowest), an episode
the solver did not solve has none and counts as a failure of the reference,
never dropped.  Medians are the lower median (``inverted_cdf``), an
episode's value, as in :mod:`agents.evaluation`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import UserError
from agents.files import atomic_write_text, dumps
from agents.plots import pyplot, save_figure

RESULTS_FILE = "results.json"
TABLE_FILE = "optimal.md"
PLOT_FILE = "optimal_ratios.png"


def median(values: list[float]) -> float | None:
    """Lower median; None for no values or an infinite median."""
    if not values:
        return None
    value = float(np.quantile(np.asarray(values, dtype=np.float64), 0.5, method="inverted_cdf"))
    return value if math.isfinite(value) else None


def summarize(episodes: list[dict[str, Any]], policies: list[str]) -> dict[str, Any]:
    """Counts, the median optimum, solve times and each policy's median ratio to the optimum."""
    solved = [e for e in episodes if e["success"]]
    statuses = [e["solver_status"] for e in episodes]
    fresh = [e["solve_time_s"] for e in episodes if not e.get("from_cache", False)]
    summary: dict[str, Any] = {
        "n_episodes": len(episodes),
        "n_solved": len(solved),
        "n_failed": len(episodes) - len(solved),
        "failed_episodes": [e["index"] for e in episodes if not e["success"]],
        "statuses": {k: statuses.count(k) for k in sorted(set(statuses))},
        "optimal_capture_time_orbits_median": median([e["optimal_capture_time_orbits"] for e in solved]),
        "solve_time_s_median": median([e["solve_time_s"] for e in episodes]),
        "solve_time_s_max": max((e["solve_time_s"] for e in episodes), default=None),
        "solve_cpu_s_median": median([e["solve_cpu_s"] for e in episodes if e.get("solve_cpu_s") is not None]),
        "solved_in_this_run": len(fresh),
        "replay_later_than_predicted": sum(
            e["optimal_capture_time_orbits"] > e["predicted_capture_time_orbits"] + 1e-9 for e in solved
        ),
        "replay_min_tension": min((e["replay_min_tension"] for e in solved), default=None),
        "policies": {},
    }
    for name in policies:
        ratios = [e["ratio_to_optimal"][name] for e in episodes]
        captures = [e["policy_capture_time_orbits"][name] for e in episodes]
        summary["policies"][name] = {
            "capture_time_orbits_median": median([math.inf if v is None else v for v in captures]),
            "ratio_median": median([r for r in ratios if r is not None]),
            "ratio_min": min((r for r in ratios if r is not None), default=None),
            "episodes_with_ratio": sum(r is not None for r in ratios),
            "policy_failures": sum(v is None for v in captures),
            "beats_optimum": sum(name in e["policy_beats_optimum"] for e in episodes),
        }
    return summary


def write_outputs(out: Path, header: dict[str, Any], episodes: list[dict[str, Any]], partial: bool) -> dict[str, Any]:
    """Write ``results.json``, ``optimal.md`` and (with episodes) ``optimal_ratios.png``; return the results."""
    out.mkdir(parents=True, exist_ok=True)
    files = [RESULTS_FILE, TABLE_FILE] + ([PLOT_FILE] if episodes else [])
    results = {**header, "partial": partial, "summary": summarize(episodes, header["policies"]), "files": files}
    results["episodes"] = episodes
    atomic_write_text(out / RESULTS_FILE, dumps(results))
    atomic_write_text(out / TABLE_FILE, summary_markdown(results))
    if episodes:
        plot_ratios(results, out / PLOT_FILE)
    return results


def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None:
        return "-"
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


def _times(x: float | None) -> str:
    """A ratio as ``1.23x`` (``-`` without a value)."""
    return "-" if x is None else f"{_fmt(x)}x"


def summary_table(results: dict[str, Any]) -> str:
    """The Markdown table: the optimum, then each policy's capture time and its median ratio to the optimum."""
    s = results["summary"]
    n = s["n_episodes"]
    lines = [
        "| | solved / captured | capture median (orbits) | median ratio to optimal | lowest ratio | ratio counted on "
        "| earlier than the optimum |",
        "|---|---:|---:|---:|---:|---:|---:|",
        f"| optimal | {s['n_solved']} of {n} ({s['n_failed']} failed) | "
        f"{_fmt(s['optimal_capture_time_orbits_median'])} | 1.00x | - | - | - |",
    ]
    for name, p in s["policies"].items():
        lines.append(
            f"| {name} | {n - p['policy_failures']} of {n} | {_fmt(p['capture_time_orbits_median'])} | "
            f"{_times(p['ratio_median'])} | {_times(p['ratio_min'])} | {p['episodes_with_ratio']} | "
            f"{p['beats_optimum']} |"
        )
    return "\n".join(lines) + "\n"


def summary_markdown(results: dict[str, Any]) -> str:
    """The content of ``optimal.md``: the summary table, solve times and one row per episode."""
    s = results["summary"]
    statuses = ", ".join(f"{k} {v}" for k, v in s["statuses"].items())
    lines = [
        f"# Optimal-control reference: {s['n_episodes']} '{results['scenario']}' episodes, seed {results['seed']}",
        "",
        f"Made by `{results['command']}`."
        + (" **Partial: the run was interrupted or is still going.**" if results["partial"] else ""),
        "",
        summary_table(results),
        f"Solver statuses: {statuses}. Median solve time per episode {_fmt(s['solve_time_s_median'], 1)} s "
        f"(max {_fmt(s['solve_time_s_max'], 1)} s; CPU time of the solving process, median "
        f"{_fmt(s['solve_cpu_s_median'], 1)} s; all attempts of an episode together; "
        f"{s['solved_in_this_run']} episodes solved in this run, the rest read from the cache with the times "
        "of their solve). An unsolved episode counts as a failure of the reference and has no ratio; a policy "
        "failure has an infinite ratio. The optimum is the env's replay of the solution: the first 10-s step "
        "from which the capture bounds hold to the end of the episode; the replay was later than the solver "
        f"predicted on {s['replay_later_than_predicted']} of {s['n_solved']} solved episodes, and its lowest "
        f"tension was {_fmt(s['replay_min_tension'], 7)} N/kg.",
        "",
        "| episode | optimal (orbits) | status | solve (s) | " + " | ".join(results["policies"]) + " |",
        "|---:|---:|---|---:|" + "---:|" * len(results["policies"]),
    ]
    for e in results["episodes"]:
        cells = [f"{_fmt(e['policy_capture_time_orbits'][n])} ({_times(e['ratio_to_optimal'][n])})"
                 for n in results["policies"]]  # fmt: skip
        lines.append(
            f"| {e['index']} | {_fmt(e['optimal_capture_time_orbits'])} | {e['solver_status']} | "
            f"{e['solve_time_s']:.0f} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"


def plot_ratios(results: dict[str, Any], path: Path) -> Path:
    """Each policy's capture time over the optimum, per episode, against the optimum (failures at the top)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    top = 1.0
    for name in results["policies"]:
        for e in results["episodes"]:
            r = e["ratio_to_optimal"][name]
            if r is not None and math.isfinite(r):
                top = max(top, r)
    for i, name in enumerate(results["policies"]):
        xs: list[float] = []
        ys: list[float] = []
        fx: list[float] = []
        for e in results["episodes"]:
            r = e["ratio_to_optimal"][name]
            if r is None:
                continue
            (xs if math.isfinite(r) else fx).append(e["optimal_capture_time_orbits"])
            if math.isfinite(r):
                ys.append(r)
        ax.scatter(xs, ys, s=14, color=f"C{i}", label=name)
        if fx:
            ax.scatter(fx, [1.08 * top] * len(fx), marker="x", color=f"C{i}", label=f"{name} failed")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("optimal capture time (orbits)")
    ax.set_ylabel("policy capture time / optimal")
    ax.set_title("Capture time against the optimal-control reference")
    ax.legend()
    return save_figure(fig, path)


# -- the benchmark against an optimal run (``tether-rl benchmark --optimal DIR``) ----------------------


def read_reference(directory: Path) -> dict[str, Any]:
    """The ``results.json`` of a ``tether-rl optimal`` run in ``directory``; UserError if there is none."""
    path = Path(directory) / RESULTS_FILE
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(
            f"--optimal {directory}: no {RESULTS_FILE} (make one with `tether-rl optimal --out DIR`)"
        ) from None
    except (OSError, ValueError) as exc:
        raise UserError(f"--optimal {directory}: cannot read {path} ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list) or "seed" not in data:
        raise UserError(f"--optimal {directory}: {path} is not the results of `tether-rl optimal`")
    return data


def check_reference(reference: dict[str, Any], seed: int, scenario: str, params: dict[str, Any]) -> None:
    """UserError unless the optimal run used this seed, scenario and env (so its states are the benchmark's)."""
    if reference["seed"] != seed or reference.get("scenario") != scenario:
        raise UserError(
            f"--optimal: that run solved seed {reference['seed']}, scenario {reference.get('scenario')!r}; "
            f"this benchmark is seed {seed}, scenario {scenario!r}"
        )
    theirs = reference.get("params", {})
    differ = [k for k in params if theirs.get(k) != params[k]]
    if differ:
        shown = ", ".join(f"{k}={theirs.get(k)} (this env: {params[k]})" for k in differ)
        raise UserError(f"--optimal: that run used other env parameters: {shown}")


def compare_with_optimal(episodes_by_policy: dict[str, list[Any]], reference: dict[str, Any]) -> dict[str, Any]:
    """Per policy, the median of capture / optimal over the episodes both have (a policy failure: infinite).

    ``episodes_by_policy``: each policy's :class:`~agents.evaluation.EpisodeRecord` list.  An episode counts
    where the optimal run solved it and the benchmark ran it, unless it starts captured (an optimum of 0 orbits
    has no ratio); the initial states must agree to the bit.
    """
    optimum = {e["index"]: e for e in reference["episodes"]}
    out: dict[str, Any] = {
        "reference": reference.get("what", "a tether-rl optimal run"),
        "reference_episodes": len(optimum),
        "reference_unsolved": sum(not e["success"] for e in optimum.values()),
        "reference_partial": bool(reference.get("partial", False)),
        "policies": {},
    }
    for name, records in episodes_by_policy.items():
        ratios = []
        captured = 0
        for record in records:
            ref = optimum.get(record.index)
            if ref is None or not ref["success"]:
                continue
            if not _same_start(ref, record.initial_state):
                raise ValueError(f"episode {record.index}: the optimal run started from another state")
            if ref["optimal_capture_time_orbits"] <= 0.0:
                captured += 1
                continue
            capture = record.capture_time_orbits if record.success else None
            ratios.append(math.inf if capture is None else capture / ref["optimal_capture_time_orbits"])
        out["policies"][name] = {
            "ratio_median": median(ratios),
            "episodes": len(ratios),
            "benchmark_episodes": len(records),
            "starts_captured": captured,
            "failures": sum(math.isinf(r) for r in ratios),
        }
    return out


def _same_start(reference_episode: dict[str, Any], initial_state: dict[str, float]) -> bool:
    """The reference episode started where the benchmark's did (its state, or the shipped file's digest)."""
    from agents.app.optimal.limit import state_digest

    if "initial_state" in reference_episode:
        return bool(reference_episode["initial_state"] == initial_state)
    return bool(reference_episode["initial_state_digest"] == state_digest(initial_state))


def optimal_note(comparison: dict[str, Any]) -> str:
    """One sentence on which episodes the "x optimal" column covers."""
    counts = {p["episodes"] for p in comparison["policies"].values()}
    total = {p["benchmark_episodes"] for p in comparison["policies"].values()}
    n = max(counts, default=0)
    m = max(total, default=0)
    captured = max((p.get("starts_captured", 0) for p in comparison["policies"].values()), default=0)
    text = (
        f"x optimal: the median over episodes of capture time / optimal capture time "
        f"({comparison.get('reference', 'tether-rl optimal')}), "
        f"on the {n} of {m} benchmark episodes that have a solved optimum (the optimal run has "
        f"{comparison['reference_episodes']} episodes, {comparison['reference_unsolved']} unsolved"
        + ("; it is unfinished" if comparison.get("reference_partial") else "")
        + ")"
    )
    if captured:
        text += f"; not in this column: {captured} episodes that start captured (an optimum of 0 orbits)"
    if n + captured < m:
        text += f"; **not in this column: {m - n - captured} episodes without an optimum**"
    return text + "; a policy failure counts as infinitely slow."
