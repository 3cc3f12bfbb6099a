"""The seeds report's statistics against rliable's own definitions."""

from __future__ import annotations

import numpy as np
import pytest

from agents.learning.seeds_report import probability_of_improvement


@pytest.mark.parametrize("shape", [(5, 1, 40), (3, 4, 7)])
def test_probability_of_improvement_equals_rliables(shape: tuple[int, int, int]) -> None:
    from rliable import metrics

    n, m, tasks = shape
    rng = np.random.default_rng(1)
    x = rng.integers(0, 6, size=(n, tasks)).astype(float)  # small integers: many ties, which count one half
    y = rng.integers(0, 6, size=(m, tasks)).astype(float)
    assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)


def test_probability_of_improvement_extremes() -> None:
    x = np.full((2, 3), 2.0)
    assert probability_of_improvement(x, x - 1.0) == 1.0
    assert probability_of_improvement(x, x + 1.0) == 0.0
    assert probability_of_improvement(x, x) == 0.5
