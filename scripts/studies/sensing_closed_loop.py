#!/usr/bin/env python
"""Policies on measured angles in a stand-alone loop: the reference for the wired env.

The env's ``observation_mode="measured"`` with :func:`tether_env.EstimatedState` (what
``tether-rl benchmark --observation measured`` and ``tether-rl robustness`` run) reproduces this
loop episode for episode (checked on 40 benchmark episodes, yo-yo law, Kalman filter at 1e-3 rad
and 60-s slopes at 1e-4 rad); this script keeps the linear filter and the exact reference in one
place and is how the README's history and linear-filter figures were measured.

Runs each state policy on the "paper" benchmark episodes (episode i starts where a
single env reset with ``seed + i`` starts) with its observation rebuilt from
measurements: the true state of the vector env is measured by
:class:`tether_env.sensing.sensors.Sensor` (sub-env i's streams seeded from ``seed + i``,
as the env will seed them), rounded through the float32 measured observation,
and fed to an estimator that is told the applied length law.  Success, capture
time and tension violations are judged on the true state with the rules of
``agents.evaluation`` (captured at the end, no termination; capture time = the
first step after the last one outside the bounds).

    python scripts/studies/sensing_closed_loop.py --policies yoyo,ppo --estimators kalman,difference \\
        --noise 0,1e-4,1e-3 --episodes 1000 --json sweep.json

``--estimators`` takes ``kalman`` (the extended filter), ``linear`` (the linear filter),
``difference`` (60-s least-squares slopes) and ``exact`` (the true state observation,
for reference).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from tether_env.envs.vector import TetherLibrationVectorEnv
from tether_env.params import TetherParams
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.sensing.difference import DifferenceEstimator
from tether_env.sensing.kalman import LibrationFilter, length_accel_law
from tether_env.sensing.sensors import (
    Sensor,
    SensorParams,
    measured_observation,
    observation_to_measurement,
)

ESTIMATORS = ("kalman", "linear", "difference", "exact")


def make_policy(name: str, params: TetherParams) -> Any:
    """The policy named ``name`` (yoyo, zero, ppo or a model path): the one place that
    imports the agents package, whose layout may move."""
    import torch

    from agents.learning.policies import load_policy

    torch.set_num_threads(1)  # a 1,000-row MLP batch: more threads only contend (7x slower on 2 cores)
    return load_policy(name, params)


def make_estimator(kind: str, params: TetherParams, sensor: SensorParams, n: int) -> Any:
    if kind == "kalman":
        return LibrationFilter(params, sensor, n)
    if kind == "linear":
        return LibrationFilter(params, sensor, n, model="linear", angle_accel_noise=3e-7)
    if kind == "difference":
        return DifferenceEstimator(params, sensor, n)
    return None


def true_states(env: TetherLibrationVectorEnv) -> np.ndarray:
    return np.ascontiguousarray(np.column_stack(env.state))


def measured(sensor: Sensor, states: np.ndarray, params: TetherParams, mask: np.ndarray) -> np.ndarray:
    """Measure, and round through the float32 observation the estimator wrapper will see."""
    z = sensor.sample(states, mask)
    return observation_to_measurement(measured_observation(z, params), params)


def run_batch(policy: Any, kind: str, sensor_params: SensorParams, count: int, seed: int) -> list[dict[str, Any]]:
    params = TetherParams()
    env = TetherLibrationVectorEnv(num_envs=count, params=params, scenario="paper")
    obs, info = env.reset(seed=seed)
    everyone = np.ones(count, dtype=np.bool_)
    sensor = Sensor(sensor_params, count)
    for i in range(count):
        sensor.seed(i, seed + i)
    sensor.start_episodes(everyone)
    estimator = make_estimator(kind, params, sensor_params, count)
    initial = true_states(env)
    if estimator is not None:
        past = sensor.sample_history(initial, everyone, params)
        now = measured(sensor, initial, params, everyone)
        rounded = observation_to_measurement(measured_observation(past, params), params)
        estimator.reset(np.concatenate([rounded, now[:, None]], axis=1))
        obs = estimator.observation()
    running = everyone.copy()
    steps = np.zeros(count, dtype=np.int64)
    last_outside = np.where(info["captured"], -1, 0).astype(np.int64)
    min_tension = info["tension"].copy()
    reasons = np.full(count, "", dtype=object)
    episode_start = everyone.copy()
    resetting = np.zeros(count, dtype=np.bool_)
    for k in range(1, env.max_episode_steps + 1):
        actions, _ = policy.predict(obs, episode_start=episode_start, deterministic=True)
        episode_start = np.zeros(count, dtype=np.bool_)
        actions = np.asarray(actions, dtype=np.float64).reshape(count, 1)
        gain, offset = length_accel_law(actions, params)
        obs, _, terminated, truncated, info = env.step(actions)
        if estimator is not None:
            z = measured(sensor, true_states(env), params, everyone)
            if resetting.any():  # NEXT_STEP autoreset: these sub-envs started anew (finished runs only)
                estimator.reset(z, resetting)
            estimator.update(z, gain, offset, ~resetting)
            obs = estimator.observation()
        live = running
        steps[live] = k
        min_tension[live] = np.minimum(min_tension[live], info["tension"][live])
        last_outside[live & ~info["captured"]] = k
        reasons[live & terminated] = info["termination_reason"][live & terminated]
        resetting = terminated | truncated
        running = running & ~resetting
        if not running.any():
            break
    dt_orbits = params.control_interval / params.orbit_period
    records = []
    for i in range(count):
        success = not reasons[i] and last_outside[i] < steps[i]
        records.append(
            {
                "index": seed + i,
                "success": bool(success),
                "capture_time_orbits": float((last_outside[i] + 1) * dt_orbits) if success else None,
                "termination_reason": str(reasons[i]),
                "steps": int(steps[i]),
                "min_tension": float(min_tension[i]),
                "initial_state": dict(zip(STATE_FIELDS, map(float, initial[i]), strict=True)),
            }
        )
    return records


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    times = [r["capture_time_orbits"] for r in records if r["success"]]
    reasons: dict[str, int] = {}
    for r in records:
        if r["termination_reason"]:
            reasons[r["termination_reason"]] = reasons.get(r["termination_reason"], 0) + 1
    return {
        "episodes": len(records),
        "success_rate": sum(r["success"] for r in records) / len(records),
        "median_capture_orbits": float(np.median(times)) if times else None,
        "tension_violations": reasons.get("tension", 0),
        "terminations": reasons,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default="yoyo,ppo")
    parser.add_argument("--estimators", default="kalman,difference")
    parser.add_argument("--noise", default="0,1e-4,3e-4,1e-3,3e-3", help="white angle noise std values (rad)")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--history", type=float, default=300.0, help="SensorParams.history (s)")
    parser.add_argument("--json", default=None, help="write the summaries (and per-episode records) here")
    args = parser.parse_args(argv)
    kinds = args.estimators.split(",")
    unknown = set(kinds) - set(ESTIMATORS)
    if unknown:
        print(f"unknown estimators {sorted(unknown)}; choose from {ESTIMATORS}", file=sys.stderr)
        return 2
    noises = [float(v) for v in args.noise.split(",")]
    params = TetherParams()
    out: list[dict[str, Any]] = []
    print(f"{'policy':>8} {'estimator':>10} {'noise':>8} {'success':>8} {'median':>7} {'tension':>7} {'s':>5}")
    for name in args.policies.split(","):
        policy = make_policy(name, params)
        for kind in kinds:
            for noise in noises if kind != "exact" else [0.0]:
                start = time.perf_counter()
                records: list[dict[str, Any]] = []
                for first in range(0, args.episodes, args.batch):
                    count = min(args.batch, args.episodes - first)
                    records += run_batch(
                        policy,
                        kind,
                        SensorParams(angle_noise_std=noise, history=args.history),
                        count,
                        args.seed + first,
                    )
                s = summarize(records)
                wall = time.perf_counter() - start
                median = s["median_capture_orbits"]
                print(
                    f"{name:>8} {kind:>10} {noise:8.0e} {100 * s['success_rate']:7.1f}% "
                    f"{'-' if median is None else f'{median:.2f}':>7} {s['tension_violations']:7d} {wall:5.0f}",
                    flush=True,
                )
                out.append(
                    {"policy": name, "estimator": kind, "angle_noise_std": noise, "history": args.history, **s,
                     "records": records}
                )  # fmt: skip
                if args.json:
                    with open(args.json, "w") as f:
                        json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
