"""The optimal-control reference over benchmark episodes (``tether-rl optimal``).

Episode ``i`` starts where a single ``TetherLibrationEnv(scenario=...)`` reset
with ``seed + i`` starts, the states ``tether-rl benchmark --seed S`` uses, in
the same order.  For each, :func:`baselines.optimal.solve_min_time` finds the
minimum-time capture (warm-started from the yo-yo law), the env replays its
actions open-loop and measures the capture time, and every listed policy is
evaluated on the same states with :func:`agents.evaluation.evaluate_policy`.
Should the env reject the replay (the tracked actions end slack or uncaptured),
the state is solved again with 10 and then 100 times the tension margin.
Should a policy capture earlier than the solution, the solver has missed the
optimum: it is solved again warm-started from that policy's own actions and
the earlier of the two is kept (every attempt is recorded).

``DIR/cache/`` keeps one JSON record and one ``.npy`` of actions per solved
state, keyed by the state, the env parameters, the options and the warm
start: a rerun solves nothing it has solved, and Ctrl-C keeps what is
finished.  Every file is written atomically (:mod:`agents.files`): a run killed
at any moment leaves whole entries only, and a rerun clears the temporaries.
Outputs (:mod:`agents.app.optimal.reference`): ``results.json`` (list
``episodes``), ``optimal.md`` (each policy's capture time over the optimum),
``optimal_ratios.png`` and ``actions/episode_NNNN.npy`` (the optimal normalized
action of every 10-s control step, action 0 after the last).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Generator, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.app.benchmark.run import unique_labels
from agents.app.optimal.pool import LocalPool, RayPool, SolveRequest, make_pool
from agents.app.optimal.reference import summary_table, write_outputs
from agents.evaluation import PartialEvaluation, evaluate_policy
from agents.files import atomic_open, atomic_write_text, remove_partial_writes
from agents.learning.policies import load_policy
from agents.progress import progress_bar
from agents.runinfo import command_line, git_commit, package_version
from baselines.optimal import OptimalParams, rollout
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS

DEFAULT_POLICIES = ("yoyo", "ppo", "ppo_e2e")
DEFAULT_WARM_START = "yoyo"
"""The first solve of every state starts from the yo-yo law's trajectory in the env."""
MARGIN_FACTORS = (1.0, 10.0, 100.0)
"""Tension margins tried, in units of the options' own, while the env rejects a solution's replay."""
#: Bumped whenever the solver's search changes what it returns for the same key.
CACHE_VERSION = 6

__all__ = ["OptimalInterrupted", "load_policies", "run_optimal", "summary_table"]


class OptimalInterrupted(KeyboardInterrupt):
    """Ctrl-C during ``run_optimal``: the finished episodes were written to ``out_dir``."""

    def __init__(self, out_dir: Path, done: int) -> None:
        super().__init__("optimal run interrupted")
        self.out_dir = out_dir
        self.done = done


def benchmark_states(n_episodes: int, seed: int, params: TetherParams, scenario: str = "paper") -> np.ndarray:
    """The initial states (n, 6) of benchmark episodes ``0..n-1``: a single env reset with ``seed + i``."""
    env = TetherLibrationEnv(params=params, scenario=scenario)
    states = []
    for i in range(n_episodes):
        env.reset(seed=seed + i)
        states.append(np.asarray(env.state, dtype=np.float64))
    return np.asarray(states).reshape(n_episodes, 6)


