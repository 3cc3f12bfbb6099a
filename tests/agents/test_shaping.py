"""Potential-based shaping in the SB3 adapter telescopes and leaves the env's returns alone."""

from __future__ import annotations

import numpy as np
import pytest

from agents.sb3_vec_env import TetherSB3VecEnv


def test_shaping_telescopes_to_the_potential_difference() -> None:
    plain = TetherSB3VecEnv(3, action_map="safe_symmetric")
    shaped = TetherSB3VecEnv(3, action_map="safe_symmetric", shaping=50.0, gamma=1.0)
    for venv in (plain, shaped):
        venv.seed(11)
    plain.reset()
    shaped.reset()
    start = shaped._potential.copy()
    rng = np.random.default_rng(0)
    total_plain = np.zeros(3)
    total_shaped = np.zeros(3)
    for _ in range(200):
        actions = rng.uniform(-1, 1, size=(3, 1))
        plain.step_async(actions)
        shaped.step_async(actions)
        _, r_plain, d_plain, _ = plain.step_wait()
        _, r_shaped, d_shaped, infos = shaped.step_wait()
        assert not d_plain.any() and not d_shaped.any()
        total_plain += r_plain
        total_shaped += r_shaped
    # gamma = 1: the shaping terms sum to Phi(s_T) - Phi(s_0); the potential is <= 0 and not trivial.
    end = shaped.potential({k: np.array([i[k] for i in infos]) for k in infos[0]})
    assert np.all(start < 0) and np.all(end < 0)
    assert total_shaped - total_plain == pytest.approx(end - start, rel=1e-4, abs=1e-4)


def test_episode_records_keep_the_env_return() -> None:
    plain = TetherSB3VecEnv(2, action_map="direct")
    shaped = TetherSB3VecEnv(2, action_map="direct", shaping=20.0, gamma=0.999)
    records = []
    for venv in (plain, shaped):
        venv.seed(5)
        venv.reset()
        for _ in range(30):  # full brake ends both episodes at the length stop
            _, _, dones, infos = venv.step(np.full((2, 1), -1.0))
            if dones.all():
                records.append([i["episode"]["r"] for i in infos])
                break
    assert len(records) == 2
    assert records[0] == pytest.approx(records[1])


@pytest.mark.parametrize("kwargs", [{"shaping": -1.0}, {"shaping": float("nan")}, {"gamma": 0.0}])
def test_bad_shaping_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        TetherSB3VecEnv(1, **kwargs)
