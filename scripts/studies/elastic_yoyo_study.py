#!/usr/bin/env python
"""The note's yo-yo law on the elastic tether, in a stand-alone loop (no env changes).

Episode i starts where a single ``TetherLibration-v0`` "paper" env reset with ``seed + i`` starts
(the benchmark's convention, default seed 10,000); the elastic start is that state in static axial
equilibrium.  ``baselines.YoYoPolicy`` acts on the observation the env would build, with the length
entries taken from the reel (reel length and rate: what the encoder measures), through the env's
normalized action map applied to the reel.  Each 10-s step is integrated by the elastic split; the
same loop runs the rigid model (``tether_env.physics.rigid`` RK4) as the control, which should reproduce
the benchmark's yo-yo numbers.  Capture and success follow ``tether_env.task.metrics.CaptureTracker``.

Variants: rigid; elastic (the law unchanged: instantaneous reel steps, as Harman's law); elastic with
the reel's slew limit at the stretch-safe jerk (the law unchanged, so it does not plan for the lag).

Run: ``python scripts/studies/elastic_yoyo_study.py --episodes 1000`` (a few minutes).
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from baselines.stretch_limits import stretch_safe_limits  # noqa: E402
from tether_env.params import TetherParams  # noqa: E402
from tether_env.physics.elastic import elastic_state_from_rigid, reel_law_from_action  # noqa: E402
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_elastic  # noqa: E402
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude  # noqa: E402
from tether_env.physics.rigid_integrator import integrate  # noqa: E402
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE  # noqa: E402
from tether_env.task.metrics import CaptureTracker  # noqa: E402


def initial_states(episodes: int, seed: int) -> np.ndarray:
    """(episodes, 6): where a single paper-scenario env reset with seed + i starts."""
    from tether_env.envs.libration import TetherLibrationEnv

    env = TetherLibrationEnv(scenario="paper")
    out = np.empty((episodes, 6))
    for i in range(episodes):
        env.reset(seed=seed + i)
        out[i] = np.asarray(env.state, dtype=np.float64)
    return out


def make_policy(params: TetherParams) -> Any:
    """The yo-yo law (its import path may move in the refactor: one place)."""
    from baselines import YoYoPolicy

    return YoYoPolicy(params)


def observe(state: np.ndarray, length_col: int, params: TetherParams) -> np.ndarray:
    """The env's observation, with the length entries from columns ``length_col`` and ``length_col + 1``."""
    omega = params.orbit_rate
    obs = np.empty((state.shape[0], 6), dtype=np.float32)
    obs[:, 0] = state[:, 0] / OBS_ANGLE_SCALE
    obs[:, 1] = state[:, 1] / (math.sqrt(3.0) * omega * OBS_ANGLE_SCALE)
    obs[:, 2] = state[:, 2] / OBS_ANGLE_SCALE
    obs[:, 3] = state[:, 3] / (2.0 * omega * OBS_ANGLE_SCALE)
    obs[:, 4] = (state[:, length_col] - params.nominal_length) / OBS_LENGTH_SCALE
    obs[:, 5] = state[:, length_col + 1] / OBS_LENGTH_RATE_SCALE
    return obs


def captured(state: np.ndarray, length_col: int, params: TetherParams) -> np.ndarray:
    omega = params.orbit_rate
    return (
        (roll_amplitude(state[:, 2], state[:, 3], omega) <= params.capture_roll_amplitude)
        & (pitch_amplitude(state[:, 0], state[:, 1], omega) <= params.capture_pitch_amplitude)
        & (np.abs(state[:, length_col] - params.nominal_length) <= params.capture_length_error)
    )


