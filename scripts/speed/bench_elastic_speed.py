#!/usr/bin/env python
"""Speed of the elastic tether against the rigid one, per simulated second.

Both integrate the same N = 1,000 librating paper-scenario systems (the elastic ones in static axial
equilibrium) over 10-s control intervals with the same mix of reel commands, at the env's settings
(1-s substeps; the elastic split checks the tension at 40 nodes per axial period): the integrator
kernels alone, and ``TetherLibrationVectorEnv.step`` (integration, observation, reward, info) with
``tether_model="rigid"`` and ``"elastic"``.  Trials of each are interleaved in one process on one
core; the medians and their ratios are printed.  Target: the elastic vector env <= 5x the rigid one.
Runs with the reel slew limit on are shown too.

Run: ``python scripts/speed/bench_elastic_speed.py`` (about 20 s; ``--trials 5`` for a quicker run).
"""

from __future__ import annotations

from timing import interleaved, pin_to_one_core  # first: single-threaded numpy and numba

# isort: split
import argparse
import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from baselines.stretch_limits import stretch_safe_limits
from tether_env import TetherLibrationVectorEnv
from tether_env.params import TetherParams
from tether_env.physics.elastic import elastic_state_from_rigid, reel_law_from_action
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_split_batch
from tether_env.physics.rigid import STATE_FIELDS, linear_mode_state
from tether_env.physics.rigid_integrator import IntegratorParams, StepResult, integrate_batch

TARGET_RATIO = 5.0
INTERVALS = 5  # control intervals per timed block


def systems(n: int, params: TetherParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rigid (n, 6), elastic (n, 8)) starts and gentle actions that keep both taut and inside the stops."""
    rng = np.random.default_rng(0)
    rigid = linear_mode_state(
        rng.uniform(0, 0.2, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(0, 0.1, n), rng.uniform(0, 2 * math.pi, n), rng.uniform(900, 1100, n), params.orbit_rate,
    )  # fmt: skip
    return (
        rigid,
        elastic_state_from_rigid(rigid, params.orbit_rate, params.axial_stiffness),
        rng.uniform(-0.01, 0.5, n),
    )


def vector_env_trial(
    params: TetherParams, start: np.ndarray, action: np.ndarray, seconds: float
) -> Callable[[], float]:
    """A trial of INTERVALS vector env steps from ``start`` (rigid fields; the elastic env puts them in
    equilibrium), the reset untimed: ns per system per simulated second."""
    env = TetherLibrationVectorEnv(start.shape[0], params=params)
    spec = {name: start[:, j] for j, name in enumerate(STATE_FIELDS)}
    actions = action.reshape(-1, 1).astype(np.float32)

    def trial() -> float:
        env.reset(options={"initial_state": spec})
        begin = time.perf_counter_ns()
        for _ in range(INTERVALS):
            _, _, terminated, _, _ = env.step(actions)
        elapsed = time.perf_counter_ns() - begin
        if terminated.any():
            raise RuntimeError("a system ended inside a timed block")
        return elapsed / (start.shape[0] * seconds)

    return trial


def timer(run: Callable[[], None], n: int, seconds: float) -> Callable[[], float]:
    def trial() -> float:
        start = time.perf_counter_ns()
        run()
        return (time.perf_counter_ns() - start) / (n * seconds)

    return trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--trials", type=int, default=15)
    args = parser.parse_args()
    pin_to_one_core()
    params = TetherParams()
    n = args.n
    rigid0, elastic0, action = systems(n, params)
    gain, offset = reel_law_from_action(action, params.deploy_accel_gain, params.brake_accel_limit)
    active = np.ones(n, dtype=np.bool_)
    out = StepResult(np.zeros(n), np.zeros(n, dtype=np.int8), np.zeros(n))
    rigid_p = IntegratorParams(
        params.orbit_rate, params.substeps_per_step, params.control_interval / params.substeps_per_step,
        params.min_length, params.max_length, params.angle_limit, 0.0,
    )  # fmt: skip
    jerk = stretch_safe_limits(params, 1000.0).max_jerk
    split_p = elastic_integrator_params(params)
    slew_p = elastic_integrator_params(params, max_jerk=jerk)

    def rigid_run() -> None:
        s = rigid0.copy()
        for _ in range(INTERVALS):
            integrate_batch(s, gain, offset, active, rigid_p, out)

    def elastic_run(p: object) -> Callable[[], None]:
        def run() -> None:
            s = elastic0.copy()
            reel_accel = np.zeros(n)
            for _ in range(INTERVALS):
                integrate_split_batch(s, gain, offset, reel_accel, active, p, out)
                if out.event.any():
                    raise RuntimeError("a system ended inside a timed block")

        return run

    seconds = INTERVALS * params.control_interval
    methods = {
        "rigid": timer(rigid_run, n, seconds),
        "elastic": timer(elastic_run(split_p), n, seconds),
        "elastic, slew on": timer(elastic_run(slew_p), n, seconds),
        "vector env, rigid": vector_env_trial(params, rigid0, action, seconds),
        "vector env, elastic": vector_env_trial(replace(params, tether_model="elastic"), rigid0, action, seconds),
        "vector env, elastic, slew on": vector_env_trial(
            replace(params, tether_model="elastic", reel_jerk_limit=jerk), rigid0, action, seconds
        ),
    }
    for trial in methods.values():  # compile / load the cache
        trial()
    median = interleaved(methods, args.trials)
    names = list(methods)
    print(f"N = {n}, {args.trials} interleaved trials of {INTERVALS} control intervals (10 s each), one core")
    print("| what | ns per system per simulated second | ratio to its rigid reference |")
    print("|---|---|---|")
    for name in names:
        reference = "vector env, rigid" if name.startswith("vector env") else "rigid"
        print(f"| {name} | {median[name]:.0f} | {median[name] / median[reference]:.2f} |")
    kernel_ratio = median["elastic"] / median["rigid"]
    ratio = median["vector env, elastic"] / median["vector env, rigid"]
    print(f"integrators: elastic / rigid = {kernel_ratio:.2f}")
    print(f"vector env: elastic / rigid = {ratio:.2f} (target <= {TARGET_RATIO}): "
          f"{'met' if ratio <= TARGET_RATIO else 'NOT met'}")  # fmt: skip


if __name__ == "__main__":
    main()
