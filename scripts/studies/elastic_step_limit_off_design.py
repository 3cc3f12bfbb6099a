#!/usr/bin/env python
"""``ppo_elastic`` off the tether it was trained on, with its step limit re-derived for that tether.

``ppo_elastic`` was trained at k = 1,570 m/s^2, zeta = 0.05 with the interface step limit 2.1e-4 m/s^2
(``baselines.stretch_limits.interface_step_limit`` at 800 m).  For each tether below this runs the loaded
policy on the benchmark's "paper" episodes (seed 10,000, the stepping reel) twice: with its own limit, and
with the limit ``interface_step_limit`` gives for the tether it runs on (set on the loaded policy's
interface, the one its hand-over finisher uses).  It prints success, median capture and slack terminations.

Run: ``python scripts/studies/elastic_step_limit_off_design.py --episodes 300`` (a few minutes).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

from agents.evaluation import evaluate_policy
from agents.learning.policies import load_policy
from baselines.stretch_limits import interface_step_limit
from tether_env import TetherParams

TETHERS: list[dict[str, Any]] = [{}, {"axial_stiffness": 150.0}, {"axial_damping_ratio": 0.01}]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=10_000)
    args = parser.parse_args()
    print("| tether | step limit (m/s^2) | success | median capture (orbits) | slack |")
    print("|---|---:|---:|---:|---:|")
    for overrides in TETHERS:
        params = TetherParams(tether_model="elastic", **overrides)
        derived = interface_step_limit(params, 800.0)
        policy = load_policy("ppo_elastic", params)
        trained = policy.interface.accel_step_limit
        for limit in dict.fromkeys((trained, derived)):
            policy.interface = replace(policy.interface, accel_step_limit=limit)  # the finisher's too
            summary = evaluate_policy(policy, n_episodes=args.episodes, seed=args.seed, params=params).summary()
            median = summary["capture_time_orbits"]["median"]
            print(
                f"| {overrides or 'as trained'} | {limit:.4g} | {summary['success_rate']:.1%} | "
                f"{'-' if median is None else f'{median:.2f}'} | {summary['tension_violations']} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
