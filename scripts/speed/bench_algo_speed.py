"""Training speed of each algorithm on its shipped config, next to the same algorithm on Pendulum-v1.

For each algorithm (PPO, SAC, TQC, CrossQ, RecurrentPPO), in this one process, one after the other:

* ours: the shipped config of the algorithm (``agents/configs/<algo>.yaml``, :func:`default_config`) on its
  env stack (``make_training_env``: the batched env, normalization as configured), built by ``make_model``;
* Pendulum-v1: the same Stable-Baselines3 / sb3-contrib class with its own defaults on ``gym.make("Pendulum-v1")``
  (SB3 wraps it in a ``DummyVecEnv``), the standard way to train it.

Each ``learn()`` runs ``--steps`` env steps (Pendulum's: ``--pendulum-steps``, default the same; PPO's whole
rollouts may add some) on one torch thread, after a
warm-up of the env (the compiled kernels).  Printed per row: env steps/s over the whole run, and over the part
after ``learning_starts`` (the off-policy algorithms step uniformly random actions before it, with no
updates: 10,000 steps in our configs, SB3's default 100 on Pendulum), and the ratio ours / Pendulum of each.

    python scripts/speed/bench_algo_speed.py [--steps 20000] [--pendulum-steps N] [--algos SAC,TQC]

A short run of an off-policy algorithm: ``--steps`` a little over our configs' ``learning_starts`` and
``--pendulum-steps`` a few thousand (Pendulum's updates start at step 100).
"""

from __future__ import annotations

from timing import pin_to_one_core  # first: keeps numpy and numba single-threaded

# isort: split
import argparse
import time
from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.callbacks import BaseCallback

from agents.learning.algorithms import ALGOS, algorithm_class, policy_name
from agents.learning.config import default_config
from agents.learning.training import make_model, make_training_env


class _Clock(BaseCallback):
    """Notes the wall time and timestep count when updates start (``learning_starts``) and at the end."""

    def __init__(self, learning_starts: int) -> None:
        super().__init__(verbose=0)
        self.learning_starts = learning_starts
        self.start = (0, 0.0)
        self.mark: tuple[int, float] | None = None

    def _on_training_start(self) -> None:
        self.start = (int(self.model.num_timesteps), time.perf_counter())

    def _on_step(self) -> bool:
        if self.mark is None and self.model.num_timesteps >= self.learning_starts:
            self.mark = (int(self.model.num_timesteps), time.perf_counter())
        return True


def timed(model: Any, steps: int) -> tuple[float, float]:
    """Env steps/s of ``model.learn(steps)``: over the whole run, and after ``learning_starts``."""
    clock = _Clock(int(getattr(model, "learning_starts", 0)))
    model.learn(total_timesteps=steps, callback=clock, progress_bar=False)
    end = (int(model.num_timesteps), time.perf_counter())
    mark = clock.mark or clock.start
    whole = (end[0] - clock.start[0]) / (end[1] - clock.start[1])
    after = (end[0] - mark[0]) / (end[1] - mark[1]) if end[0] > mark[0] else float("nan")
    return whole, after


def measure(algo: str, steps: int, pendulum_steps: int) -> dict[str, tuple[float, float]]:
    config = default_config(algo)
    env = make_training_env(config)
    env.reset()
    env.step(env.action_space.sample()[None].repeat(config.n_envs, 0))  # the compiled kernels, before timing
    ours = make_model(config, env, tensorboard_log=None)
    pendulum = algorithm_class(algo)(policy_name(algo), gym.make("Pendulum-v1"), seed=0, device="cpu")
    return {"ours": timed(ours, steps), "Pendulum-v1": timed(pendulum, pendulum_steps)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps of each run")
    parser.add_argument("--pendulum-steps", type=int, default=None, help="Pendulum's env steps (default: --steps)")
    parser.add_argument("--algos", default=",".join(ALGOS), help="comma-separated algorithms")
    args = parser.parse_args()
    torch.set_num_threads(1)
    pendulum_steps = args.pendulum_steps or args.steps
    print(f"{pin_to_one_core()}; torch threads 1; {args.steps:,} steps per run (Pendulum {pendulum_steps:,}); "
          "env steps/s (after learning_starts)")
    print("| algorithm | ours | Pendulum-v1 | ratio | ours after | Pendulum after | ratio after |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for algo in args.algos.split(","):
        rates = measure(algo, args.steps, pendulum_steps)
        (ours, ours_after), (pend, pend_after) = rates["ours"], rates["Pendulum-v1"]
        print(f"| {algo} | {ours:,.0f} | {pend:,.0f} | {ours / pend:.2f} | {ours_after:,.0f} | {pend_after:,.0f} | "
              f"{ours_after / pend_after:.2f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
