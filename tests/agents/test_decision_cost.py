"""The cost of one decision (agents.decision_cost): what is timed, on which states, and its statistics."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

from agents.decision_cost import DecisionCost, cost_of, decision_times, machine, measure_decision_cost
from agents.sensing import Sensing
from baselines import YoYoPolicy, ZeroPolicy
from tether_env import SensorParams, TetherLibrationVectorEnv, TetherParams
from tether_env.sensing.kalman import LibrationFilter

PARAMS = TetherParams(horizon_orbits=0.1)  # 65 control steps per episode
STEPS = PARAMS.max_episode_steps
MEASURED = Sensing("measured", SensorParams(angle_noise_std=1e-3))
SEED = 10_000


class FakeClock:
    """A clock that moves only when told to: each decision's time is what the timed code added."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class CostlyPolicy:
    """Zero control whose predict costs ``cost_s`` on the fake clock, counting its calls and what it was shown."""

    def __init__(self, clock: FakeClock, cost_s: float) -> None:
        self.clock, self.cost_s = clock, cost_s
        self.inner = ZeroPolicy(PARAMS)
        self.calls = 0
        self.seen: list[np.ndarray] = []
        self.starts: list[bool] = []

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> Any:
        self.calls += 1
        self.clock.now += self.cost_s
        self.seen.append(np.array(observation))
        self.starts.append(bool(np.asarray(episode_start)[0]))
        return self.inner.predict(observation, state, episode_start, deterministic)


def test_each_decision_is_timed_with_the_clock_and_the_warmup_is_not() -> None:
    clock = FakeClock()
    policy = CostlyPolicy(clock, 7e-6)
    cost = measure_decision_cost(policy, seed=SEED, params=PARAMS, warmup=5, clock=clock, includes=["predict"])
    assert policy.calls == 5 + STEPS  # the warm-up, then every decision of episode 0
    assert cost.decisions == STEPS and cost.warmup_decisions == 5 and cost.episodes == 1
    assert cost.median_us == pytest.approx(7.0) and cost.p95_us == pytest.approx(7.0)
    assert cost.max_us == pytest.approx(7.0)
    # Episode 0 restarts after the warm-up: the first timed decision is an episode start again.
    assert policy.starts[:6] == [True, False, False, False, False, True] and not any(policy.starts[6:])
    assert cost.includes == ["predict"]


def test_the_env_step_is_not_timed(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = FakeClock()
    real_step = TetherLibrationVectorEnv.step

    def slow_step(self: Any, actions: Any) -> Any:
        clock.now += 1.0  # a plant step of a second, outside the decision
        return real_step(self, actions)

    monkeypatch.setattr(TetherLibrationVectorEnv, "step", slow_step)
    times = decision_times(CostlyPolicy(clock, 3e-6), seed=SEED, params=PARAMS, warmup=0, clock=clock)
    assert len(times) == STEPS and times == pytest.approx([3e-6] * STEPS)


def test_the_estimator_update_is_part_of_a_measured_decision(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = FakeClock()
    real_update = LibrationFilter.update

    def costly_update(self: Any, *args: Any, **kwargs: Any) -> Any:
        clock.now += 2e-6
        return real_update(self, *args, **kwargs)

    monkeypatch.setattr(LibrationFilter, "update", costly_update)
    times = decision_times(CostlyPolicy(clock, 3e-6), seed=SEED, params=PARAMS, sensing=MEASURED, warmup=0,
                           clock=clock, episodes=2)  # fmt: skip
    # The first decision of an episode is shown the filter's start (untimed); every later one its update too.
    assert times == pytest.approx(([3e-6] + [5e-6] * (STEPS - 1)) * 2)
    cost = measure_decision_cost(
        CostlyPolicy(clock, 3e-6), seed=SEED, params=PARAMS, sensing=MEASURED, warmup=0, clock=clock, episodes=2
    )
    assert cost.decisions == 2 * STEPS and cost.median_us == pytest.approx(5.0)
    assert any("kalman estimator" in part for part in cost.includes)


def test_a_measured_policy_is_shown_what_the_benchmark_shows_it() -> None:
    """The timed path (the env's readings through the policy's own filter) gives the observations of the
    benchmark's path (the vector env through EstimatedState) for episode 0, reading for reading."""
    clock = FakeClock()
    timed = CostlyPolicy(clock, 1e-6)
    timed.inner = YoYoPolicy(PARAMS)
    decision_times(timed, seed=SEED, params=PARAMS, sensing=MEASURED, warmup=0, clock=clock)
    env, _ = MEASURED.vector_env(1, PARAMS)
    obs, _ = env.reset(seed=SEED)
    law = YoYoPolicy(PARAMS)
    shown = []
    start = np.ones(1, dtype=np.bool_)
    for _ in range(STEPS):
        shown.append(obs[0].copy())
        action, _ = law.predict(obs, episode_start=start)
        start = np.zeros(1, dtype=np.bool_)
        obs, _, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float64).reshape(1, 1))
        if terminated[0] or truncated[0]:
            break
    assert len(timed.seen) == len(shown)
    np.testing.assert_array_equal(np.array(timed.seen), np.array(shown))


