"""agents.evaluation: the metric definitions on episodes whose outcome is known."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from agents.evaluation import EpisodeRecord, PartialEvaluation, evaluate_policy, summarize
from tether_env import Scenario, TetherParams

SHORT = TetherParams(horizon_orbits=0.1)  # 65 steps


class Constant:
    """Always the same normalized action."""

    def __init__(self, value: float) -> None:
        self.value = value
        self.calls = 0

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        self.calls += 1
        return np.full((observation.shape[0], 1), self.value, dtype=np.float32), state


CALM = Scenario(name="calm", roll_amplitude_max=0.0, pitch_amplitude_max=0.0, length_min=1000.0, length_max=1000.0)
WILD = Scenario(name="wild", roll_amplitude_min=0.1, roll_amplitude_max=0.2, pitch_amplitude_max=0.1)


def test_captured_from_the_start_is_a_success_at_time_zero() -> None:
    result = evaluate_policy(Constant(0.0), n_episodes=3, seed=0, scenario=CALM, params=SHORT)
    s = result.summary()
    assert s["success_rate"] == 1.0
    assert s["capture_time_orbits"] == {"median": 0.0, "p90": 0.0, "mean": 0.0}
    assert s["tension_violations"] == 0 and s["terminations"] == {}
    assert s["tether_travel_m"] == 0.0
    assert all(e.steps == SHORT.max_episode_steps for e in result.episodes)


def test_free_libration_is_never_captured() -> None:
    result = evaluate_policy(Constant(0.0), n_episodes=4, seed=0, scenario=WILD, params=SHORT)
    s = result.summary()
    assert s["success_rate"] == 0.0
    assert s["capture_time_orbits"] == {"median": None, "p90": None, "mean": None}
    assert s["final_roll_amplitude"] >= 0.1 * 0.99  # free libration keeps its amplitude


def test_termination_is_a_failure_with_its_reason() -> None:
    # A full brake from 1,000 m reaches the 500 m stop after 100 s (10 steps); it ends in step 11.
    result = evaluate_policy(Constant(-1.0), n_episodes=2, seed=0, scenario=CALM, params=SHORT)
    for e in result.episodes:
        assert not e.success and e.capture_time_orbits is None
        assert e.termination_reason == "length"
        assert e.steps == 11
        assert e.tether_travel_m == pytest.approx(500.0, rel=0.03)
        assert e.episode_return < -SHORT.max_episode_steps + 10  # the termination charge
    assert result.summary()["terminations"] == {"length": 2}


def test_same_seed_same_initial_conditions_in_any_batching() -> None:
    a = evaluate_policy(Constant(0.0), n_episodes=5, seed=7, params=SHORT, batch_size=2)
    b = evaluate_policy(Constant(0.3), n_episodes=5, seed=7, params=SHORT, batch_size=5)
    assert [e.initial_state for e in a.episodes] == [e.initial_state for e in b.episodes]
    assert [e.index for e in a.episodes] == list(range(5))
    c = evaluate_policy(Constant(0.0), n_episodes=5, seed=8, params=SHORT)
    assert [e.initial_state for e in c.episodes] != [e.initial_state for e in a.episodes]


def test_trace_of_the_chosen_episode() -> None:
    result = evaluate_policy(Constant(0.2), n_episodes=3, seed=0, params=SHORT, trace_index=2, batch_size=2)
    assert result.trace_index == 2
    assert len(result.trace["time"]) == SHORT.max_episode_steps + 1
    assert result.trace["length"][0] == pytest.approx(result.episodes[2].initial_state["length"])
    assert np.all(result.trace["action"][1:] == np.float32(0.2))


def _record(i: int, success: bool, capture: float | None, reason: str = "") -> EpisodeRecord:
    return EpisodeRecord(
        index=i, initial_state={}, initial_roll_amplitude=0.1, initial_pitch_amplitude=0.05, success=success,
        capture_time_orbits=capture, termination_reason=reason, steps=10, min_tension=0.001 * (i + 1),
        final_roll_amplitude=0.01, final_pitch_amplitude=0.02, final_length_error=-3.0 * i, tether_travel_m=10.0 * i,
        episode_return=-float(i),
    )  # fmt: skip


def test_summary_counts_failures_as_never_captured() -> None:
    records = [_record(0, True, 1.0), _record(1, True, 3.0), _record(2, False, None), _record(3, False, None),
               _record(4, False, None, "tension")]  # fmt: skip
    s = summarize(records)
    assert s["success_rate"] == 0.4
    assert s["capture_time_orbits"]["median"] is None  # 3 of 5 never captured
    assert s["capture_time_orbits"]["mean"] == 2.0  # over successes
    assert s["tension_violations"] == 1 and s["terminations"] == {"tension": 1}
    assert s["min_tension"] == pytest.approx(0.001)
    assert s["final_length_error"] == 6.0  # median of |error|
    assert s["tether_travel_m"] == 20.0 and s["mean_return"] == -2.0
    s = summarize(records[:3])
    assert s["capture_time_orbits"]["median"] == 3.0 and s["capture_time_orbits"]["p90"] is None


def test_summary_of_nothing_raises() -> None:
    with pytest.raises(ValueError):
        summarize([])


def test_ctrl_c_returns_the_finished_batches() -> None:
    class Interrupting(Constant):
        def predict(self, observation: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, Any]:  # type: ignore[override]
            if self.calls == SHORT.max_episode_steps + 3:  # inside the second batch
                raise KeyboardInterrupt
            return super().predict(observation, **kwargs)

    with pytest.raises(PartialEvaluation) as info:
        evaluate_policy(Interrupting(0.0), n_episodes=4, seed=0, params=SHORT, batch_size=2)
    partial = info.value.result
    assert [e.index for e in partial.episodes] == [0, 1]
    assert isinstance(info.value, KeyboardInterrupt)


def test_bad_episode_count() -> None:
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_policy(Constant(0.0), n_episodes=0, seed=0)
    assert math.isfinite(1.0)
