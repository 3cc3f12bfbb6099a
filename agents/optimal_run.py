"""The optimal-control reference over benchmark episodes (``tether-rl optimal``).

Episode ``i`` starts where a single ``TetherLibrationEnv(scenario=...)`` reset
with ``seed + i`` starts, the states ``tether-rl benchmark --seed S`` uses, in
the same order.  For each, :func:`baselines.optimal.solve_min_time` finds the
minimum-time capture (warm-started from the yo-yo law), the env replays its
actions open-loop and measures the capture time, and every listed policy is
evaluated on the same states with :func:`agents.evaluation.evaluate_policy`.
Should a policy capture earlier than the solution, the solver has missed the
optimum: it is solved again warm-started from that policy's own actions and
the earlier of the two is kept (both attempts are recorded).

``DIR/cache/`` keeps one JSON record and one ``.npy`` of actions per solved
state, keyed by the state, the env parameters and the options: a rerun solves
nothing it has solved, and Ctrl-C keeps what is finished.  Outputs:
``results.json`` (list ``episodes``), ``optimal.md`` (a table of each policy's
capture time over the optimum) and ``optimal_ratios.png``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation import evaluate_policy
from agents.policies import load_policy
from baselines.optimal import OptimalParams, replay, rollout, solve_min_time
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.dynamics import STATE_FIELDS

DEFAULT_POLICIES = ("yoyo", "ppo")
CACHE_VERSION = 1


def benchmark_states(n_episodes: int, seed: int, params: TetherParams, scenario: str = "paper") -> np.ndarray:
    """The initial states (n, 6) of benchmark episodes ``0..n-1``: a single env reset with ``seed + i``."""
    env = TetherLibrationEnv(params=params, scenario=scenario)
    states = []
    for i in range(n_episodes):
        env.reset(seed=seed + i)
        states.append(np.asarray(env.state, dtype=np.float64))
    return np.asarray(states).reshape(n_episodes, 6)


def cache_key(state: np.ndarray, params: TetherParams, options: OptimalParams, warm_start: str) -> str:
    """Hash of everything a solution depends on (state to the bit, env parameters, options, warm start)."""
    payload = {
        "version": CACHE_VERSION,
        "state": [float(x).hex() for x in state],
        "params": asdict(params),
        "options": asdict(options),
        "warm_start": warm_start,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]


class SolutionCache:
    """Solutions on disk: ``<key>.json`` (the record) and ``<key>.npy`` (the actions)."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def get(self, key: str) -> tuple[dict[str, Any], np.ndarray] | None:
        record, actions = self.directory / f"{key}.json", self.directory / f"{key}.npy"
        if not (record.is_file() and actions.is_file()):
            return None
        return json.loads(record.read_text()), np.load(actions)

    def put(self, key: str, record: dict[str, Any], actions: np.ndarray) -> None:
        np.save(self.directory / f"{key}.npy", np.asarray(actions, dtype=np.float64))
        # The record last: a record on disk always has its actions.
        (self.directory / f"{key}.json").write_text(json.dumps(record, indent=1))


def solve_cached(
    cache: SolutionCache,
    state: np.ndarray,
    params: TetherParams,
    options: OptimalParams,
    warm_start: str = "yoyo",
    warm_start_actions: np.ndarray | None = None,
) -> tuple[dict[str, Any], np.ndarray, bool]:
    """(record, actions, solved now) for one state: from the cache, or solved, replayed and stored."""
    key = cache_key(state, params, options, warm_start)
    hit = cache.get(key)
    if hit is not None:
        return hit[0], hit[1], False
    solution = solve_min_time(state, params, warm_start_actions=warm_start_actions, options=options)
    run = replay(solution, state, params)
    record = {
        **{k: v for k, v in solution.to_dict().items() if k != "solves"},
        "solves": solution.solves,
        "warm_start": warm_start,
        "predicted_capture_time_orbits": solution.capture_time_orbits,
        "optimal_capture_time_orbits": run.capture_time_orbits if solution.success else None,
        "replay_min_tension": run.min_tension,
        "replay_termination_reason": run.termination_reason,
    }
    cache.put(key, record, solution.actions)
    return record, solution.actions, True


