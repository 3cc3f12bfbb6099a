"""The minimum-time solution as an MPC policy on benchmark episodes: capture time and the cost of a decision.

    python scripts/studies/optimal_mpc.py --episodes 3 --replan-minutes 30 [--optimal optimal/]

Runs :class:`baselines.optimal.MPCPolicy` (a whole minimum-time search from the observed state every
``--replan-minutes`` of episode time, and at the start; it holds once its plan is done and the state is
captured) in the env on the first benchmark episodes (seed 10,000), and prints per episode its capture
time, the open-loop optimum of a ``tether-rl optimal`` run on the same state (with ``--optimal``), the
yo-yo law's, the number of decisions, the wall-clock (and CPU) time of the decisions, and the episode's wall
time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from agents.app.optimal.run import benchmark_states
from baselines import YoYoPolicy
from baselines.optimal import MPCPolicy, OptimalParams, rollout
from tether_env import TetherParams


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--replan-minutes", type=float, default=30.0)
    parser.add_argument("--optimal", type=Path, default=None, help="a `tether-rl optimal` run on the same seed")
    args = parser.parse_args()
    params = TetherParams()
    options = OptimalParams()
    reference = {}
    if args.optimal is not None:
        data = json.loads((args.optimal / "results.json").read_text())
        assert data["seed"] == args.seed, "the optimal run used another seed"
        reference = {e["index"]: e["optimal_capture_time_orbits"] for e in data["episodes"]}
    states = benchmark_states(args.episodes, args.seed, params)
    all_decisions: list[float] = []
    all_cpu: list[float] = []
    print("episode | MPC capture (orbits) | open-loop optimum | yo-yo | decisions | decision s (median, max) | "
          "episode wall s")  # fmt: skip
    for i, state in enumerate(states):
        policy = MPCPolicy(params, options, replan_every_s=60.0 * args.replan_minutes)
        started = time.perf_counter()
        run = rollout(state, params, policy=policy)
        wall = time.perf_counter() - started
        yoyo = rollout(state, params, policy=YoYoPolicy(params)).capture_time_orbits
        times = policy.decision_times_s
        cpu = [sol.solve_cpu_s for sol in policy.solutions]
        all_decisions += times
        all_cpu += cpu
        statuses = ",".join(s.status for s in policy.solutions)
        print(
            f"{i} | {_fmt(run.capture_time_orbits)} ({run.termination_reason or 'no termination'}) | "
            f"{_fmt(reference.get(i))} | {_fmt(yoyo)} | {len(times)} ({statuses}) | "
            f"{statistics.median(times):.1f}, {max(times):.1f} (CPU {statistics.median(cpu):.1f}, {max(cpu):.1f}) | "
            f"{wall:.0f}",
            flush=True,
        )
    print(f"all decisions: {len(all_decisions)}, median {statistics.median(all_decisions):.1f} s, "
          f"max {max(all_decisions):.1f} s; CPU median {statistics.median(all_cpu):.1f} s, "
          f"max {max(all_cpu):.1f} s")  # fmt: skip


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


if __name__ == "__main__":
    main()
