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

After the evaluations, each policy's cost per decision (:mod:`agents.app.benchmark.decision`): the wall-clock
time of one decision in one env, timed over the first ``decision_cost_episodes`` episodes; it changes no
other number, as it runs after every evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from agents.app.benchmark.decision import mpc_cost, policy_costs
from agents.app.benchmark.summary import comparison, summary_markdown
from agents.decision_cost import DecisionCost, machine
from agents.evaluation import EvaluationResult, PartialEvaluation, evaluate_policy
from agents.files import atomic_write_text, check_output_dir, dumps
from agents.learning.policies import SHIPPED_NAME, load_policy, policy_label
from agents.progress import progress_bar
from agents.runinfo import command_line, git_commit, library_versions, now_iso, package_version
from agents.sensing import STATE, Sensing
from tether_env import Scenario, TetherParams, get_scenario
from tether_env.task.models import tether_model_of

DEFAULT_POLICIES = ("yoyo", "pump", SHIPPED_NAME, "ppo_e2e", "zero")
"""The yo-yo law, the shipped PPO model and zero control."""
DEFAULT_EPISODES = 1000
DEFAULT_SEED = 10_000
"""Benchmark initial conditions: seeds 10,000 ... 10,999, apart from the training
seeds (0 ... n_envs-1 by default) and the validation set (900,000 ...)."""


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
    sensing: Sensing = STATE
    """What every policy was shown."""
    vs_optimal: dict[str, Any] | None = None
    """Each policy against a ``tether-rl optimal`` run (:func:`agents.app.optimal.reference.compare_with_optimal`)."""
    decision_costs: dict[str, DecisionCost] = field(default_factory=dict)
    """Each policy's cost per decision (none when not measured or interrupted before)."""
    mpc_decision_cost: dict[str, Any] | None = None
    """The MPC's cost per decision (:func:`agents.app.benchmark.decision.mpc_cost`), when asked for."""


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
    sensing: Sensing = STATE,
    optimal: dict[str, Any] | None = None,
    decision_cost_episodes: int = 1,
    mpc_decisions: int = 0,
) -> BenchmarkResult:
    """Evaluate ``policies`` on the same initial conditions and write the outputs (see the module doc).

    ``sensing``: what every policy is shown (default the exact state; with measured angles every state
    policy runs through the estimator, on the same readings of the same episodes).
    ``optimal``: the results of a ``tether-rl optimal`` run (:func:`agents.app.optimal.reference.read_reference`)
    with the same seed, scenario and env; each policy's median ratio to its optimum is added.

    ``decision_cost_episodes``: each policy's cost per decision is timed on every decision of the first
    that many episodes (0: not measured); ``mpc_decisions``: the MPC's, on that many decisions of episode 0
    (0: not measured; it needs CasADi and the rigid tether).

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
    check_decision_cost(decision_cost_episodes, mpc_decisions, episodes, params)
    out = check_output_dir(Path(out_dir))
    if optimal is not None:
        from agents.app.optimal.reference import check_reference

        check_reference(optimal, seed, scen.name, asdict(params))
    specs = [str(p) for p in policies]
    labels = unique_labels(specs)
    loaded = {label: load_policy(spec, params, sensing) for label, spec in zip(labels, specs, strict=True)}
    cmd = command if isinstance(command, str) else command_line(command)
    start = time.perf_counter()
    results, timings, partial = evaluate_all(
        loaded, episodes=episodes, seed=seed, scenario=scen, params=params, sensing=sensing, progress=progress
    )
    result = BenchmarkResult(
        out_dir=out,
        results=results,
        specs=dict(zip(labels, specs, strict=True)),
        wall_time_s=time.perf_counter() - start,
        partial=partial,
        policy_wall_time_s=timings,
        notes={label: list(getattr(p, "notes", [])) for label, p in loaded.items()},
        sensing=sensing,
    )
    if optimal is not None:
        from agents.app.optimal.reference import compare_with_optimal

        result.vs_optimal = compare_with_optimal({k: r.episodes for k, r in results.items()}, optimal)
    if not partial:
        result.partial = partial = not time_decisions(
            result, loaded, decision_cost_episodes, mpc_decisions, seed=seed, scenario=scen, params=params
        )
    result.files = write_outputs(result, loaded, scen.name, seed, episodes, params, cmd, plots=plots)
    if partial:
        raise BenchmarkInterrupted(out, list(results))
    return result


def evaluate_all(
    loaded: dict[str, Any],
    *,
    episodes: int,
    seed: int,
    scenario: Scenario,
    params: TetherParams,
    sensing: Sensing,
    progress: bool,
) -> tuple[dict[str, EvaluationResult], dict[str, float], bool]:
    """Each policy's evaluation, its wall time (s), and whether Ctrl-C stopped them (the finished part kept)."""
    results: dict[str, EvaluationResult] = {}
    timings: dict[str, float] = {}
    partial = False
    for label, policy in loaded.items():
        t0 = time.perf_counter()
        bar, update = progress_bar(progress, total=episodes * params.max_episode_steps, desc=label)
        try:
            results[label] = evaluate_policy(
                policy, n_episodes=episodes, seed=seed, scenario=scenario, params=params, policy_name=label,
                progress=update, sensing=sensing,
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
    return results, timings, partial


def check_decision_cost(decision_cost_episodes: int, mpc_decisions: int, episodes: int, params: TetherParams) -> None:
    """ValueError, in one line, for decision-cost sizes the benchmark cannot time."""
    if not 0 <= decision_cost_episodes <= episodes:
        raise ValueError(
            f"decision_cost_episodes must be between 0 and the benchmark's {episodes} episodes, "
            f"got {decision_cost_episodes}"
        )
    if mpc_decisions < 0:
        raise ValueError(f"mpc_decisions must be >= 0, got {mpc_decisions}")
    if mpc_decisions and tether_model_of(params).has_reel:
        raise ValueError("the MPC's model is the rigid tether: its cost per decision needs the rigid tether")


def time_decisions(
    result: BenchmarkResult,
    loaded: dict[str, Any],
    episodes: int,
    mpc_decisions: int,
    *,
    seed: int,
    scenario: Scenario,
    params: TetherParams,
) -> bool:
    """Each policy's cost per decision (and the MPC's) into ``result``, after every evaluation so that no other
    number changes; False if Ctrl-C stopped it (the costs finished are kept)."""
    sensing = result.sensing
    try:
        if episodes:
            policy_costs(
                loaded, episodes=episodes, seed=seed, scenario=scenario, params=params, sensing=sensing,
                done=result.decision_costs.__setitem__,
            )  # fmt: skip
        if mpc_decisions:
            result.mpc_decision_cost = mpc_cost(
                mpc_decisions, seed=seed, scenario=scenario, params=params, sensing=sensing
            )
    except KeyboardInterrupt:
        return False
    return True


# -- outputs -----------------------------------------------------------------------------------


def policy_entry(result: BenchmarkResult, label: str, policy: Any) -> dict[str, Any]:
    """A policy's record in results.json: its metrics and episodes, spec, model, notes and cost per decision."""
    entry = result.results[label].to_dict()
    entry["policy_spec"] = result.specs[label]
    meta = getattr(policy, "meta", None)
    if meta:
        training = meta.get("training", {})
        entry["model"] = {
            "action_map": meta.get("action_map"),
            "timesteps": training.get("timesteps"),
            "seed": training.get("seed"),
            "git_commit": training.get("git_commit"),
            "package_version": meta.get("package_version"),
        }
    notes = getattr(policy, "notes", None)
    if notes:
        entry["notes"] = notes
    if label in result.decision_costs:
        entry["decision_cost"] = result.decision_costs[label].to_dict()
    return entry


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
        "sensing": result.sensing.describe(),
        "command": command,
        "package_version": package_version(),
        "git_commit": commit["commit"],
        "git_dirty": commit["dirty"],
        "libraries": library_versions(),
        "created_at": now_iso(),
        "wall_time_s": round(result.wall_time_s, 3),
        "policy_wall_time_s": {k: round(v, 3) for k, v in result.policy_wall_time_s.items()},
    }
    if result.decision_costs or result.mpc_decision_cost is not None:
        header["decision_cost_machine"] = machine()
    policies = {label: policy_entry(result, label, loaded.get(label)) for label in results}
    data = {"benchmark": header, "policies": policies, "comparison_vs_yoyo": comparison(results)}
    if result.vs_optimal is not None:
        data["comparison_vs_optimal"] = result.vs_optimal
    if result.mpc_decision_cost is not None:
        data["mpc_decision_cost"] = result.mpc_decision_cost
    written = []
    path = out / "results.json"
    atomic_write_text(path, dumps(data))
    written.append(path)
    path = out / "summary.md"
    atomic_write_text(
        path,
        summary_markdown(
            results,
            scenario,
            seed,
            episodes,
            command,
            result.partial,
            params,
            result.sensing.label(),
            result.vs_optimal,
            result.decision_costs,
            result.mpc_decision_cost,
        ),
    )
    written.append(path)
    if plots and results:
        written.append(figs.plot_capture_times(results, out / "capture_times.png"))
        written.append(figs.plot_success_vs_amplitude(results, out / "success_vs_amplitude.png"))
        written.append(figs.plot_trajectories(results, out / "example_trajectory.png"))
    return written
