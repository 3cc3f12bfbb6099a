"""The wall-clock cost of one decision: one observation turned into one action, as a flight computer calls a policy.

:func:`measure_decision_cost` runs a policy in ONE env (a batch of one) on the benchmark's own episodes
(episode ``i`` starts where a single env reset with ``seed + i`` starts, with the same sensor readings)
and times each decision with :func:`time.perf_counter`.  A decision is:

* the policy's ``predict`` on the single observation ``(6,)``, with everything the policy does per
  decision and keeps between decisions (a law's mode, a learned policy's network pass, step-limit memory
  and yo-yo finisher, an MPC's plan and its re-solves);
* with measured angles (:class:`~agents.sensing.Sensing`), the estimator's share of the step as well: its
  update from the step's reading with the length law of the last action, and its estimate, the
  observation the policy is shown.

Not timed: the env's own step (the plant being simulated), the estimator's start of an episode from the
readings before t = 0 (once per episode), and the warm-up: the first ``warmup`` decisions of episode 0 are
run and thrown away before episode 0 starts again from its reset, so numba's compilation, torch's first
call, buffers resized for one env and a solver's first build are not counted.  The statistics are
the median, the 95th percentile (numpy's linear interpolation) and the maximum over the timed decisions, in
microseconds; garbage collection is left on, as it is for the policy in use.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.evaluation import Policy
from agents.sensing import STATE, Sensing
from tether_env import Scenario, TetherParams, get_scenario
from tether_env.sensing.estimated_state import history_and_reading, make_estimator
from tether_env.sensing.kalman import length_accel_law
from tether_env.sensing.sensors import observation_to_measurement

WARMUP_DECISIONS = 100
"""Decisions of episode 0 run before the timing and not counted (numba, torch's first call, buffers)."""
CLOCK = "time.perf_counter"


@dataclass(frozen=True)
class DecisionCost:
    """The timed decisions of one policy: statistics in microseconds and how they were taken."""

    median_us: float
    p95_us: float
    max_us: float
    decisions: int
    """Decisions timed (every decision of ``episodes``, or the first ``decisions`` asked for)."""
    warmup_decisions: int
    episodes: int
    """Benchmark episodes the timed decisions come from: 0 ... episodes - 1."""
    includes: list[str] = field(default_factory=list)
    """What one timed decision does, in words."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "median_us": self.median_us,
            "p95_us": self.p95_us,
            "max_us": self.max_us,
            "decisions": self.decisions,
            "warmup_decisions": self.warmup_decisions,
            "episodes": self.episodes,
            "batch": 1,
            "clock": CLOCK,
            "includes": list(self.includes),
        }


def cost_of(times_s: Sequence[float], warmup: int, episodes: int, includes: Sequence[str] = ()) -> DecisionCost:
    """The statistics of decision times (seconds); ValueError for none or a time that is not finite and > 0."""
    arr = np.asarray(times_s, dtype=np.float64)
    if arr.size == 0:
        raise ValueError("no decisions were timed")
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ValueError("a decision time is not a positive finite number (is the clock monotonic?)")
    us = arr * 1e6
    return DecisionCost(
        median_us=float(np.median(us)),
        p95_us=float(np.percentile(us, 95)),
        max_us=float(us.max()),
        decisions=int(arr.size),
        warmup_decisions=warmup,
        episodes=episodes,
        includes=list(includes),
    )


class _Decider:
    """One env's path from the env's output to the policy's action: the estimator's step (measured angles) and
    the policy's ``predict``; :meth:`decide` is what is timed."""

    def __init__(self, policy: Policy, sensing: Sensing, params: TetherParams) -> None:
        self.policy = policy
        self.params = params
        self.estimator = None
        if sensing.measured:
            assert sensing.sensor is not None  # Sensing sets one for measured angles
            self.estimator = make_estimator(sensing.estimator or "kalman", params, sensing.sensor, 1)
        self.first = np.ones(1, dtype=np.bool_)
        self.later = np.zeros(1, dtype=np.bool_)
        self.starting = True
        self.state: Any = None
        self.gain = self.offset = np.zeros(1)

    def start(self, obs: npt.NDArray[np.float32], info: dict[str, Any]) -> None:
        """A new episode (not timed: the estimator starts from the readings before t = 0)."""
        if self.estimator is not None:
            self.estimator.reset(history_and_reading(info, obs, self.params))
        self.starting = True
        self.state = None

    def decide(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The action for the env's latest output ``obs`` (1, 6) or, measured, (1, 4)."""
        if self.estimator is None:
            shown = obs[0]
        else:
            if not self.starting:
                self.estimator.update(observation_to_measurement(obs, self.params), self.gain, self.offset)
            shown = self.estimator.observation()[0]
        starts = self.first if self.starting else self.later
        action, self.state = self.policy.predict(shown, state=self.state, episode_start=starts, deterministic=True)
        if self.estimator is not None:
            self.gain, self.offset = length_accel_law(action, self.params)
        self.starting = False
        return np.asarray(action)


def decision_times(
    policy: Policy,
    *,
    seed: int,
    scenario: str | Scenario = "paper",
    params: TetherParams | None = None,
    sensing: Sensing = STATE,
    episodes: int = 1,
    decisions: int | None = None,
    warmup: int = WARMUP_DECISIONS,
    clock: Callable[[], float] = time.perf_counter,
) -> list[float]:
    """The wall-clock time (s) of every decision of ``episodes`` benchmark episodes in one env (at most
    ``decisions`` of them), after ``warmup`` untimed decisions of episode 0 (see the module doc)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if decisions is not None and decisions < 1:
        raise ValueError(f"decisions must be >= 1 or None, got {decisions}")
    if warmup < 0:
        raise ValueError(f"warmup must be >= 0, got {warmup}")
    params = params or TetherParams()
    _, env = sensing.vector_env(1, params, get_scenario(scenario))
    decider = _Decider(policy, sensing, params)
    times: list[float] = []
    limit = math.inf if decisions is None else decisions
    if warmup:
        _run_episode(env, decider, seed, warmup, None, clock)
    for i in range(episodes):
        if len(times) >= limit:
            break
        _run_episode(env, decider, seed + i, limit - len(times), times, clock)
    return times


def _run_episode(
    env: Any, decider: _Decider, seed: int, limit: float, times: list[float] | None, clock: Callable[[], float]
) -> None:
    """Up to ``limit`` decisions of the episode from ``env.reset(seed=seed)``, each timed into ``times``."""
    obs, info = env.reset(seed=seed)
    decider.start(obs, info)
    done = 0
    while done < limit:
        started = clock()
        action = decider.decide(obs)
        elapsed = clock() - started
        if times is not None:
            times.append(elapsed)
        done += 1
        obs, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float64).reshape(1, 1))
        if terminated[0] or truncated[0]:
            break


def measure_decision_cost(
    policy: Policy,
    *,
    seed: int,
    scenario: str | Scenario = "paper",
    params: TetherParams | None = None,
    sensing: Sensing = STATE,
    episodes: int = 1,
    decisions: int | None = None,
    warmup: int = WARMUP_DECISIONS,
    includes: Sequence[str] = (),
    clock: Callable[[], float] = time.perf_counter,
) -> DecisionCost:
    """The cost of one decision of ``policy``: :func:`decision_times`' statistics (``includes``: what a
    decision does, recorded with them)."""
    times = decision_times(
        policy, seed=seed, scenario=scenario, params=params, sensing=sensing, episodes=episodes,
        decisions=decisions, warmup=warmup, clock=clock,
    )  # fmt: skip
    parts = [*includes, estimator_part(sensing)] if sensing.measured else [*includes]
    return cost_of(times, warmup, episodes, parts)


def estimator_part(sensing: Sensing) -> str:
    """What a decision on measured angles adds to the policy's own work, in words."""
    return (
        f"the {sensing.estimator} estimator: its update from the step's reading and the last action's length law, "
        "and its estimate (the observation shown)"
    )


def machine() -> dict[str, Any]:
    """What "this machine" was: CPU, core count, platform, Python, and the load while it was measured."""
    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "load_average_1min": None if load is None else round(load, 2),
    }
