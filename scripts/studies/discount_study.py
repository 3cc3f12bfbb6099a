#!/usr/bin/env python
"""The return each checkpoint of an end-to-end run earns under the discount PPO optimizes, and undiscounted.

    PYTHONPATH=$PWD python scripts/studies/discount_study.py runs/collapse/base_s0 [--episodes 100] [--gamma 0.999]

For every checkpoint (``checkpoints/step_*``) it runs the validation episodes as the training env does (each to
its held capture, where that env ends it, or to the horizon), with the policy as it explores in training
(stochastic) and as validation scores it (deterministic), and reports the mean return undiscounted (what
validation's capture time and success reflect) and discounted with the run's ``gamma`` (what the PPO update
improves, its critic's target), with the discounted parts of the episode before and after 2 orbits.  A run
whose discounted return rises while its undiscounted return falls is being trained towards a worse policy by
its discount.  Markdown to stdout; ``--json`` writes the rows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from agents.learning.config import TrainConfig
from agents.learning.model_dir import read_model_meta
from agents.learning.policies import load_model_dir
from scripts.studies.collapse_study import first_held, rollout

EARLY_ORBITS = 2.0
"""The discounted return is split at this time: the approach (large charges) and the final settling."""


def episode_returns(r: dict[str, np.ndarray], hold: int, gamma: float, early_steps: int) -> dict[str, float]:
    """Mean over the episodes of the undiscounted and the discounted return (and its early and late parts)."""
    rewards = np.nan_to_num(r["reward"][1:], nan=0.0)  # steps after an episode's end carry no reward
    held = first_held(r["captured"], hold)
    steps = np.arange(1, rewards.shape[0] + 1)[:, None]
    within = np.where(held[None, :] >= 0, steps <= held[None, :], True)
    rewards = np.where(within, rewards, 0.0)
    weights = gamma ** (steps - 1)
    early = steps <= early_steps
    return {
        "held_rate": float((held >= 0).mean()),
        "return": float(rewards.sum(axis=0).mean()),
        "discounted": float((weights * rewards).sum(axis=0).mean()),
        "discounted_early": float((weights * rewards * early).sum(axis=0).mean()),
        "discounted_late": float((weights * rewards * ~early).sum(axis=0).mean()),
    }


def measure(model_dir: Path, episodes: int, gamma: float | None) -> dict[str, float]:
    meta = read_model_meta(model_dir)
    config = TrainConfig.from_dict(meta["training"]["config"])
    params = config.params()
    policy = load_model_dir(model_dir, params, sensing=config.sensing())
    hold = params.capture_hold_steps
    g = config.gamma if gamma is None else gamma
    early_steps = round(EARLY_ORBITS * params.orbit_period / params.control_interval)
    row: dict[str, float] = {"timesteps": int(meta["training"]["timesteps"]), "gamma": g}
    for name, deterministic in (("det", True), ("sto", False)):
        r = rollout(policy, config, episodes, config.eval_seed, deterministic=deterministic, hold=hold)
        row.update({f"{name}_{key}": value for key, value in episode_returns(r, hold, g, early_steps).items()})
    return row


KEYS = ("held_rate", "return", "discounted", "discounted_early", "discounted_late")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--gamma", type=float, default=None, help="discount (default: the run's gamma)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    header = "| step | " + " | ".join(f"{m} {k}" for m in ("det", "sto") for k in KEYS) + " |"
    print(header + "\n|" + "---|" * (1 + 2 * len(KEYS)), flush=True)
    for path in sorted(p for p in (args.run / "checkpoints").glob("step_*") if p.is_dir()):
        row = measure(path, args.episodes, args.gamma)
        rows.append(row)
        cells = [f"{row[f'{m}_{k}']:.4f}" for m in ("det", "sto") for k in KEYS]
        print(f"| {row['timesteps']:,} | " + " | ".join(cells) + " |", flush=True)
        if args.json is not None:
            args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
