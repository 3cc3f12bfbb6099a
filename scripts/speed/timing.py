"""What the speed scripts share: one thread per numerical library, one core, interleaved trials.

Import it first in a script run as ``python scripts/NAME.py`` (its folder is then on the path): on
import it keeps numpy and numba single-threaded, which only works before they load.
"""

from __future__ import annotations

import os
import statistics
from collections.abc import Callable

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def pin_to_one_core() -> str:
    """Pin this process to the last CPU it may use; says what it did."""
    if hasattr(os, "sched_setaffinity"):
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[-1]})
        return f"pinned to CPU {cpus[-1]} of {len(cpus)}"
    return "not pinned (no sched_setaffinity)"


def interleaved(methods: dict[str, Callable[[], float]], trials: int) -> dict[str, float]:
    """Run each method's trial in turn (rotating the order), ``trials`` times; the median per method, so that
    machine noise falls on every method alike and ratios between them hold."""
    results: dict[str, list[float]] = {name: [] for name in methods}
    names = list(methods)
    for t in range(trials):
        for name in names[t % len(names) :] + names[: t % len(names)]:
            results[name].append(methods[name]())
    return {name: statistics.median(values) for name, values in results.items()}
