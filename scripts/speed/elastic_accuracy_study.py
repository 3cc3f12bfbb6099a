#!/usr/bin/env python
"""Accuracy and cost of the elastic integrators, per 10-s control step, against a fine-step reference.

Cases: librating states (roll 0-0.2 rad, pitch 0-0.1 rad, random phases) at lengths 520-1,480 m
(the axial mode is fastest at the short end), started in static axial equilibrium; one control step
with a random action sets up axial ringing, then the measured step applies a second random action.
Half the cases use actions that keep the tether taut more often (-0.03 ... 0.7), half the full range;
each set is run with the reel slew limit off and on (max_jerk = the stretch-safe jerk at 1 km).
The reference is RK4 at 2 ms (checked against 4 ms).  For every candidate: the largest angle error,
length error (end mass and reel), the error of the reported minimum tension, and slack agreement;
and its cost in ns per system per simulated second at N = 1,000, against the rigid RK4 kernel.

Requirement per step: 1e-6 rad, 1e-4 m, minimum tension within 5 %.
Run: ``python scripts/speed/elastic_accuracy_study.py`` (about a minute; ``--cases 200`` for a quicker run).
"""

from __future__ import annotations

from timing import interleaved, pin_to_one_core  # first: single-threaded numpy and numba

# isort: split
import argparse
import math
import time
from typing import Any

import numpy as np

from baselines.stretch_limits import stretch_safe_limits
from tether_env.params import TetherParams
from tether_env.physics.elastic import elastic_state_from_rigid, reel_law_from_action
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_elastic
from tether_env.physics.rigid import linear_mode_state
from tether_env.physics.rigid_integrator import IntegratorParams, StepResult, integrate_batch

CANDIDATES: list[tuple[str, str, float, float]] = [
    # (label, method, substep s, tension nodes per axial period)
    ("split h=2 s", "split", 2.0, 40.0),
    ("split h=1 s, 20 nodes/period", "split", 1.0, 20.0),
    ("split h=1 s, 40 nodes/period (default)", "split", 1.0, 40.0),
    ("split h=1 s, 80 nodes/period", "split", 1.0, 80.0),
    ("split h=0.5 s", "split", 0.5, 40.0),
    ("rk4 h=0.25 s", "rk4", 0.25, 0.0),
    ("rk4 h=0.2 s", "rk4", 0.2, 0.0),
    ("rk4 h=0.1 s", "rk4", 0.1, 0.0),
]


