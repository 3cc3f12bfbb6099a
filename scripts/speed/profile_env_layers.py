"""Where an env step of the training stack goes, layer by layer: microseconds per env step in each wrapper.

Builds the training env of a config (``agents.learning.training.make_training_env``: the shipped hybrid by
default, ``--config agents/configs/ppo_e2e.yaml`` for the end-to-end run), steps it with random actions (no
policy, no PPO update) and times every layer's ``step`` from SB3's ``VecNormalize`` down to the compiled step
kernel; a layer's own time is its time less the time of the layer inside it.  Each figure is the median
over ``--trials`` runs of ``--steps`` batched steps, in microseconds of this process's CPU time per env step
(per sub-env step: the batch's time over ``n_envs``); CPU time, not wall time, so that other processes on
the machine change the figures less.  Run it with ``PYTHONPATH`` at another tree (an exported git ref) for
that code's figures.

    python scripts/speed/profile_env_layers.py [--config FILE] [--steps 1000] [--trials 5]
"""

from __future__ import annotations

import timing  # noqa: F401  (first: keeps numpy and numba single-threaded)

# isort: split
import argparse
import statistics
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from agents.learning import hybrid
from agents.learning.config import default_config, load_config
from agents.learning.training import make_training_env


def _timed(store: dict[str, float], key: str, func: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        try:
            return func(*args, **kwargs)
        finally:
            store[key] += time.process_time() - start

    return wrapper


def instrument(env: Any, store: dict[str, float]) -> list[str]:
    """Timers around each layer's step (outermost first) and the step kernel; the layers' names."""
    names = [f"{type(env).__name__} (SB3)"]
    env.step_wait = _timed(store, names[0], env.step_wait)
    layer = env.venv
    names.append(f"{type(layer).__name__} (SB3 adapter)")
    layer.step_wait = _timed(store, names[-1], layer.step_wait)
    layer = layer.env
    while True:
        names.append(type(layer).__name__)
        layer.step = _timed(store, names[-1], layer.step)
        if not hasattr(layer, "env"):
            break
        layer = layer.env
    names.append("compiled step kernel")
    layer._step_kernel = _timed(store, names[-1], layer._step_kernel)
    hybrid.finish_with_yoyo = _timed(store, "simulated yo-yo finish (hybrid)", hybrid.finish_with_yoyo)
    return names


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", type=Path, default=None, help="YAML config (default: the shipped one)")
    parser.add_argument("--steps", type=int, default=1000, help="batched steps per trial")
    parser.add_argument("--trials", type=int, default=5, help="timed trials (the median is printed)")
    args = parser.parse_args()
    config = default_config() if args.config is None else load_config(args.config, base=default_config())
    env = make_training_env(config)
    env.seed(config.seed)
    env.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (args.steps, config.n_envs, 1)).astype(np.float32)
    for k in range(min(args.steps, 200)):  # warm-up: compilation, first episode ends
        env.step(actions[k])
    store: dict[str, float] = defaultdict(float)
    names = instrument(env, store)
    trials: dict[str, list[float]] = defaultdict(list)
    per_step = 1e6 / (args.steps * config.n_envs)
    for _ in range(args.trials):
        store.clear()
        for k in range(args.steps):
            env.step(actions[k])
        inclusive = [store[name] for name in names] + [0.0]
        for i, name in enumerate(names):
            own = inclusive[i] - inclusive[i + 1]
            if name == "HandoverObjective":
                own -= store["simulated yo-yo finish (hybrid)"]
                trials["simulated yo-yo finish (hybrid)"].append(store["simulated yo-yo finish (hybrid)"] * per_step)
            trials[name].append(own * per_step)
        trials["total"].append(inclusive[0] * per_step)
    print(f"config: {args.config or 'shipped'}; {config.n_envs} envs, {args.trials} trials of {args.steps} batched "
          "steps; microseconds of CPU time per env step (median), each layer's own time")  # fmt: skip
    for name, values in trials.items():
        print(f"  {name:<40} {statistics.median(values):7.2f} us")
    rate = 1e6 / statistics.median(trials["total"])
    print(f"  = {rate:,.0f} env steps per CPU second (env stack alone, random actions)")


if __name__ == "__main__":
    main()