def run_optimal(
    out_dir: str | Path,
    *,
    n_episodes: int,
    seed: int = 10_000,
    params: TetherParams | None = None,
    options: OptimalParams | None = None,
    policies: Sequence[str] = DEFAULT_POLICIES,
    scenario: str = "paper",
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Solve, replay and compare the first ``n_episodes`` benchmark states; write the outputs; return results."""
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    params = params if params is not None else TetherParams()
    options = options if options is not None else OptimalParams()
    out = Path(out_dir)
    cache = SolutionCache(out / "cache")
    states = benchmark_states(n_episodes, seed, params, scenario)
    loaded = {name: load_policy(name, params) for name in policies}
    captures = {
        name: [e.capture_time_orbits if e.success else None for e in
               evaluate_policy(policy, n_episodes=n_episodes, seed=seed, scenario=scenario, params=params,
                               policy_name=name).episodes]
        for name, policy in loaded.items()
    }  # fmt: skip
    episodes: list[dict[str, Any]] = []
    try:
        for i, state in enumerate(states):
            episodes.append(_episode(i, state, cache, params, options, captures, loaded, out))
            if progress is not None:
                progress(_progress_line(episodes[-1]))
            if i + 1 < len(states):  # the finished part is on disk while the run goes on
                write_outputs(out, _results(episodes, seed, scenario, params, options, list(policies)))
    finally:
        results = _results(episodes, seed, scenario, params, options, list(policies))
        write_outputs(out, results)
    return results


def _episode(
    index: int,
    state: np.ndarray,
    cache: SolutionCache,
    params: TetherParams,
    options: OptimalParams,
    captures: dict[str, list[float | None]],
    policies: dict[str, Any],
    out: Path,
) -> dict[str, Any]:
    record, actions, solved = solve_cached(cache, state, params, options)
    attempts: list[dict[str, Any]] = [
        {"warm_start": "yoyo", "record": record, "actions": actions, "solved_now": solved}
    ]
    best = attempts[0]
    for name in policies:
        theirs = captures[name][index]
        mine = best["record"]["optimal_capture_time_orbits"]
        if theirs is not None and (mine is None or theirs < mine):
            # The solver missed the optimum: start again from the policy's own trajectory.
            run = rollout(state, params, policy=policies[name])
            rec, acts, now = solve_cached(
                cache, state, params, options, warm_start=name, warm_start_actions=run.actions
            )
            attempts.append({"warm_start": name, "record": rec, "actions": acts, "solved_now": now})
            value = rec["optimal_capture_time_orbits"]
            if value is not None and (mine is None or value < mine):
                best = attempts[-1]
    actions_file = out / "actions" / f"episode_{index:04d}.npy"
    actions_file.parent.mkdir(parents=True, exist_ok=True)
    np.save(actions_file, best["actions"])
    optimum = best["record"]["optimal_capture_time_orbits"]
    policy_captures = {name: captures[name][index] for name in policies}
    return {
        "index": index,
        "initial_state": {name: float(state[j]) for j, name in enumerate(STATE_FIELDS)},
        "actions_file": str(actions_file.relative_to(out)),
        "optimal_capture_time_orbits": optimum,
        "success": optimum is not None,
        "solver_status": best["record"]["status"],
        "solve_time_s": float(sum(a["record"]["solve_time_s"] for a in attempts)),
        "warm_start": best["warm_start"],
        "attempts": [
            {
                "warm_start": a["warm_start"],
                "status": a["record"]["status"],
                "optimal_capture_time_orbits": a["record"]["optimal_capture_time_orbits"],
                "solve_time_s": a["record"]["solve_time_s"],
                "from_cache": not a["solved_now"],
            }
            for a in attempts
        ],
        "replay_min_tension": best["record"]["replay_min_tension"],
        "policy_capture_time_orbits": policy_captures,
        "ratio_to_optimal": {name: _ratio(value, optimum) for name, value in policy_captures.items()},
        "policy_beats_optimum": [
            n for n, v in policy_captures.items() if v is not None and optimum is not None and v < optimum
        ],
    }


def _ratio(policy: float | None, optimum: float | None) -> float | None:
    """Policy capture over the optimum; inf for a policy failure, None when the optimum is missing."""
    if optimum is None or optimum <= 0.0:
        return None
    return math.inf if policy is None else policy / optimum


def _progress_line(e: dict[str, Any]) -> str:
    opt = e["optimal_capture_time_orbits"]
    others = ", ".join(f"{k} {_fmt(v)}" for k, v in e["policy_capture_time_orbits"].items())
    return (
        f"episode {e['index']}: optimal {_fmt(opt)} orbits ({e['solver_status']}, {e['solve_time_s']:.0f} s); {others}"
    )


def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None:
        return "-"
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


def _median(values: list[float]) -> float | None:
    if not values:
        return None
    value = float(np.quantile(np.asarray(values), 0.5, method="inverted_cdf"))
    return value if math.isfinite(value) else None


def _results(
    episodes: list[dict[str, Any]],
    seed: int,
    scenario: str,
    params: TetherParams,
    options: OptimalParams,
    policies: list[str],
) -> dict[str, Any]:
    solved = [e for e in episodes if e["success"]]
    summary: dict[str, Any] = {
        "n_episodes": len(episodes),
        "n_solved": len(solved),
        "n_failed": len(episodes) - len(solved),
        "optimal_capture_time_orbits_median": _median([e["optimal_capture_time_orbits"] for e in solved]),
        "solve_time_s_median": _median([e["solve_time_s"] for e in episodes]),
        "solve_time_s_max": max((e["solve_time_s"] for e in episodes), default=None),
        "policies": {},
    }
    for name in policies:
        ratios = [e["ratio_to_optimal"][name] for e in episodes]
        # An unsolved episode is a failure of the reference: it has no ratio and is counted, never dropped.
        summary["policies"][name] = {
            "capture_time_orbits_median": _median(
                [v if (v := e["policy_capture_time_orbits"][name]) is not None else math.inf for e in episodes]
            ),
            "ratio_median": _median([r for r in ratios if r is not None]),
            "episodes_with_ratio": sum(r is not None for r in ratios),
            "policy_failures": sum(e["policy_capture_time_orbits"][name] is None for e in episodes),
            "beats_optimum": sum(name in e["policy_beats_optimum"] for e in episodes),
        }
    return {
        "seed": seed,
        "scenario": scenario,
        "params": asdict(params),
        "options": asdict(options),
        "policies": policies,
        "summary": summary,
        "episodes": episodes,
    }


def write_outputs(out: Path, results: dict[str, Any]) -> None:
    """``results.json``, ``optimal.md`` and ``optimal_ratios.png`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(_finite(results), indent=1))
    (out / "optimal.md").write_text(summary_markdown(results))
    if results["episodes"]:
        plot_ratios(results, out / "optimal_ratios.png")


def _finite(obj: Any) -> Any:
    """JSON without inf/NaN: a non-finite number becomes null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def summary_markdown(results: dict[str, Any]) -> str:
    """The table: the optimum, then each policy's capture time and its ratio to the optimum."""
    s = results["summary"]
    lines = [
        f"# Optimal-control reference: {s['n_episodes']} '{results['scenario']}' episodes, seed {results['seed']}",
        "",
        "| | solved / captured | capture median (orbits) | median ratio to optimal | ratio counted on | "
        "beats the optimum |",
        "|---|---:|---:|---:|---:|---:|",
        f"| optimal | {s['n_solved']} of {s['n_episodes']} ({s['n_failed']} failed) | "
        f"{_fmt(s['optimal_capture_time_orbits_median'])} | 1.00x | - | - |",
    ]
    for name, p in s["policies"].items():
        ratio = p["ratio_median"]
        lines.append(
            f"| {name} | {s['n_episodes'] - p['policy_failures']} of {s['n_episodes']} | "
            f"{_fmt(p['capture_time_orbits_median'])} | {_fmt(ratio)}x | {p['episodes_with_ratio']} | "
            f"{p['beats_optimum']} |"
        )
    lines += [
        "",
        f"Median solve time per episode {_fmt(s['solve_time_s_median'], 1)} s "
        f"(max {_fmt(s['solve_time_s_max'], 1)} s). "
        "An unsolved episode counts as a failure of the reference and has no ratio; a policy failure has an "
        "infinite ratio.",
        "",
        "| episode | optimal (orbits) | status | solve (s) | " + " | ".join(results["policies"]) + " |",
        "|---:|---:|---|---:|" + "---:|" * len(results["policies"]),
    ]
    for e in results["episodes"]:
        cells = [f"{_fmt(e['policy_capture_time_orbits'][n])} ({_fmt(e['ratio_to_optimal'][n])}x)"
                 for n in results["policies"]]  # fmt: skip
        lines.append(
            f"| {e['index']} | {_fmt(e['optimal_capture_time_orbits'])} | {e['solver_status']} | "
            f"{e['solve_time_s']:.0f} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"


def plot_ratios(results: dict[str, Any], path: Path) -> None:
    """Each policy's capture time over the optimum, per episode (failures drawn at the top)."""
    from agents.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in results["policies"]:
        xs, ys = [], []
        for e in results["episodes"]:
            r = e["ratio_to_optimal"][name]
            if r is not None:
                xs.append(e["optimal_capture_time_orbits"])
                ys.append(r if math.isfinite(r) else np.nan)
        ax.scatter(xs, ys, s=14, label=name)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("optimal capture time (orbits)")
    ax.set_ylabel("policy capture time / optimal")
    ax.set_title("Capture time against the optimal-control reference")
    ax.legend()
    save_figure(fig, path)
