"""Where the time of a PPO training run goes: the env, the policy's inference, the rest of the rollout, the update.

Trains a config (default: the shipped one; ``--config agents/configs/ppo_e2e.yaml`` for the end-to-end run) for
a few PPO iterations with timers around SB3's ``collect_rollouts`` and ``train`` and, inside the rollout,
around the env's ``step`` and the policy's forward pass.  Prints each share of the wall time and env steps
per second; these are shares measured in one process, so machine noise affects them less than absolute times.
``--cpu-time`` times with this process's CPU time instead of wall time (on a machine busy with other work).

``--kickstart`` kickstarts the policy first (the config's teacher), as ``tether-rl train`` does.

    python scripts/speed/profile_training.py [--config FILE] [--iterations 6] [--n-envs N] [--cpu-time] [--kickstart]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import torch

from agents.learning.config import default_config, load_config
from agents.learning.training import make_model, make_training_env
from agents.learning.training.envs import make_interface
from agents.learning.training.kickstart import kickstart

CLOCK = time.perf_counter


def timed(store: dict[str, float], key: str, func: Any) -> Any:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = CLOCK()
        try:
            return func(*args, **kwargs)
        finally:
            store[key] += CLOCK() - start

    return wrapper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", type=Path, default=None, help="YAML config (default: the shipped one)")
    parser.add_argument("--iterations", type=int, default=6, help="PPO iterations (rollout + update) to time")
    parser.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: the config's)")
    parser.add_argument("--cpu-time", action="store_true", help="time with CPU time instead of wall time")
    parser.add_argument("--kickstart", action="store_true", help="kickstart the policy first, as training does")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.cpu_time else time.perf_counter
    config = default_config() if args.config is None else load_config(args.config, base=default_config())
    if args.n_envs is not None:
        config = config.replace(n_envs=args.n_envs, batch_size=min(config.batch_size, config.n_steps * args.n_envs))
    torch.set_num_threads(config.torch_threads)
    env = make_training_env(config)
    with tempfile.TemporaryDirectory() as tmp:
        model = make_model(config, env, str(Path(tmp) / "tb"))
        if args.kickstart and config.kickstart != "none":  # realistic episodes (hand-overs) from the start
            kickstart(model, env, make_interface(config), config.kickstart, config.kickstart_steps,
                      config.kickstart_epochs, config.seed, reference=config.kickstart_reference or None)  # fmt: skip
        times: dict[str, float] = defaultdict(float)
        env.step_wait = timed(times, "env step (all wrappers, the interface, the objective)", env.step_wait)  # type: ignore[method-assign]
        model.policy.forward = timed(times, "policy inference in the rollout", model.policy.forward)  # type: ignore[method-assign]
        model.collect_rollouts = timed(times, "rollout", model.collect_rollouts)  # type: ignore[method-assign]
        model.train = timed(times, "PPO update", model.train)  # type: ignore[method-assign]
        steps = config.n_steps * config.n_envs
        model.learn(total_timesteps=steps)  # warm-up: numba compilation, first allocations
        times.clear()
        start = CLOCK()
        model.learn(total_timesteps=args.iterations * steps, reset_num_timesteps=False)
        wall = CLOCK() - start
    rollout = times.pop("rollout")
    env_time = times["env step (all wrappers, the interface, the objective)"]
    policy_time = times["policy inference in the rollout"]
    print(f"config: {args.config or 'shipped'}; {config.n_envs} envs x {config.n_steps} steps per rollout, "
          f"{args.iterations} iterations, {args.iterations * steps:,} env steps in {wall:.1f} s "
          f"({args.iterations * steps / wall:,.0f} env steps/s, {'CPU' if args.cpu_time else 'wall'} time)")
    rows = [
        ("env step (all wrappers, the interface, the objective)", env_time),
        ("policy inference in the rollout", policy_time),
        ("rest of the rollout (SB3 buffer, VecNormalize, callbacks)", rollout - env_time - policy_time),
        ("PPO update", times["PPO update"]),
        ("other", wall - rollout - times["PPO update"]),
    ]
    for name, seconds in rows:
        print(f"  {name:<60} {seconds:7.2f} s  {100 * seconds / wall:5.1f} %")


if __name__ == "__main__":
    main()