def draw_cases(n: int, params: TetherParams, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(states (n, 8) in equilibrium, actions (n, 2)): half narrow-range actions, half full range."""
    rng = np.random.default_rng(seed)
    omega = params.orbit_rate
    rigid = linear_mode_state(
        rng.uniform(0, 0.2, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(0, 0.1, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(520, 1480, n), omega,
    )  # fmt: skip
    actions = np.where(
        (np.arange(n) % 2 == 0)[:, None], rng.uniform(-0.03, 0.7, (n, 2)), rng.uniform(-1.0, 1.0, (n, 2))
    )
    return elastic_state_from_rigid(rigid, omega, params.axial_stiffness), actions


def run(
    state: np.ndarray, actions: np.ndarray, reel_accel: np.ndarray, p: Any, method: str, params: TetherParams
) -> tuple[np.ndarray, StepResult, np.ndarray]:
    s = state.copy()
    ra = reel_accel.copy()
    gain, offset = reel_law_from_action(actions, params.deploy_accel_gain, params.brake_accel_limit)
    result = integrate_elastic(s, gain, offset, p, ra, method=method)
    return s, result, ra


def make_params(params: TetherParams, substep: float, nodes: float, jerk: float) -> Any:
    return elastic_integrator_params(
        params, max_substep=substep, nodes_per_axial_period=max(nodes, 1.0), max_jerk=jerk
    )  # min_length 500 m, max_length 1500 m, the env's angle limit and control interval


def study_set(label: str, cases: int, jerk: float, seed: int, params: TetherParams) -> None:
    state0, actions = draw_cases(cases, params, seed)
    ref_p = make_params(params, 0.002, 1.0, jerk)
    zero = np.zeros(cases)
    # The step that sets up the ringing, by the reference; cases that go slack there are dropped.
    pre_state, pre, pre_accel = run(state0, actions[:, 0], zero, ref_p, "rk4", params)
    keep = pre.event == 0
    start, accel0, act = pre_state[keep], pre_accel[keep], actions[keep, 1]
    ref_state, ref, _ = run(start, act, accel0, ref_p, "rk4", params)
    check_state, check, _ = run(start, act, accel0, make_params(params, 0.004, 1.0, jerk), "rk4", params)
    taut = ref.event == 0
    print(f"\n## {label}: {keep.sum()} cases after the set-up step, {taut.sum()} taut in the measured step")
    static = 3 * params.orbit_rate**2 * start[:, 6]
    sig = taut & (ref.min_tension > 0.2 * static)
    print(
        f"reference 2 ms vs 4 ms: angles {np.abs(ref_state - check_state)[taut][:, [0, 2]].max():.1e} rad, "
        f"lengths {np.abs(ref_state - check_state)[taut][:, [4, 6]].max():.1e} m, min tension "
        f"{np.max(np.abs(check.min_tension - ref.min_tension)[sig] / ref.min_tension[sig]):.1e} (relative)"
    )
    print("| integrator | angle err (rad) | length err (m) | T_min err, rel. (T_min > 0.2 T_static): max / 95 % "
          "| T_min err / (3 omega^2 L), max | slack agree | slack time err max (s) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name, method, substep, nodes in CANDIDATES:
        s, res, _ = run(start, act, accel0, make_params(params, substep, nodes, jerk), method, params)
        ang = np.abs(s - ref_state)[taut][:, [0, 2]].max()
        lng = np.abs(s - ref_state)[taut][:, [4, 6]].max()
        rel = np.abs(res.min_tension - ref.min_tension)[sig] / ref.min_tension[sig]
        scaled = np.abs(res.min_tension - ref.min_tension)[taut] / static[taut]
        agree = np.mean((res.event == 1) == (ref.event == 1))
        slack = (res.event == 1) & (ref.event == 1)
        terr = np.abs(res.elapsed - ref.elapsed)[slack].max() if slack.any() else float("nan")
        print(
            f"| {name} | {ang:.1e} | {lng:.1e} | {rel.max():.3f} / {np.quantile(rel, 0.95):.3f} | "
            f"{scaled.max():.4f} | {agree:.3f} | {terr:.2f} |"
        )


def cost_table(params: TetherParams, trials: int) -> None:
    """ns per system per simulated second at N = 1,000 (medians of interleaved trials), and the ratio to rigid."""
    n = 1000
    state0, actions = draw_cases(n, params, 7)
    act = np.clip(actions[:, 0], -0.03, 0.5)
    gain, offset = reel_law_from_action(act, params.deploy_accel_gain, params.brake_accel_limit)
    rigid0 = np.ascontiguousarray(state0[:, :6])
    rp = IntegratorParams(params.orbit_rate, 10, 1.0, 500.0, 1500.0, params.angle_limit, 0.0)
    out = StepResult(np.zeros(n), np.zeros(n, dtype=np.int8), np.zeros(n))
    active = np.ones(n, dtype=np.bool_)

    def rigid() -> float:
        s = rigid0.copy()
        t = time.perf_counter_ns()
        for _ in range(5):
            integrate_batch(s, gain, offset, active, rp, out)
        return (time.perf_counter_ns() - t) / (n * 50.0)

    def elastic_run(method: str, substep: float, nodes: float) -> Any:
        p = make_params(params, substep, nodes, math.inf)

        def trial() -> float:
            s = state0.copy()
            ra = gain * s[:, 6] + offset
            t = time.perf_counter_ns()
            for _ in range(5):
                integrate_elastic(s, gain, offset, p, ra, active, method)
            return (time.perf_counter_ns() - t) / (n * 50.0)

        return trial

    methods = {"rigid rk4 h=1 s": rigid} | {name: elastic_run(m, h, k) for name, m, h, k in CANDIDATES}
    for f in methods.values():
        f()
    median = interleaved(methods, trials)
    names = list(methods)
    base = median["rigid rk4 h=1 s"]
    print("\n## Cost at N = 1,000 (one core; medians of interleaved trials)\n")
    print("| integrator | ns per system per simulated second | ratio to rigid |")
    print("|---|---|---|")
    for name in names:
        print(f"| {name} | {median[name]:.0f} | {median[name] / base:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=600)
    parser.add_argument("--trials", type=int, default=9)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    pin_to_one_core()
    params = TetherParams()
    jerk = stretch_safe_limits(params, 1000.0).max_jerk
    print(f"# Elastic integrators: k = {params.axial_stiffness} m/s^2, zeta = {params.axial_damping_ratio}")
    study_set("slew off", args.cases, math.inf, args.seed, params)
    study_set(f"slew on, max_jerk = {jerk:.3g} m/s^3", args.cases, jerk, args.seed + 1, params)
    cost_table(params, args.trials)


if __name__ == "__main__":
    main()
