#!/usr/bin/env python
"""Speed of the libration state estimator on the vector env.

Measured side by side in one process (trials interleaved, medians), at N = 1,000 sub-envs
on one core, each figure in microseconds per vector step of the env as a user builds it:

* ``state env``: ``TetherLibrationVectorEnv(N)``, the exact state observation;
* ``measured env``: ``observation_mode="measured"`` (1e-3 rad angle noise): the env plus its
  sensor sampling and the measured observation, the bare measured step;
* ``EstimatedState(kalman)``, ``EstimatedState(difference)``: that env wrapped in
  :func:`tether_env.EstimatedState` (the length law of the forwarded action, the readings back to
  SI units, the estimator update and the estimated state observation);
* ``kalman update alone``: the filter's update on recorded readings.

It prints the ratio wrapped / bare measured step (target <= 2.0) and the other ratios.

Run: ``python scripts/speed/bench_estimator_speed.py`` (about a minute; ``--quick`` for a smoke run).
"""

from __future__ import annotations

from timing import interleaved, pin_to_one_core  # first: single-threaded numpy and numba

# isort: split
import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from tether_env import EstimatedState, SensorParams, TetherLibrationVectorEnv
from tether_env.params import TetherParams
from tether_env.sensing.kalman import LibrationFilter

TARGET_RATIO = 2.0
SENSOR = SensorParams(angle_noise_std=1e-3)


def stepper(env: Any, actions: np.ndarray) -> Callable[[], float]:
    """Microseconds per ``env.step`` over the action block, from a fresh reset each trial."""

    def trial() -> float:
        env.reset(seed=0)
        start = time.perf_counter_ns()
        for a in actions:
            env.step(a)
        return (time.perf_counter_ns() - start) / len(actions) / 1e3

    return trial


def filter_only(n: int, model: str, steps: int) -> Callable[[], float]:
    """Microseconds per estimator update alone, on recorded measurements."""
    params, sensor_params = TetherParams(), SENSOR
    rng = np.random.default_rng(0)
    base = np.tile([0.05, -0.1, 1000.0, 0.0], (n, 1))
    readings = base + 1e-3 * rng.standard_normal((steps, n, 4)) * [1, 1, 0, 0]
    gain, offset = np.zeros(n), np.zeros(n)
    filt = LibrationFilter(params, sensor_params, n, model=model)

    def trial() -> float:
        filt.reset(readings[0])
        start = time.perf_counter_ns()
        for z in readings:
            filt.update(z, gain, offset)
        return (time.perf_counter_ns() - start) / steps / 1e3

    return trial


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=15)
    parser.add_argument("--steps", type=int, default=100, help="vector steps per trial")
    parser.add_argument("--envs", type=int, default=1000)
    parser.add_argument("--quick", action="store_true", help="a smoke run: 3 trials of 20 steps")
    args = parser.parse_args(argv)
    if args.quick:
        args.trials, args.steps = 3, 20
    pinned = pin_to_one_core()
    n = args.envs
    # small random commands keep every sub-env librating inside its limits for the whole trial
    actions = np.random.default_rng(1).uniform(-0.001, 0.05, (args.steps, n, 1)).astype(np.float32)

    def measured() -> TetherLibrationVectorEnv:
        return TetherLibrationVectorEnv(n, observation_mode="measured", sensor=SENSOR)

    methods: dict[str, Callable[[], float]] = {
        "state env": stepper(TetherLibrationVectorEnv(n), actions),
        "measured env": stepper(measured(), actions),
        "EstimatedState(kalman)": stepper(EstimatedState(measured(), "kalman"), actions),
        "EstimatedState(difference)": stepper(EstimatedState(measured(), "difference"), actions),
        "kalman update alone": filter_only(n, "extended", args.steps),
    }
    for method in methods.values():
        method()  # warm up: JIT compile or cache load
    t = interleaved(methods, args.trials)

    print(f"# estimator speed, N = {n:,} sub-envs, {pinned}, {args.trials} interleaved trials of {args.steps} steps")
    for name, value in t.items():
        print(f"    {name:<28} {value:9.1f} us per vector step")
    bare = t["measured env"]
    for kind in ("kalman", "difference"):
        ratio = t[f"EstimatedState({kind})"] / bare
        verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
        print(f"    wrapped / bare measured step, {kind:<10}: {ratio:.2f}  ({verdict} the target <= {TARGET_RATIO})")
    print(f"    wrapped (kalman) / state-mode env step   : {t['EstimatedState(kalman)'] / t['state env']:.2f}")
    print(f"    measured / state-mode env step           : {bare / t['state env']:.2f}")
    print(f"    kalman update alone / state-mode step    : {t['kalman update alone'] / t['state env']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
