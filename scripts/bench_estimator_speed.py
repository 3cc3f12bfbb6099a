#!/usr/bin/env python
"""Speed of the libration state estimator on the vector env (issue 9).

Measured side by side in one process (trials interleaved, medians), at N = 1,000 sub-envs
on one core, each figure in microseconds per vector step:

* ``env``: the native vector env's ``step()`` (state observation), the reference;
* ``env + sensor``: plus sampling the measurements of all sub-envs and scaling them to the
  measured observation, what ``observation_mode="measured"`` adds to the env;
* ``... + <estimator>``: plus what the ``EstimatedState`` wrapper does each step: the length
  law of the forwarded action, the measured observation back to SI units, the estimator
  update and the estimated state observation.

It prints the ratio (env + sensor + estimator) / (env + sensor): the wrapped step over the
bare measured step (target <= 2.0), the estimator update alone over the env step, and the
same for the linear filter and the finite-difference estimator.

Run: ``python scripts/bench_estimator_speed.py`` (about a minute; ``--quick`` for a smoke run).
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from tether_env.difference_estimator import DifferenceEstimator  # noqa: E402
from tether_env.estimator import LibrationFilter, length_accel_law  # noqa: E402
from tether_env.params import TetherParams  # noqa: E402
from tether_env.sensors import (  # noqa: E402
    Sensor,
    SensorParams,
    measured_observation,
    observation_to_measurement,
)
from tether_env.vector_env import TetherLibrationVectorEnv  # noqa: E402

TARGET_RATIO = 2.0


def pin_to_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[-1]})
        return f"pinned to CPU {cpus[-1]} of {len(cpus)}"
    return "not pinned (no sched_setaffinity)"


class Pipeline:
    """One vector env, its sensor and one estimator, stepped with a fixed action sequence."""

    def __init__(self, n: int, estimator: str | None, actions: np.ndarray) -> None:
        self.params = TetherParams()
        self.sensor_params = SensorParams(angle_noise_std=1e-3)
        self.env = TetherLibrationVectorEnv(n, params=self.params)
        self.sensor = Sensor(self.sensor_params, n)
        self.everyone = np.ones(n, dtype=np.bool_)
        self.actions = actions
        self.estimator: Any = None
        if estimator == "kalman":
            self.estimator = LibrationFilter(self.params, self.sensor_params, n)
        elif estimator == "linear":
            self.estimator = LibrationFilter(self.params, self.sensor_params, n, model="linear")
        elif estimator == "difference":
            self.estimator = DifferenceEstimator(self.params, self.sensor_params, n)

    def start(self, with_sensor: bool) -> None:
        self.env.reset(seed=0)
        for i in range(self.env.num_envs):
            self.sensor.seed(i, i)
        self.sensor.start_episodes(self.everyone)
        if self.estimator is not None:
            self.estimator.reset(self._measured_obs_as_si())
        self.with_sensor = with_sensor

    def _states(self) -> np.ndarray:
        # the public copy of the true state (~10 us at N = 1,000): the env itself will measure its own array
        return np.column_stack(self.env.state)

    def _measured_obs_as_si(self) -> np.ndarray:
        obs = measured_observation(self.sensor.sample(self._states(), self.everyone), self.params)
        return observation_to_measurement(obs, self.params)

    def trial(self) -> float:
        """Microseconds per vector step over the action block."""
        start = time.perf_counter_ns()
        for a in self.actions:
            self.env.step(a)
            if not self.with_sensor:
                continue
            obs = measured_observation(self.sensor.sample(self._states(), self.everyone), self.params)
            if self.estimator is None:
                continue
            gain, offset = length_accel_law(a, self.params)
            self.estimator.update(observation_to_measurement(obs, self.params), gain, offset)
            self.estimator.observation()
        return (time.perf_counter_ns() - start) / len(self.actions) / 1e3


def interleaved(methods: dict[str, Callable[[], float]], trials: int) -> dict[str, float]:
    results: dict[str, list[float]] = {name: [] for name in methods}
    names = list(methods)
    for t in range(trials):
        order = names[t % len(names) :] + names[: t % len(names)]
        for name in order:
            results[name].append(methods[name]())
    return {name: statistics.median(values) for name, values in results.items()}


def filter_only(n: int, model: str, steps: int) -> Callable[[], float]:
    """Microseconds per estimator update alone, on recorded measurements."""
    params, sensor_params = TetherParams(), SensorParams(angle_noise_std=1e-3)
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
    actions = np.random.default_rng(1).uniform(-0.001, 0.05, (args.steps, n, 1))
    pipes = {
        "env": Pipeline(n, None, actions),
        "env + sensor": Pipeline(n, None, actions),
        "env + sensor + kalman": Pipeline(n, "kalman", actions),
        "env + sensor + linear": Pipeline(n, "linear", actions),
        "env + sensor + difference": Pipeline(n, "difference", actions),
    }
    methods: dict[str, Callable[[], float]] = {}
    for name, pipe in pipes.items():
        with_sensor = name != "env"

        def run(pipe: Pipeline = pipe, with_sensor: bool = with_sensor) -> float:
            pipe.start(with_sensor)
            return pipe.trial()

        run()  # warm up: JIT compile or cache load
        methods[name] = run
    methods["kalman update alone"] = filter_only(n, "extended", args.steps)
    methods["linear update alone"] = filter_only(n, "linear", args.steps)
    for m in ("kalman update alone", "linear update alone"):
        methods[m]()
    t = interleaved(methods, args.trials)

    print(f"# estimator speed, N = {n:,} sub-envs, {pinned}, {args.trials} interleaved trials of {args.steps} steps")
    for name, value in t.items():
        print(f"    {name:<28} {value:9.1f} us per vector step")
    bare = t["env + sensor"]
    for kind in ("kalman", "linear", "difference"):
        ratio = t[f"env + sensor + {kind}"] / bare
        verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
        print(f"    wrapped / bare measured step, {kind:<10}: {ratio:.2f}  ({verdict} the target <= {TARGET_RATIO})")
    print(f"    wrapped (kalman) / state-mode env step   : {t['env + sensor + kalman'] / t['env']:.2f}")
    print(f"    sensor sampling / env step               : {(bare - t['env']) / t['env']:.2f}")
    print(f"    kalman update alone / env step           : {t['kalman update alone'] / t['env']:.2f}")
    print(f"    linear update alone / env step           : {t['linear update alone'] / t['env']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
