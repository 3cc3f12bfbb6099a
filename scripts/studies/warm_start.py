"""What a warm start saves the limit's search: the yo-yo law's trajectory (the default), a learned policy's, or
the solution of the nearest state solved before.

    python scripts/studies/warm_start.py RUN --episodes 0-39 --shard 0/2 --out warm_0.json
    python scripts/studies/warm_start.py --table warm_0.json warm_1.json

RUN is a ``tether-rl optimal`` run on the benchmark states (its ``results.json``, options and actions). Each
episode of ``--episodes`` is solved again in this process with RUN's options, once per warm start:

* ``yoyo``: the default (what RUN did);
* ``ppo``: the shipped hybrid policy's actions on that state;
* ``nearest``: the actions of the solved episode of RUN outside ``--episodes`` whose initial state is nearest
  (roll and pitch amplitudes over their capture bounds on a log scale, their phases, the length), replayed from
  this state by the solver's own first guess.

The three solves of one state run one after another in one process, so their CPU times compare on a noisy
machine. Each is one search, as ``tether-rl optimal`` makes first (that command solves again with a larger
tension margin where the float32 replay does not capture; this script does not). ``--table`` prints the medians
and the ratios to ``yoyo`` from the shards' JSON files.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

import baselines.optimal.solver as solver
from agents.app.optimal.run import load_policies
from baselines.optimal import OptimalParams, replay, rollout, solve_min_time
from tether_env import TetherParams
from tether_env.physics.rigid import STATE_FIELDS, pitch_amplitude, roll_amplitude

STARTS = ("yoyo", "ppo", "nearest")
BUILD_CPU_S = [0.0]
"""CPU seconds this process spent building NLPs: each size is built once, by whichever start asks first."""


class _TimedProblem(solver.CaptureProblem):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        started = time.process_time()
        super().__init__(*args, **kwargs)
        BUILD_CPU_S[0] += time.process_time() - started


solver.CaptureProblem = _TimedProblem  # type: ignore[misc]


def features(state: np.ndarray, params: TetherParams) -> np.ndarray:
    """Where a state sits for the nearest-neighbour search: log amplitude ratios, phases, length (km)."""
    w = params.orbit_rate
    roll = float(roll_amplitude(state[2], state[3], w)) / params.capture_roll_amplitude
    pitch = float(pitch_amplitude(state[0], state[1], w)) / params.capture_pitch_amplitude
    roll_phase = math.atan2(state[3] / (2.0 * w), state[2])
    pitch_phase = math.atan2(state[1] / (math.sqrt(3.0) * w), state[0])
    return np.array([
        math.log(max(roll, 1.0)), math.log(max(pitch, 1.0)), math.cos(roll_phase), math.sin(roll_phase),
        math.cos(pitch_phase), math.sin(pitch_phase), state[4] / 1000.0,
    ])  # fmt: skip


def episode_range(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def solve_all(run: Path, indices: list[int], shard: tuple[int, int], out: Path) -> None:
    results = json.loads((run / "results.json").read_text())
    params = TetherParams(**results["params"])
    options = OptimalParams(**results["options"])
    episodes = {e["index"]: e for e in results["episodes"]}
    states = {i: np.array([e["initial_state"][f] for f in STATE_FIELDS]) for i, e in episodes.items()}
    pool = [i for i, e in episodes.items() if i not in indices and e["success"]]
    pool_features = np.stack([features(states[i], params) for i in pool])
    ppo = load_policies(["ppo"], params)["ppo"]
    rows: list[dict[str, Any]] = json.loads(out.read_text()) if out.exists() else []
    done = {r["episode"] for r in rows}
    for i in indices[shard[0] :: shard[1]]:
        if i in done:
            continue
        state = states[i]
        nearest = pool[int(np.argmin(np.linalg.norm(pool_features - features(state, params), axis=1)))]
        starts = {
            "yoyo": None,
            "ppo": rollout(state, params, policy=ppo).actions,
            "nearest": np.load(run / episodes[nearest]["actions_file"]),
        }
        row: dict[str, Any] = {"episode": i, "nearest_episode": nearest}
        for name in STARTS:
            built = BUILD_CPU_S[0]
            solution = solve_min_time(state, params, warm_start_actions=starts[name], options=options)
            replayed = replay(np.asarray(solution.actions, dtype=np.float32), state, params)
            row[name] = {
                "status": solution.status, "cpu_s": solution.solve_cpu_s - (BUILD_CPU_S[0] - built),
                "solves": len(solution.solves), "iterations": solution.iterations,
                "capture_time_orbits": replayed.capture_time_orbits if solution.success else None,
            }  # fmt: skip
        rows.append(row)
        out.write_text(json.dumps(rows, indent=1))
        print(json.dumps(row), flush=True)


def table(files: list[Path]) -> None:
    rows = [r for f in files for r in json.loads(f.read_text())]
    print(f"{len(rows)} states")
    print(
        "warm start | CPU s (median) | CPU vs yoyo (median ratio) | solves (median) | optimal | float32 replay "
        "captures | capture vs yoyo (where both do)"
    )
    for name in STARTS:
        cpu = [r[name]["cpu_s"] for r in rows]
        ratio = [r[name]["cpu_s"] / r["yoyo"]["cpu_s"] for r in rows]
        pairs = [(r[name]["capture_time_orbits"], r["yoyo"]["capture_time_orbits"]) for r in rows]
        capture = [a / b for a, b in pairs if a is not None and b]
        optimal = sum(r[name]["status"] == "optimal" for r in rows)
        flown = sum(r[name]["capture_time_orbits"] is not None for r in rows)
        print(f"{name} | {np.median(cpu):.1f} (total {sum(cpu):.0f}) | {np.median(ratio):.2f} | "
              f"{np.median([r[name]['solves'] for r in rows]):.0f} | {optimal} of {len(rows)} | {flown} | "
              f"median {np.median(capture):.3f}, {min(capture):.3f}-{max(capture):.3f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", nargs="?", type=Path)
    parser.add_argument("--episodes", default="0-39", help="the benchmark episodes to solve again, FIRST-LAST")
    parser.add_argument("--shard", default="0/1", help="K/N: every N-th of the episodes from the K-th")
    parser.add_argument("--out", type=Path, default=Path("warm_start.json"), help="results (resumed if present)")
    parser.add_argument("--table", nargs="+", type=Path, help="print the table of these results files")
    args = parser.parse_args()
    if args.table:
        table(args.table)
        return
    if args.run is None:
        parser.error("give RUN, or --table FILES")
    k, n = (int(x) for x in args.shard.split("/"))
    solve_all(args.run, episode_range(args.episodes), (k, n), args.out)


if __name__ == "__main__":
    main()