def run_episodes(start: np.ndarray, params: TetherParams, elastic: bool, max_jerk: float) -> dict:
    """Run the yo-yo law on every start to its end; counts of successes and terminations by kind."""
    n = start.shape[0]
    if not elastic:
        state, length_col = np.ascontiguousarray(start.copy()), 4
    else:
        state, length_col = elastic_state_from_rigid(start, params.orbit_rate, params.axial_stiffness), 6
        p = elastic_integrator_params(params, max_jerk=max_jerk)
        reel_accel = np.zeros(n)
    policy = make_policy(params)
    tracker = CaptureTracker(captured(state, length_col, params))
    event = np.zeros(n, dtype=np.int8)
    end_time = np.full(n, np.nan)
    # The commanded length (reel) acceleration of the last step and its rise into the step that ended.
    command = np.zeros(n)
    rise_at_end = np.full(n, np.nan)
    braking_before_end = np.zeros(n, dtype=np.bool_)
    running = np.ones(n, dtype=np.bool_)
    first = True
    for k in range(1, params.max_episode_steps + 1):
        action, _ = policy.predict(observe(state, length_col, params), episode_start=np.full(n, first))
        first = False
        gain, offset = reel_law_from_action(action[:, 0], params.deploy_accel_gain, params.brake_accel_limit)
        new_command = gain * state[:, length_col] + offset
        rise, was_braking = new_command - command, command < 0
        command = new_command
        if not elastic:
            result = integrate(
                state, gain, offset, params.orbit_rate, params.control_interval, params.physics_substep,
                params.min_length, params.max_length, params.angle_limit, active=running,
            )  # fmt: skip
        else:
            result = integrate_elastic(state, gain, offset, p, reel_accel, active=running)
        ended = running & (result.event != 0)
        event[ended] = result.event[ended]
        rise_at_end[ended] = rise[ended]
        braking_before_end[ended] = was_braking[ended]
        end_time[ended] = (k - 1) * params.control_interval + result.elapsed[ended]
        tracker.update(k, captured(state, length_col, params), ended, np.full(n, k == params.max_episode_steps))
        running &= ~ended
        if not running.any():
            break
    steps = tracker.capture_steps()
    orbit = params.orbit_period
    slack = event == 1
    # max_accel_step is proportional to L (3 omega^2 L / (1 + rho)): scale the 1-km value to each reel length.
    per_metre = stretch_safe_limits(TetherParams(), 1000.0).max_accel_step / 1000.0
    step_limit = per_metre * state[:, length_col]
    return {
        "slack_on_rise": int((slack & (rise_at_end > step_limit)).sum()),
        "slack_on_brake_release": int((slack & (rise_at_end > step_limit) & braking_before_end).sum()),
        "success": int(tracker.success.sum()),
        "slack": int((event == 1).sum()),
        "length": int((event == 2).sum()),
        "angle": int((event == 3).sum()),
        "median_capture_orbits": float(np.nanmedian(steps) * params.control_interval / orbit)
        if np.isfinite(steps).any()
        else math.nan,
        "median_slack_time_s": float(np.nanmedian(end_time[event == 1])) if (event == 1).any() else math.nan,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10_000)
    args = parser.parse_args()
    params = TetherParams()
    jerk = stretch_safe_limits(params, params.nominal_length).max_jerk
    start = initial_states(args.episodes, args.seed)
    variants: list[tuple[str, bool, float]] = [
        ("rigid", False, math.inf),
        ("elastic, law unchanged", True, math.inf),
        (f"elastic, reel slew limit {jerk:.3g} m/s^3, law unchanged", True, jerk),
    ]
    print(f"# Yo-yo law, {args.episodes} paper episodes (seeds {args.seed}+i), k = {params.axial_stiffness} m/s^2, "
          f"zeta = {params.axial_damping_ratio}\n")  # fmt: skip
    print(
        "| model | captured | slack | of which in a step whose command rose > step limit (from a brake) "
        "| length stop | angle | median capture (orbits) | median slack time (s) | run (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for label, model, max_jerk in variants:
        t0 = time.perf_counter()
        r = run_episodes(start, params, model, max_jerk)
        print(
            f"| {label} | {r['success']} | {r['slack']} | {r['slack_on_rise']} ({r['slack_on_brake_release']}) | "
            f"{r['length']} | {r['angle']} | "
            f"{r['median_capture_orbits']:.2f} | {r['median_slack_time_s']:.1f} | {time.perf_counter() - t0:.0f} |"
        )


if __name__ == "__main__":
    main()
