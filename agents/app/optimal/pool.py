"""Where ``tether-rl optimal`` solves: on Ray (all local cores by default, or a cluster), or in this process.

A solve is a pure function of its request (the state, the env parameters, the options, the warm start), so
the results do not depend on how many workers ran them or in which order.  The driver keeps the solution
cache: a worker only solves and replays, and sends the record and the actions back, so a cluster needs no
shared filesystem.  Each worker process compiles the solver's model once (``OptimalParams.jit``) and keeps it
for every state it is given.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.errors import UserError
from baselines.optimal import OptimalParams, replay, solve_min_time
from tether_env import TetherParams


@dataclass(frozen=True)
class SolveRequest:
    """One minimum-time solve: everything its result depends on."""

    state: np.ndarray
    params: TetherParams
    options: OptimalParams
    warm_start: str
    """The warm start's name (``"yoyo"``: the law's trajectory; a policy's label: its actions)."""
    warm_start_actions: np.ndarray | None = None


def solve_and_replay(request: SolveRequest) -> tuple[dict[str, Any], np.ndarray]:
    """(record, actions): the solution's summary with the env's replay of its actions, in float64 and as the
    float32 actions of the env's action space (what a user's replay sends), and the actions."""
    solution = solve_min_time(
        request.state, request.params, warm_start_actions=request.warm_start_actions, options=request.options
    )
    run = replay(solution, request.state, request.params)
    run32 = replay(np.asarray(solution.actions, dtype=np.float32), request.state, request.params)
    record = {
        **solution.to_dict(),
        "warm_start": request.warm_start,
        "predicted_capture_time_orbits": solution.capture_time_orbits,
        "optimal_capture_time_orbits": run.capture_time_orbits if solution.success else None,
        "replay_min_tension": run.min_tension,
        "replay_termination_reason": run.termination_reason,
        "float32_capture_time_orbits": run32.capture_time_orbits if solution.success else None,
        "float32_min_tension": run32.min_tension,
    }
    return record, np.asarray(solution.actions, dtype=np.float64)


class LocalPool:
    """Solves in this process, one at a time, in the order asked (``workers=1``: no Ray needed)."""

    workers = 1

    def __init__(self) -> None:
        self._queue: list[tuple[Any, SolveRequest]] = []

    def submit(self, tag: Any, request: SolveRequest) -> None:
        self._queue.append((tag, request))

    def next_result(self) -> tuple[Any, tuple[dict[str, Any], np.ndarray]]:
        """(tag, result) of the first request submitted and not yet returned, solved now."""
        tag, request = self._queue.pop(0)
        return tag, solve_and_replay(request)

    @property
    def pending(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        self._queue.clear()


class RayPool:
    """Solves on Ray: a local cluster with one worker per core, or the cluster at ``address``."""

    def __init__(self, address: str | None, workers: int | None) -> None:
        try:
            import ray
        except ImportError:
            raise UserError("tether-rl optimal runs its solves on Ray: install the 'sweep' extra, "
                            "pip install -e '.[sweep]' (or give --workers 1)") from None  # fmt: skip
        self._ray = ray
        # Ray starts its workers at niceness 15; the solves are the run's work, so they run at normal priority.
        os.environ.setdefault("RAY_worker_niceness", "0")
        kwargs: dict[str, Any] = {"address": address} if address else {"include_dashboard": False}
        if workers is not None and not address:
            kwargs["num_cpus"] = workers
        ray.init(log_to_driver=False, ignore_reinit_error=True, **kwargs)
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._remote = ray.remote(num_cpus=1, max_retries=0)(solve_and_replay)
        self._tags: dict[Any, Any] = {}

    def submit(self, tag: Any, request: SolveRequest) -> None:
        self._tags[self._remote.remote(request)] = tag

    def next_result(self) -> tuple[Any, tuple[dict[str, Any], np.ndarray]]:
        """(tag, result) of the first pending request to finish."""
        done, _ = self._ray.wait(list(self._tags), num_returns=1)
        tag = self._tags.pop(done[0])
        return tag, self._ray.get(done[0])

    @property
    def pending(self) -> int:
        return len(self._tags)

    def close(self) -> None:
        for ref in self._tags:
            self._ray.cancel(ref, force=True)
        self._tags.clear()
        self._ray.shutdown()


def make_pool(address: str | None = None, workers: int | None = None) -> LocalPool | RayPool:
    """``workers=1`` without an address: this process; otherwise Ray (``workers``: local worker count, default
    one per core; ``address``: an existing Ray cluster, whose CPUs set the count)."""
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if workers == 1 and address is None:
        return LocalPool()
    return RayPool(address, workers)
