"""Run any policy over a seeded batch of episodes and measure it.

The metrics are defined once, here:

* **capture time**: the earliest time from which the roll and pitch
  equivalent amplitudes (``info["roll_amplitude"]``, ``info["pitch_amplitude"]``,
  from the energy metric of Eq. 12a) and the length error all stay inside the
  capture bounds (0.01 rad, 0.01 rad, 2 m by default) until the end of the
  episode.  An episode that is not inside the bounds at its end has no
  capture time.
* **success**: captured before the horizon with no termination.
* ``capture_time_orbits``: median and 90th percentile over *all* episodes,
  counting a failure as never captured (infinite), so a policy cannot look
  faster by failing the hard cases; the mean is over successful episodes.
* ``tension_violations``: episodes ended by negative tension.
* ``tether_travel_m``: total reeled distance, the sum of |delta L| (the reel length
  for the elastic tether) over the control steps (exact for a monotone stroke within a
  step), mean per episode.
* ``final_roll_amplitude``, ``final_pitch_amplitude`` (rad) and
  ``final_length_error`` (|L - L_nom|, m): at the episode's last step, median
  over episodes; ``min_tension``: the lowest tension per unit mass (N/kg) over
  all substeps of all episodes.
* ``mean_return``: the environment's (unnormalized) return, mean per episode.

Episode ``i`` of a batch with seed ``s`` starts from the initial state a
single env reset with ``seed=s + i`` draws, so every policy evaluated with the
same seed sees the same initial librations.  With measured angles
(:class:`~agents.sensing.Sensing`), the policy sees the state estimated from the
readings, and every metric is still taken on the true state (the env's ``info``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from agents.sensing import STATE, Sensing
from tether_env import CaptureTracker, RewardConfig, Scenario, TetherParams, get_scenario
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude


class Policy(Protocol):
    """Anything with Stable-Baselines3's prediction interface."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


TRACE_KEYS = ("time", "theta", "phi", "length", "tension", "action", "length_accel")


@dataclass
class EpisodeRecord:
    """Outcome of one episode."""

    index: int
    """Position in the batch; the env was seeded with ``seed + index``."""
    initial_state: dict[str, float]
    """Initial physical state (SI units)."""
    initial_roll_amplitude: float
    """Equivalent roll amplitude at the start (rad)."""
    initial_pitch_amplitude: float
    """Equivalent pitch amplitude at the start (rad)."""
    success: bool
    capture_time_orbits: float | None
    """None when not captured."""
    termination_reason: str
    """'' when the episode reached the horizon."""
    steps: int
    min_tension: float
    """Lowest tension per unit mass over the episode (N/kg)."""
    final_roll_amplitude: float
    final_pitch_amplitude: float
    final_length_error: float
    tether_travel_m: float
    episode_return: float = 0.0
    """Sum of the environment's rewards over the episode."""

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class EvaluationResult:
    """Per-episode records, the aggregate metrics and one recorded trajectory."""

    policy: str
    scenario: str
    seed: int
    episodes: list[EpisodeRecord]
    orbit_period: float
    trace: dict[str, npt.NDArray[np.float64]] = field(default_factory=dict)
    trace_index: int = 0

    def summary(self) -> dict[str, Any]:
        return summarize(self.episodes)

    def to_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "scenario": self.scenario,
            "seed": self.seed,
            **self.summary(),
            "episodes": [e.to_dict() for e in self.episodes],
        }


