"""What the solver's decision interval costs: the optimum on coarser grids against the env's own 10-s grid.

    python scripts/studies/optimal_decision_interval.py --episodes 0,1 --steps 6,3,1

For each benchmark episode (seed 10,000) the minimum-time capture is solved with each
``decision_steps`` in ``--steps`` (env control steps of 10 s per decision interval), the finer grids
warm-started from the coarsest one's actions (so their search starts at its capture time).  Prints
the env's replayed capture time, its ratio to the finest grid's, the search's wall and CPU time and its
IPOPT iterations.
"""

from __future__ import annotations

import argparse

import numpy as np

from agents.app.optimal.run import benchmark_states
from baselines.optimal import OptimalParams, replay, solve_min_time
from tether_env import TetherParams


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", default="0", help="comma-separated benchmark episode indices")
    parser.add_argument("--steps", default="6,1", help="comma-separated decision_steps, coarsest first")
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--max-solve-time", type=float, default=1800.0, help="time limit per search (s)")
    args = parser.parse_args()
    params = TetherParams()
    indices = [int(x) for x in args.episodes.split(",")]
    steps = [int(x) for x in args.steps.split(",")]
    states = benchmark_states(max(indices) + 1, args.seed, params)
    print("episode | decision interval (s) | capture (orbits) | vs finest | status | wall s | CPU s | iterations")
    for i in indices:
        rows = []
        warm: np.ndarray | None = None
        for k in steps:
            options = OptimalParams(
                decision_steps=k, max_total_time_s=args.max_solve_time, max_solve_time_s=args.max_solve_time / 2
            )
            solution = solve_min_time(states[i], params, warm_start_actions=warm, options=options)
            run = replay(solution, states[i], params)
            if warm is None and solution.success:
                warm = solution.actions
            rows.append((k, run.capture_time_orbits, solution))
        finest = rows[-1][1]
        for k, capture, solution in rows:
            ratio = "-" if capture is None or finest is None else f"{capture / finest:.3f}"
            print(
                f"{i} | {k * params.control_interval:.0f} | {'-' if capture is None else f'{capture:.4f}'} | {ratio} | "
                f"{solution.status} | {solution.solve_time_s:.0f} | {solution.solve_cpu_s:.0f} | {solution.iterations}",
                flush=True,
            )


if __name__ == "__main__":
    main()
