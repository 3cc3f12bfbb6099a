#!/usr/bin/env python
"""Speed of ``tether-rl evaluate --video``: the episode's frames painted with numpy against matplotlib redraws.

Measured side by side in one process (trials interleaved, medians), on one core, in seconds per video of
one episode of the shipped PPO policy (``--policy``), every 10th step a 640x320 frame, written as MP4:

* ``matplotlib``: the env's ``render_mode="rgb_array"`` frames, a full matplotlib draw each (how
  ``record_episode`` worked before);
* ``numpy``: :func:`agents.app.video.record_episode`: the episode first, then a background drawn once and the
  moving parts painted into numpy arrays.

Both include the episode's simulation and the MP4 encoding.  It prints the ratio matplotlib / numpy
(target >= 10) and the frame rendering alone.

Run: ``python scripts/speed/bench_video_speed.py`` (a few minutes; ``--quick`` for a smoke run).
"""

from __future__ import annotations

from timing import interleaved, pin_to_one_core  # first: single-threaded numpy and numba

# isort: split
import argparse
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.app.video import FramePainter, record_episode, require_moviepy, run_episode
from agents.learning.policies import load_policy
from tether_env import TetherLibrationEnv, TetherParams

TARGET_RATIO = 10.0
SEED, EVERY, FPS = 10_000, 10, 30


def record_with_matplotlib(policy: Any, path: Path, params: TetherParams) -> int:
    """The earlier ``record_episode``: the env's own ``render()`` (matplotlib) for every frame."""
    clip_class = require_moviepy()
    env = TetherLibrationEnv(params=params, scenario="paper", render_mode="rgb_array")
    obs, _ = env.reset(seed=SEED)
    frames = [env.render()]
    start = np.ones(1, dtype=np.bool_)
    steps, done = 0, False
    while not done:
        action, _ = policy.predict(obs.reshape(1, -1), episode_start=start, deterministic=True)
        start[:] = False
        obs, _, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32).reshape(1))
        steps += 1
        done = terminated or truncated
        if steps % EVERY == 0 or done:
            frames.append(env.render())
    clip = clip_class([np.asarray(f) for f in frames], fps=FPS)
    clip.write_videofile(str(path), fps=FPS, codec="libx264", audio=False, logger=None)
    return len(frames)


def timed(run: Callable[[], object]) -> Callable[[], float]:
    def trial() -> float:
        start = time.perf_counter()
        run()
        return time.perf_counter() - start

    return trial


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--orbits", type=float, default=2.0, help="episode horizon (orbits; the CLI's is 12)")
    parser.add_argument("--policy", default="ppo")
    parser.add_argument("--quick", action="store_true", help="a smoke run: 1 trial of 0.2 orbit")
    args = parser.parse_args(argv)
    if args.quick:
        args.trials, args.orbits = 1, 0.2
    print(pin_to_one_core())
    params = replace(TetherParams(), horizon_orbits=args.orbits)
    policy = load_policy(args.policy, params)
    folder = Path(tempfile.mkdtemp(prefix="bench_video_"))
    record_episode(policy, folder / "warm.mp4", params=params, scenario="paper", seed=SEED)  # imports, compiles

    def record_with_numpy() -> object:
        return record_episode(policy, folder / "new.mp4", params=params, scenario="paper", seed=SEED)

    methods = {"matplotlib": timed(lambda: record_with_matplotlib(policy, folder / "old.mp4", params)),
               "numpy": timed(record_with_numpy)}  # fmt: skip
    results = interleaved(methods, args.trials)
    trajectory = run_episode(policy, params=params, scenario="paper", seed=SEED)
    painter = FramePainter(trajectory, params.orbit_period)
    start = time.perf_counter()
    frames = [painter.frame(s) for s in range(0, trajectory.steps + 1, EVERY)]
    paint_s = time.perf_counter() - start
    episode = timed(lambda: run_episode(policy, params=params, scenario="paper", seed=SEED))()
    print(f"{args.policy}, {args.orbits:g} orbits: {trajectory.steps} steps, {len(frames)} frames; medians of "
          f"{args.trials} interleaved trials")  # fmt: skip
    print(f"  matplotlib frames  {results['matplotlib']:8.2f} s per video")
    print(f"  numpy frames       {results['numpy']:8.2f} s per video")
    ratio = results["matplotlib"] / results["numpy"]
    print(f"  ratio              {ratio:8.1f}x (target >= {TARGET_RATIO:g}x)")
    print(f"  of which: episode {episode:.2f} s, numpy painting {1e3 * paint_s / len(frames):.2f} ms per frame")
    return 0 if ratio >= TARGET_RATIO else 1


if __name__ == "__main__":
    raise SystemExit(main())