def load_policies(specs: Sequence[str], params: TetherParams) -> dict[str, Any]:
    """Policies by label (as the benchmark labels them), each loaded and checked against ``params``."""
    return {label: load_policy(spec, params) for label, spec in zip(unique_labels(specs), specs, strict=True)}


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
        remove_partial_writes(self.directory)  # what a killed run's writes left

    def get(self, key: str) -> tuple[dict[str, Any], np.ndarray] | None:
        """The stored solution, or None; an entry that does not read back whole counts as none (solved again)."""
        record, actions = self.directory / f"{key}.json", self.directory / f"{key}.npy"
        if not (record.is_file() and actions.is_file()):
            return None
        try:
            data = json.loads(record.read_text())
            values = np.load(actions, allow_pickle=False)
        except (OSError, ValueError, EOFError):  # JSONDecodeError is a ValueError
            return None
        return (data, values) if isinstance(data, dict) else None

    def put(self, key: str, record: dict[str, Any], actions: np.ndarray) -> None:
        # Each file through a rename, the record last: a record on disk always has its actions, both whole.
        with atomic_open(self.directory / f"{key}.npy") as fh:
            np.save(fh, np.asarray(actions, dtype=np.float64))
        atomic_write_text(self.directory / f"{key}.json", json.dumps(record, indent=1))


def policy_captures(
    policies: Mapping[str, Any], n_episodes: int, seed: int, scenario: str, params: TetherParams, bars: bool = False
) -> dict[str, list[float | None]]:
    """Each policy's capture time (orbits, None for a failure) on the benchmark episodes (``bars``: a progress
    bar per policy on a terminal)."""
    out: dict[str, list[float | None]] = {}
    for name, policy in policies.items():
        bar, update = progress_bar(bars, n_episodes * params.max_episode_steps, name)
        try:
            result = evaluate_policy(
                policy, n_episodes=n_episodes, seed=seed, scenario=scenario, params=params, policy_name=name,
                progress=update,
            )  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
        out[name] = [e.capture_time_orbits if e.success else None for e in result.episodes]
    return out


def run_optimal(
    out_dir: str | Path,
    *,
    n_episodes: int,
    seed: int = 10_000,
    params: TetherParams | None = None,
    options: OptimalParams | None = None,
    policies: Sequence[str] | Mapping[str, Any] = DEFAULT_POLICIES,
    scenario: str = "paper",
    progress: Callable[[str], None] | None = None,
    command: Sequence[str] | str | None = None,
    bars: bool = False,
    workers: int | None = None,
    address: str | None = None,
) -> dict[str, Any]:
    """Solve, replay and compare the first ``n_episodes`` benchmark states; write the outputs; return results.

    ``policies``: specs (``"yoyo"``, ``"ppo"``, a model path) or already loaded policies by label.
    ``progress`` is called with a line as each stage starts and as each state is done; ``bars``: progress
    bars of the policies' episodes on a terminal.  The solves run on Ray (:mod:`agents.app.optimal.pool`):
    ``workers`` local processes (default one per core; 1: in this process, no Ray), or the cluster at
    ``address``.  Ctrl-C writes the finished episodes and raises :class:`OptimalInterrupted`.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    params = params if params is not None else TetherParams()
    options = options if options is not None else OptimalParams()
    out = Path(out_dir)
    loaded = dict(policies) if isinstance(policies, Mapping) else load_policies(list(policies), params)
    header = {
        "seed": seed,
        "scenario": scenario,
        "params": asdict(params),
        "options": asdict(options),
        "policies": list(loaded),
        "command": command if isinstance(command, str) else command_line(command),
        "package_version": package_version(),
        "git_commit": git_commit()["commit"],
    }
    finished: dict[int, dict[str, Any]] = {}
    say = progress if progress is not None else _silent

    def episodes() -> list[dict[str, Any]]:
        return [finished[i] for i in sorted(finished)]

    pool: LocalPool | RayPool | None = None
    try:
        cache = SolutionCache(out / "cache")
        for folder in (out, out / "actions"):
            remove_partial_writes(folder)
        states = benchmark_states(n_episodes, seed, params, scenario)
        say(f"running {', '.join(loaded) or 'no policies'} on the {n_episodes} benchmark episode(s) to compare with")
        captures = policy_captures(loaded, n_episodes, seed, scenario, params, bars)
        job = _Comparison(cache, params, options, captures, loaded)
        pool = make_pool(address, workers)
        say(f"solving {n_episodes} state(s) on {pool.workers} worker(s) (from the cache where solved before; at "
            f"most {options.max_total_time_s:g} CPU s per search)")  # fmt: skip
        for i, episode in _solve_all(states, job, pool, out):
            finished[i] = episode
            say(_progress_line(episode, n_episodes, len(finished)))
            if len(finished) < n_episodes:  # the finished part is on disk while the run goes on
                write_outputs(out, header, episodes(), partial=True)
    except (KeyboardInterrupt, PartialEvaluation):
        write_outputs(out, header, episodes(), partial=True)
        raise OptimalInterrupted(out, len(finished)) from None
    finally:
        if pool is not None:
            pool.close()
    return write_outputs(out, header, episodes(), partial=False)


def _solve_all(
    states: np.ndarray, job: _Comparison, pool: LocalPool | RayPool, out: Path
) -> Iterator[tuple[int, dict[str, Any]]]:
    """(index, episode) as each state's attempts finish: each state's :func:`_resolve` runs as a coroutine
    whose solves the pool runs (those in the cache are answered at once), at most two per worker in flight."""
    plans = {i: _resolve(i, state, job) for i, state in enumerate(states)}
    waiting = list(plans)
    in_flight = 0

    def advance(i: int, answer: dict[str, Any] | None) -> tuple[int, dict[str, Any]] | None:
        """Run state i's coroutine to its next uncached solve (submitted) or its end (returned)."""
        nonlocal in_flight
        while True:
            try:
                request = plans[i].send(answer) if answer is not None else next(plans[i])
            except StopIteration as stop:
                attempts, best = stop.value
                return i, _episode(i, states[i], attempts, best, job, out)
            key = cache_key(request.state, request.params, request.options, request.warm_start)
            hit = job.cache.get(key)
            if hit is None:
                pool.submit((i, key, request), request)
                in_flight += 1
                return None
            answer = _attempt(request, hit[0], hit[1], solved_now=False)

    while waiting or in_flight:
        while waiting and in_flight < 2 * pool.workers:
            done = advance(waiting.pop(0), None)
            if done is not None:
                yield done
        if in_flight:
            (i, key, request), (record, actions) = pool.next_result()
            in_flight -= 1
            job.cache.put(key, record, actions)
            done = advance(i, _attempt(request, record, actions, solved_now=True))
            if done is not None:
                yield done