def _quantiles(values: list[float]) -> dict[str, float | None]:
    # "inverted_cdf" picks an observed value, so an infinite (failed) episode never
    # enters an interpolation: the statistic is either a real capture time or None.
    arr = np.asarray(values, dtype=np.float64)
    return {
        "median": _finite_or_none(float(np.quantile(arr, 0.5, method="inverted_cdf"))) if values else None,
        "p90": _finite_or_none(float(np.quantile(arr, 0.9, method="inverted_cdf"))) if values else None,
    }


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def summarize(episodes: list[EpisodeRecord]) -> dict[str, Any]:
    """The aggregate metrics of ``results.json`` (see the module docstring)."""
    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes to summarize")
    captures = [
        e.capture_time_orbits if e.success and e.capture_time_orbits is not None else math.inf for e in episodes
    ]
    successes = [c for c in captures if math.isfinite(c)]
    stats = _quantiles(captures)
    reasons: dict[str, int] = {}
    for e in episodes:
        if e.termination_reason:
            reasons[e.termination_reason] = reasons.get(e.termination_reason, 0) + 1
    return {
        "n_episodes": n,
        "success_rate": len(successes) / n,
        "capture_time_orbits": {
            "median": stats["median"],
            "p90": stats["p90"],
            "mean": float(np.mean(successes)) if successes else None,
        },
        "tension_violations": reasons.get("tension", 0),
        "terminations": reasons,
        "min_tension": float(min(e.min_tension for e in episodes)),
        "final_roll_amplitude": float(np.median([e.final_roll_amplitude for e in episodes])),
        "final_pitch_amplitude": float(np.median([e.final_pitch_amplitude for e in episodes])),
        "final_length_error": float(np.median([abs(e.final_length_error) for e in episodes])),
        "tether_travel_m": float(np.mean([e.tether_travel_m for e in episodes])),
        "mean_return": float(np.mean([e.episode_return for e in episodes])),
    }