def test_the_decisions_limit_and_the_next_episodes() -> None:
    clock = FakeClock()
    policy = CostlyPolicy(clock, 1e-6)
    assert len(decision_times(policy, seed=SEED, params=PARAMS, warmup=0, clock=clock, decisions=3)) == 3
    policy = CostlyPolicy(clock, 1e-6)
    times = decision_times(policy, seed=SEED, params=PARAMS, warmup=0, clock=clock, episodes=3, decisions=STEPS + 2)
    assert len(times) == STEPS + 2 and policy.starts.count(True) == 2


def test_real_clock_sees_a_known_sleep() -> None:
    """With the real clock a decision is at least the policy's own sleep (a lower bound, never a time limit)."""

    class Sleeper(ZeroPolicy):
        def act(self, *args: Any) -> Any:
            time.sleep(0.002)
            return super().act(*args)

    cost = measure_decision_cost(Sleeper(PARAMS), seed=SEED, params=PARAMS, warmup=1, decisions=5)
    assert cost.decisions == 5 and cost.median_us >= 2000.0 and cost.max_us >= cost.p95_us >= cost.median_us


def test_a_real_law_has_positive_finite_costs() -> None:
    cost = measure_decision_cost(YoYoPolicy(PARAMS), seed=SEED, params=PARAMS, warmup=3)
    values = [cost.median_us, cost.p95_us, cost.max_us]
    assert all(math.isfinite(v) and v > 0 for v in values) and values == sorted(values)
    data = cost.to_dict()
    assert data["batch"] == 1 and data["clock"] == "time.perf_counter" and data["decisions"] == STEPS


def test_statistics_of_known_times() -> None:
    cost = cost_of([1e-6 * k for k in range(1, 101)], warmup=0, episodes=1)
    assert cost == DecisionCost(50.5, pytest.approx(95.05), pytest.approx(100.0), 100, 0, 1, [])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"episodes": 0}, "episodes must be >= 1"),
        ({"decisions": 0}, "decisions must be >= 1"),
        ({"warmup": -1}, "warmup must be >= 0"),
    ],
)
def test_bad_sizes_are_one_value_error(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message) as info:
        decision_times(ZeroPolicy(PARAMS), seed=SEED, params=PARAMS, **kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("times", [[], [1e-6, 0.0], [float("nan")], [-1e-6]])
def test_no_or_impossible_times_are_refused(times: list[float]) -> None:
    with pytest.raises(ValueError, match=r"no decisions|not a positive finite"):
        cost_of(times, warmup=0, episodes=1)


def test_machine_says_what_ran() -> None:
    info = machine()
    assert info["cpu"] and info["cpu_count"] >= 1 and info["python"].count(".") == 2