def _silent(_line: str) -> None:
    pass


def _attempt(request: SolveRequest, record: dict[str, Any], actions: np.ndarray, solved_now: bool) -> dict[str, Any]:
    return {
        "warm_start": request.warm_start, "tension_margin": request.options.tension_margin, "record": record,
        "actions": actions, "solved_now": solved_now,
    }  # fmt: skip


def _capture(attempt: dict[str, Any] | None) -> float | None:
    return None if attempt is None else attempt["record"]["optimal_capture_time_orbits"]


def _capture_or_inf(attempt: dict[str, Any]) -> float:
    """The attempt's capture time, infinite when it found none (to order attempts by)."""
    time = _capture(attempt)
    return math.inf if time is None else time


@dataclass(frozen=True)
class _Comparison:
    """What every episode's solves share: the solution cache, the env's parameters, the solver's
    options, each policy's capture time per episode (orbits; None: no capture), and the policies."""

    cache: SolutionCache
    params: TetherParams
    options: OptimalParams
    captures: dict[str, list[float | None]]
    policies: Mapping[str, Any]


def _resolve(
    index: int, state: np.ndarray, job: _Comparison
) -> Generator[SolveRequest, dict[str, Any], tuple[list[dict[str, Any]], dict[str, Any]]]:
    """Every attempt on one state and the one whose replay captures earliest, as a coroutine: it yields each
    solve it needs and is sent that solve's attempt (:func:`_attempt`).

    First the default warm start (the yo-yo law's trajectory); while the env rejects its replay (a solution
    the solver found, whose tracked actions end slack or uncaptured in the env), again with a tension margin
    :data:`MARGIN_FACTORS` times the options'.  Then, for each policy that captures earlier than the best so
    far, a solve warm-started from that policy's own actions, with the margin that last worked.
    """
    options = job.options
    attempts: list[dict[str, Any]] = []
    opts = options
    for factor in MARGIN_FACTORS:
        opts = replace(options, tension_margin=options.tension_margin * factor) if factor != 1.0 else options
        attempts.append((yield SolveRequest(state, job.params, opts, DEFAULT_WARM_START)))
        record = attempts[-1]["record"]
        if not (record["success"] and record["optimal_capture_time_orbits"] is None):
            break
    best = min(attempts, key=_capture_or_inf)
    for name in job.policies:
        if name == DEFAULT_WARM_START:
            continue  # the default warm start is the yo-yo law's own trajectory
        theirs, mine = job.captures[name][index], _capture(best)
        if theirs is not None and (mine is None or theirs < mine):
            # The solver missed the optimum: start again from the policy's own trajectory.
            run = rollout(state, job.params, policy=job.policies[name])
            attempts.append((yield SolveRequest(state, job.params, opts, name, run.actions)))
            value = _capture(attempts[-1])
            if value is not None and (mine is None or value < mine):
                best = attempts[-1]
    return attempts, best