def evaluate_policy(
    policy: Policy,
    *,
    n_episodes: int,
    seed: int,
    scenario: str | Scenario = "paper",
    params: TetherParams | None = None,
    reward: RewardConfig | None = None,
    policy_name: str = "policy",
    batch_size: int = 1000,
    trace_index: int = 0,
    progress: Callable[[int], None] | None = None,
    sensing: Sensing = STATE,
) -> EvaluationResult:
    """Run ``n_episodes`` episodes of ``policy`` in batches of the vector env.

    ``sensing``: what the policy is shown (default: the exact state); sub-env ``i``'s sensor
    is seeded from ``seed + i`` like its initial state, so every policy and every estimator
    gets the same readings of the same episodes.

    ``progress`` is called with the number of control steps done in each
    batch step (for a progress bar).  Interrupting (Ctrl-C) raises
    :class:`PartialEvaluation` carrying the episodes finished so far.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    scen = get_scenario(scenario)
    params = params or TetherParams()
    episodes: list[EpisodeRecord] = []
    trace: dict[str, npt.NDArray[np.float64]] = {}
    try:
        for start in range(0, n_episodes, batch_size):
            count = min(batch_size, n_episodes - start)
            want_trace = start <= trace_index < start + count
            batch, batch_trace = _run_batch(
                policy,
                count=count,
                seed=seed + start,
                index_offset=start,
                scenario=scen,
                params=params,
                reward=reward,
                trace_at=trace_index - start if want_trace else None,
                progress=progress,
                sensing=sensing,
            )
            episodes.extend(batch)
            if want_trace:
                trace = batch_trace
    except KeyboardInterrupt:
        raise PartialEvaluation(
            EvaluationResult(policy_name, scen.name, seed, episodes, params.orbit_period, trace, trace_index)
        ) from None
    return EvaluationResult(policy_name, scen.name, seed, episodes, params.orbit_period, trace, trace_index)


class PartialEvaluation(KeyboardInterrupt):
    """Raised on Ctrl-C during an evaluation; ``.result`` holds the finished episodes."""

    def __init__(self, result: EvaluationResult) -> None:
        super().__init__("evaluation interrupted")
        self.result = result


def _run_batch(
    policy: Policy,
    *,
    count: int,
    seed: int,
    index_offset: int,
    scenario: Scenario,
    params: TetherParams,
    reward: RewardConfig | None,
    trace_at: int | None,
    progress: Callable[[int], None] | None,
    sensing: Sensing,
) -> tuple[list[EpisodeRecord], dict[str, npt.NDArray[np.float64]]]:
    env, base = sensing.vector_env(count, params, scenario, reward)
    obs, info = env.reset(seed=seed)
    initial = base.state
    tracker = CaptureTracker(info["captured"])
    outcome = _Outcome(count, info, _reeled_length(initial))
    trace_rows: list[list[float]] = []
    if trace_at is not None:
        trace_rows.append([0.0, initial.theta[trace_at], initial.phi[trace_at], initial.length[trace_at],
                           info["tension"][trace_at], 0.0, 0.0])  # fmt: skip
    episode_start = np.ones(count, dtype=np.bool_)
    state: Any = None
    for k in range(1, base.max_episode_steps + 1):
        actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start = np.zeros(count, dtype=np.bool_)
        actions = np.asarray(actions, dtype=np.float64).reshape(count, 1)
        obs, reward_k, terminated, truncated, info = env.step(actions)
        # A held capture (TetherParams.capture_hold_orbits) ends an episode as a success, not a failure.
        limit = terminated & (info["termination_reason"] != "captured")
        live = tracker.update(k, info["captured"], limit, truncated | (terminated & ~limit))
        s = base.state
        outcome.record(live, reward_k, limit, info, _reeled_length(s))
        if trace_at is not None and live[trace_at]:
            i = trace_at
            trace_rows.append([info["time"][i], s.theta[i], s.phi[i], s.length[i], info["tension"][i],
                               float(actions[i, 0]), info["length_accel"][i]])  # fmt: skip
        if progress is not None:
            progress(int(live.sum()))
        if not tracker.running.any():
            break
    records = outcome.records(tracker, initial, index_offset, params)
    trace: dict[str, npt.NDArray[np.float64]] = {}
    if trace_rows:
        arr = np.asarray(trace_rows, dtype=np.float64)
        trace = {key: arr[:, j] for j, key in enumerate(TRACE_KEYS)}
    return records, trace


def _reeled_length(state: Any) -> npt.NDArray[np.float64]:
    """The tether length the reel has paid out: L for the rigid tether, the reel length l for the elastic one."""
    return np.asarray(getattr(state, "reel_length", state.length))


class _Outcome:
    """Per-episode tallies of a batch run: return, lowest tension, tether travel, final amplitudes."""

    def __init__(self, count: int, info: dict[str, Any], length: npt.NDArray[np.float64]) -> None:
        self.returns = np.zeros(count)
        self.min_tension = info["tension"].copy()
        self.travel = np.zeros(count)
        self.reasons = np.full(count, "", dtype=object)
        self.final_roll = info["roll_amplitude"].copy()
        self.final_pitch = info["pitch_amplitude"].copy()
        self.final_length = info["length_error"].copy()
        self.length_prev = length.copy()

    def record(
        self,
        live: npt.NDArray[np.bool_],
        reward: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        info: dict[str, Any],
        length: npt.NDArray[np.float64],
    ) -> None:
        self.returns[live] += reward[live]
        self.min_tension[live] = np.minimum(self.min_tension[live], info["tension"][live])
        self.travel[live] += np.abs(length[live] - self.length_prev[live])
        self.length_prev = length.copy()
        self.final_roll[live] = info["roll_amplitude"][live]
        self.final_pitch[live] = info["pitch_amplitude"][live]
        self.final_length[live] = info["length_error"][live]
        self.reasons[live & terminated] = info["termination_reason"][live & terminated]

    def records(
        self, tracker: CaptureTracker, initial: Any, index_offset: int, params: TetherParams
    ) -> list[EpisodeRecord]:
        omega = params.orbit_rate
        dt_orbits = params.control_interval / params.orbit_period
        capture = tracker.capture_steps() * dt_orbits
        success = tracker.success
        out = []
        for i in range(len(self.returns)):
            state0 = {name: float(getattr(initial, name)[i]) for name in initial._fields}
            out.append(
                EpisodeRecord(
                    index=index_offset + i,
                    initial_state=state0,
                    initial_roll_amplitude=float(roll_amplitude(state0["phi"], state0["phi_dot"], omega)),
                    initial_pitch_amplitude=float(pitch_amplitude(state0["theta"], state0["theta_dot"], omega)),
                    success=bool(success[i]),
                    capture_time_orbits=float(capture[i]) if success[i] else None,
                    termination_reason=str(self.reasons[i]),
                    steps=int(tracker.steps[i]),
                    min_tension=float(self.min_tension[i]),
                    final_roll_amplitude=float(self.final_roll[i]),
                    final_pitch_amplitude=float(self.final_pitch[i]),
                    final_length_error=float(self.final_length[i]),
                    tether_travel_m=float(self.travel[i]),
                    episode_return=float(self.returns[i]),
                )
            )
        return out
