"""agents.sensing: what a policy is shown, through evaluation, and a model's record of it."""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from agents.errors import UserError
from agents.evaluation import evaluate_policy
from agents.learning.policies import MODELS_DIR, SHIPPED_MODELS, load_policy
from agents.sensing import STATE, Sensing
from tether_env import SensorParams, TetherParams

#: Benchmark episodes 5 and 6 (seeds 10,005 and 10,006): the yo-yo law captures them in 3.9 and 4.8 orbits, the
#: shipped PPO in 3.3 and 2.5; horizons of 5.5 and 4 orbits hold them.
SEED = 10_005
SHORT = {name: dataclasses.replace(TetherParams(), horizon_orbits=h) for name, h in (("yoyo", 5.5), ("ppo", 4.0))}


@pytest.fixture(autouse=True)
def _one_torch_thread() -> Iterator[None]:
    """The shipped MLP on a few rows: more torch threads only contend (10x slower on the 2-core machine)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_sensing_is_validated_in_one_line() -> None:
    for kwargs, message in (
        ({"observation_mode": "noisy"}, "observation_mode must be one of"),
        ({"sensor": SensorParams()}, "need observation_mode 'measured'"),
        ({"estimator": "kalman"}, "need observation_mode 'measured'"),
        ({"observation_mode": "measured", "estimator": "magic"}, "estimator must be one of"),
        ({"observation_mode": "measured", "sensor": {"angle_noise_std": 1}}, "sensor must be a tether_env"),
    ):
        with pytest.raises(ValueError, match=message) as err:
            Sensing(**kwargs)  # type: ignore[arg-type]
        assert "\n" not in str(err.value)
    measured = Sensing("measured")
    assert measured.sensor == SensorParams() and measured.estimator == "kalman"


def test_description_round_trip_label_and_differences() -> None:
    s = Sensing("measured", SensorParams(angle_noise_std=1e-3, length_noise_std=0.1), "kalman")
    assert Sensing.from_description(json.loads(json.dumps(s.describe()))) == s
    assert Sensing.from_description({}) == STATE  # a model from before the measured observation
    assert s.label() == "kalman, angle noise 0.001 rad, length_noise_std 0.1"
    other = Sensing("measured", SensorParams(angle_noise_std=3e-3), "difference")
    notes = s.differences(other)
    assert notes[0] == "estimator='kalman' (this run: 'difference')"
    assert any(n.startswith("sensor angle_noise_std=0.001") for n in notes)
    assert any(n.startswith("sensor length_noise_std=0.1") for n in notes)


@pytest.mark.parametrize("name", ["yoyo", "ppo"])
def test_through_the_filter_at_zero_noise_a_policy_flies_its_exact_state_episodes(name: str) -> None:
    """At zero noise (and the 300-s history) the estimated state is the true one to the float32 rounding:
    the same outcome in each episode, capture times within 0.05 orbit; at 1e-3 rad every episode still captures
    (the yo-yo law's discrete events can move by a roll half-cycle: one of these takes 5.1 orbits, not 3.9)."""
    runs = {}
    for label, sensing in (
        ("exact", STATE),
        ("zero noise", Sensing("measured", SensorParams(), "kalman")),
        ("1e-3", Sensing("measured", SensorParams(angle_noise_std=1e-3), "kalman")),
    ):
        policy = load_policy(name, SHORT[name], sensing)
        runs[label] = evaluate_policy(policy, n_episodes=2, seed=SEED, params=SHORT[name], sensing=sensing).episodes
    for exact, zero, noisy in zip(runs["exact"], runs["zero noise"], runs["1e-3"], strict=True):
        assert exact.success and zero.success and noisy.success
        assert exact.initial_state == zero.initial_state == noisy.initial_state
        assert abs(zero.capture_time_orbits - exact.capture_time_orbits) < 0.05


def test_the_difference_estimator_collapses_where_the_filter_holds() -> None:
    sensing = Sensing("measured", SensorParams(angle_noise_std=1e-3), "difference")
    params = SHORT["yoyo"]
    episodes = evaluate_policy(load_policy("yoyo", params, sensing), n_episodes=2, seed=SEED, params=params,
                               sensing=sensing).episodes  # fmt: skip
    assert not any(e.success for e in episodes)


def test_a_model_trained_on_measurements_is_refused_the_exact_state(tmp_path: Path) -> None:
    model = tmp_path / "measured_model"
    shutil.copytree(MODELS_DIR / SHIPPED_MODELS["ppo"], model)
    meta = json.loads((model / "model.json").read_text())
    trained = Sensing("measured", SensorParams(angle_noise_std=1e-3), "kalman")
    (model / "model.json").write_text(json.dumps({**meta, **trained.describe()}))
    with pytest.raises(UserError, match="trained on measured angles") as err:
        load_policy(model, TetherParams())
    assert "--observation measured" in str(err.value) and "\n" not in str(err.value)
    policy = load_policy(model, TetherParams(), trained)  # its own sensing: no notes
    assert policy.notes == []
    other = load_policy(model, TetherParams(), Sensing("measured", SensorParams(angle_noise_std=3e-3), "kalman"))
    assert other.notes == ["sensor angle_noise_std=0.001 (this run: 0.003)"]
    # The shipped model (exact state) runs on measured angles through an estimator: the estimator's purpose.
    assert load_policy("ppo", TetherParams(), trained).notes == []