def _episode(
    index: int, state: np.ndarray, attempts: list[dict[str, Any]], best: dict[str, Any], job: _Comparison, out: Path
) -> dict[str, Any]:
    captures, policies = job.captures, job.policies
    actions_file = out / "actions" / f"episode_{index:04d}.npy"
    actions_file.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(actions_file) as fh:
        np.save(fh, best["actions"])
    optimum = best["record"]["optimal_capture_time_orbits"]
    mine = {name: captures[name][index] for name in policies}
    return {
        "index": index,
        "initial_state": {name: float(state[j]) for j, name in enumerate(STATE_FIELDS)},
        "actions_file": str(actions_file.relative_to(out)),
        "optimal_capture_time_orbits": optimum,
        "predicted_capture_time_orbits": best["record"]["predicted_capture_time_orbits"],
        "success": optimum is not None,
        "solver_status": best["record"]["status"],
        "solve_time_s": float(sum(a["record"]["solve_time_s"] for a in attempts)),
        "solve_cpu_s": float(sum(a["record"].get("solve_cpu_s", math.nan) for a in attempts)),
        "from_cache": all(not a["solved_now"] for a in attempts),
        "warm_start": best["warm_start"],
        "tension_margin": best["tension_margin"],
        "attempts": [
            {
                "warm_start": a["warm_start"],
                "tension_margin": a["tension_margin"],
                "status": a["record"]["status"],
                "optimal_capture_time_orbits": a["record"]["optimal_capture_time_orbits"],
                "solve_time_s": a["record"]["solve_time_s"],
                "solves": len(a["record"].get("solves", [])),
                "iterations": a["record"].get("iterations"),
                "from_cache": not a["solved_now"],
            }
            for a in attempts
        ],
        "replay_min_tension": best["record"]["replay_min_tension"],
        "replay_termination_reason": best["record"]["replay_termination_reason"],
        "float32_capture_time_orbits": best["record"].get("float32_capture_time_orbits"),
        "float32_min_tension": best["record"].get("float32_min_tension"),
        "policy_capture_time_orbits": mine,
        "ratio_to_optimal": {name: ratio(value, optimum) for name, value in mine.items()},
        "policy_beats_optimum": [n for n, v in mine.items() if v is not None and optimum is not None and v < optimum],
    }


def ratio(policy: float | None, optimum: float | None) -> float | None:
    """Policy capture over the optimum; inf for a policy failure, None when the optimum is missing."""
    if optimum is None or optimum <= 0.0:
        return None
    return math.inf if policy is None else policy / optimum


def _progress_line(e: dict[str, Any], total: int, done: int) -> str:
    opt = e["optimal_capture_time_orbits"]
    others = ", ".join(f"{k} {'-' if v is None else f'{v:.2f}'}" for k, v in e["policy_capture_time_orbits"].items())
    where = "cached" if e["from_cache"] else f"{e['solve_time_s']:.0f} s"
    return (
        f"{done}/{total} done, episode {e['index'] + 1}: optimal {'-' if opt is None else f'{opt:.2f}'} orbits "
        f"({e['solver_status']}, {where}); {others}"
    )
