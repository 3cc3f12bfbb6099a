#!/usr/bin/env python
"""Measure along an end-to-end training run what discriminates the causes of a late collapse of validation success.

    python scripts/studies/collapse_study.py runs/collapse/base_s0 [--episodes 100] [--out table.md]

For every checkpoint of the run directory (``checkpoints/step_*``, written every ``checkpoint_every`` steps)
it runs the validation episodes twice from the validation seeds, to the horizon with no early end at a held
capture (as validation judges):

* deterministic (the policy validation scores): the success rate; the roll amplitude at the first entry into
  the capture bounds, at the *held* capture (the step where the training env, which ends an episode once the
  bounds have held for ``capture_hold_orbits``, would have ended it), and at the horizon; the roll drift over
  the hold (orbits are the capture env's); the share of held captures that leave the bounds later; the mean
  |u| and |L - L_nom| after the hold;
* stochastic (the policy as it explores in training, with its own log_std): the held-capture rate (the
  training episodes' success), the roll at held capture, and the critic's error against the Monte-Carlo
  return of the normalized rewards up to the held capture (what its targets are, up to GAE).

The table also carries the policy's log_std and, from the run's TensorBoard events, the mean approx_kl,
clip_fraction and explained_variance of the updates since the previous checkpoint.  Markdown to stdout
(and ``--out``); ``--json`` writes the numbers.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.learning.config import TrainConfig
from agents.learning.model_dir import read_model_meta
from agents.learning.policies import LearnedPolicy, load_model_dir
from tether_env import TetherLibrationVectorEnv
from tether_env.task.kernel import kernel_params

TB_TAGS = ("train/approx_kl", "train/clip_fraction", "train/explained_variance", "train/std")


def rollout(policy: LearnedPolicy, config: TrainConfig, n: int, seed: int, deterministic: bool,
            hold: int = 0) -> dict[str, Any]:  # fmt: skip
    """Per-step arrays (steps + 1, n) of one batch of validation episodes to the horizon (``hold`` > 0: each
    episode only to its held capture, where the training env ends it)."""
    params = replace(config.params(), capture_hold_orbits=0.0)
    env = TetherLibrationVectorEnv(n, params=params, scenario=config.scenario, reward=config.reward_config())
    obs, info = env.reset(seed=seed)
    steps = env.max_episode_steps
    shape = (steps + 1, n)
    out = {key: np.full(shape, np.nan) for key in ("roll", "pitch", "length_error", "u", "reward", "value")}
    out["captured"] = np.zeros(shape, dtype=bool)
    out["alive"] = np.zeros(shape, dtype=bool)
    out["roll"][0], out["pitch"][0], out["length_error"][0] = (info["roll_amplitude"], info["pitch_amplitude"],
                                                               info["length_error"])  # fmt: skip
    out["captured"][0] = info["captured"]
    out["alive"][0] = True
    alive = np.ones(n, dtype=bool)
    run = np.zeros(n, dtype=np.int64)
    network = policy.network
    generator = torch.Generator().manual_seed(seed)
    for k in range(1, steps + 1):
        with torch.no_grad():
            features = torch.as_tensor(policy.interface.features(obs))
            mean = network.action_net(network.mlp_extractor.forward_actor(features))
            value = network.predict_values(features)
            raw = mean if deterministic else mean + torch.exp(network.log_std) * torch.randn(
                mean.shape, generator=generator
            )
        u = np.clip(raw.numpy().astype(np.float64), -1.0, 1.0)
        out["value"][k - 1, alive] = value.numpy()[alive, 0]
        obs, reward, terminated, truncated, info = env.step(policy.interface.command(u, obs))
        out["u"][k, alive] = u[alive, 0]
        out["reward"][k, alive] = reward[alive]
        out["roll"][k, alive] = info["roll_amplitude"][alive]
        out["pitch"][k, alive] = info["pitch_amplitude"][alive]
        out["length_error"][k, alive] = info["length_error"][alive]
        out["captured"][k] = alive & info["captured"] & ~terminated
        out["alive"][k] = alive
        alive = alive & ~(terminated | truncated)
        run = np.where(out["captured"][k], run + 1, 0)
        if hold > 0:
            alive &= run < hold
        if not alive.any():
            break
    return out


def first_held(captured: np.ndarray, hold: int) -> np.ndarray:
    """Per episode, the first step at which the bounds have held for ``hold`` steps (-1: never)."""
    run = np.zeros(captured.shape[1], dtype=np.int64)
    held = np.full(captured.shape[1], -1)
    for k in range(captured.shape[0]):
        run = np.where(captured[k], run + 1, 0)
        held = np.where((held < 0) & (run >= hold), k, held)
    return held


def episode_table(r: dict[str, Any], hold: int) -> dict[str, np.ndarray]:
    """Per-episode quantities of a rollout."""
    captured, roll = r["captured"], r["roll"]
    n = captured.shape[1]
    cols = np.arange(n)
    entry = np.where(captured.any(axis=0), captured.argmax(axis=0), -1)
    held = first_held(captured, hold)
    last = r["alive"].sum(axis=0) - 1
    success = captured[last, cols] & (last == captured.shape[0] - 1)
    post = (np.arange(captured.shape[0])[:, None] > held[None, :]) & (held[None, :] >= 0) & r["alive"]
    left = np.where(held >= 0, (post & ~captured).any(axis=0), False)
    with warnings.catch_warnings():  # episodes with no held capture have no steps after it
        warnings.simplefilter("ignore", RuntimeWarning)
        u_post = np.nanmean(np.where(post, np.abs(r["u"]), np.nan), axis=0)
        dl_post = np.nanmean(np.where(post, np.abs(r["length_error"]), np.nan), axis=0)
    pick = lambda k: np.where(k >= 0, roll[np.maximum(k, 0), cols], np.nan)  # noqa: E731
    return {
        "success": success, "entry": entry, "held": held, "roll_entry": pick(entry), "roll_held": pick(held),
        "roll_final": roll[last, cols], "left_after_hold": left, "u_post": u_post, "dl_post": dl_post,
        "roll_hold_start": pick(np.where(held >= 0, held - hold + 1, -1)),
    }  # fmt: skip


def return_parts(r: dict[str, Any], held: np.ndarray, config: TrainConfig) -> dict[str, float]:
    """The training episode's return (to the held capture) in its parts, mean over the held episodes (orbits):
    the time outside the capture bounds and each log charge."""
    params, reward = config.params(), config.reward_config()
    k = kernel_params(params, reward)
    # Each charge starts at its capture bound (times the reward's charge floor, where a version has one).
    share = getattr(reward, "charge_floor", 1.0)
    floors = (share * params.capture_roll_amplitude, share * params.capture_pitch_amplitude,
              share * params.capture_length_error)  # fmt: skip
    parts = {"time_outside": [], "roll_charge": [], "pitch_charge": [], "length_charge": [], "return": []}
    for i in np.flatnonzero(held >= 0):
        window = slice(1, held[i] + 1)
        parts["time_outside"].append(k.step_orbits * float((~r["captured"][window, i]).sum()))
        for name, key, cost, floor, cap in (
            ("roll_charge", "roll", reward.roll_cost, floors[0], k.roll_log_cap),
            ("pitch_charge", "pitch", reward.pitch_cost, floors[1], k.pitch_log_cap),
            ("length_charge", "length_error", reward.length_cost, floors[2], k.length_log_cap),
        ):
            excess = np.minimum(cap, np.log(np.maximum(np.abs(r[key][window, i]), floor) / floor))
            parts[name].append(k.step_orbits * cost * float(excess.sum()))
        parts["return"].append(float(r["reward"][window, i].sum()))
    return {name: float(np.mean(v)) if v else math.nan for name, v in parts.items()}


def value_error(r: dict[str, Any], held: np.ndarray, gamma: float, scale: float, clip: float) -> tuple[float, float]:
    """The critic against the discounted normalized return to the held capture (the training episode's end):
    (RMS error over the RMS return, mean value minus mean return), over all steps before the held capture."""
    errors, returns, biases = [], [], []
    for i in np.flatnonzero(held >= 0):
        rewards = np.clip(r["reward"][1 : held[i] + 1, i] / scale, -clip, clip)
        g = np.zeros(len(rewards))
        acc = 0.0
        for j in range(len(rewards) - 1, -1, -1):
            acc = rewards[j] + gamma * acc
            g[j] = acc
        v = r["value"][: held[i], i]
        errors.append(v - g)
        returns.append(g)
    if not errors:
        return math.nan, math.nan
    e, g = np.concatenate(errors), np.concatenate(returns)
    biases.append(float(e.mean()))
    return float(np.sqrt(np.mean(e**2)) / np.sqrt(np.mean(g**2))), biases[0]


def tensorboard_means(run_dir: Path, windows: list[tuple[int, int]]) -> list[dict[str, float]]:
    """Mean of each TB_TAGS scalar over the updates in each (start, end] timestep window."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    scalars: dict[str, list[tuple[int, float]]] = {tag: [] for tag in TB_TAGS}
    for folder in sorted((run_dir / "tensorboard").glob("PPO_*")):
        acc = EventAccumulator(str(folder), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in TB_TAGS:
            if tag in acc.Tags()["scalars"]:
                scalars[tag] += [(e.step, e.value) for e in acc.Scalars(tag)]
    out = []
    for start, end in windows:
        row = {}
        for tag, events in scalars.items():
            values = [v for s, v in events if start < s <= end]
            row[tag.split("/")[1]] = float(np.mean(values)) if values else math.nan
        out.append(row)
    return out


def measure_checkpoint(model_dir: Path, episodes: int, seed: int) -> dict[str, float]:
    """The table's row of one checkpoint."""
    meta = read_model_meta(model_dir)
    config = TrainConfig.from_dict(meta["training"]["config"])
    policy = load_model_dir(model_dir, config.params(), sensing=config.sensing())
    hold = config.params().capture_hold_steps
    det_run = rollout(policy, config, episodes, seed, deterministic=True)
    det = episode_table(det_run, hold)
    parts = return_parts(det_run, det["held"], config)
    sto_run = rollout(policy, config, episodes, seed, deterministic=False, hold=hold)
    sto = episode_table(sto_run, hold)
    norm = json.loads((model_dir / "normalization.json").read_text())
    scale = math.sqrt(norm["ret_rms"]["var"] + norm["epsilon"])
    rel_error, bias = value_error(sto_run, sto["held"], config.gamma, scale, norm["clip_reward"])
    sto_parts = return_parts(sto_run, sto["held"], config)
    held = det["held"] >= 0
    hold_orbits = hold * config.params().control_interval / config.params().orbit_period
    med = lambda x: float(np.nanmedian(x)) if np.isfinite(x).any() else math.nan  # noqa: E731
    return {
        "timesteps": int(meta["training"]["timesteps"]),
        "log_std": float(policy.network.log_std.detach().numpy().ravel()[0]),
        "success": float(det["success"].mean()),
        "held_rate": float(held.mean()),
        "roll_entry_median": med(det["roll_entry"]),
        "roll_held_median": med(det["roll_held"]),
        "roll_held_p90": float(np.nanquantile(det["roll_held"], 0.9)) if held.any() else math.nan,
        "roll_drift_per_orbit": med((det["roll_held"] - det["roll_hold_start"]) / hold_orbits),
        "roll_final_median": med(det["roll_final"]),
        "roll_final_p10": float(np.nanquantile(det["roll_final"], 0.1)),
        "roll_final_p90": float(np.nanquantile(det["roll_final"], 0.9)),
        "left_after_hold": float(det["left_after_hold"][held].mean()) if held.any() else math.nan,
        "u_after_hold": med(det["u_post"]),
        "dl_after_hold_m": med(det["dl_post"]),
        "stochastic_held_rate": float((sto["held"] >= 0).mean()),
        "stochastic_roll_held_median": med(sto["roll_held"]),
        "value_rel_rms_error": rel_error,
        "value_bias": bias,
        **{f"train_{name}": value for name, value in parts.items()},
        **{f"stochastic_{name}": value for name, value in sto_parts.items()},
    }


COLUMNS = (
    ("timesteps", "step", "{:,}"), ("success", "val. success", "{:.2f}"), ("held_rate", "held 1 orbit", "{:.2f}"),
    ("log_std", "log_std", "{:.2f}"), ("roll_entry_median", "roll at entry", "{:.4f}"),
    ("roll_held_median", "roll at held", "{:.4f}"), ("roll_held_p90", "p90", "{:.4f}"),
    ("roll_drift_per_orbit", "drift/orbit in hold", "{:+.5f}"), ("roll_final_median", "roll at 12 orbits", "{:.4f}"),
    ("roll_final_p10", "p10", "{:.4f}"), ("roll_final_p90", "p90", "{:.4f}"),
    ("left_after_hold", "left after hold", "{:.2f}"), ("u_after_hold", "abs u after", "{:.3f}"),
    ("dl_after_hold_m", "abs dL after (m)", "{:.2f}"), ("stochastic_held_rate", "stoch. held", "{:.2f}"),
    ("stochastic_roll_held_median", "stoch. roll at held", "{:.4f}"),
    ("value_rel_rms_error", "value rel. err", "{:.2f}"), ("value_bias", "value bias", "{:+.3f}"),
    ("train_return", "return to held", "{:.3f}"), ("train_time_outside", "time outside", "{:.3f}"),
    ("train_roll_charge", "roll charge", "{:.3f}"), ("train_pitch_charge", "pitch charge", "{:.3f}"),
    ("train_length_charge", "length charge", "{:.3f}"), ("stochastic_return", "stoch. return to held", "{:.3f}"),
    ("stochastic_time_outside", "stoch. time outside", "{:.3f}"),
    ("approx_kl", "approx_kl", "{:.2e}"), ("clip_fraction", "clip frac", "{:.3f}"),
    ("explained_variance", "expl. var", "{:.2f}"),
)  # fmt: skip


def markdown(rows: list[dict[str, float]]) -> str:
    lines = ["| " + " | ".join(c[1] for c in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for row in rows:
        cells = [fmt.format(row[key]) if key in row and not _nan(row[key]) else "-" for key, _, fmt in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _nan(x: Any) -> bool:
    return isinstance(x, float) and math.isnan(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a training run directory with checkpoints/step_*")
    parser.add_argument("--episodes", type=int, default=100, help="validation episodes per checkpoint (default 100)")
    parser.add_argument("--seed", type=int, default=None, help="first episode seed (default: the run's eval_seed)")
    parser.add_argument("--out", type=Path, default=None, help="also write the markdown table here")
    parser.add_argument("--json", type=Path, default=None,
                        help="the rows as JSON (default RUN/collapse_study.json; checkpoints already there are reused)")
    args = parser.parse_args()
    checkpoints = sorted(p for p in (args.run / "checkpoints").glob("step_*") if p.is_dir())
    if not checkpoints:
        parser.error(f"{args.run} has no checkpoints/step_* (train with checkpoint_every > 0)")
    json_path = args.json if args.json is not None else args.run / "collapse_study.json"
    done = {r["checkpoint"]: r for r in json.loads(json_path.read_text())} if json_path.is_file() else {}
    torch.set_num_threads(1)
    rows = []
    for path in checkpoints:
        meta = read_model_meta(path)
        seed = args.seed if args.seed is not None else int(meta["training"]["config"]["eval_seed"])
        if path.name in done and done[path.name].get("episodes") == args.episodes:
            rows.append(done[path.name])
            continue
        row = measure_checkpoint(path, args.episodes, seed)
        rows.append({"checkpoint": path.name, "episodes": args.episodes, "seed": seed, **row})
        print(f"{path.name}: success {rows[-1]['success']:.2f}", flush=True)
        json_path.write_text(json.dumps(rows, indent=1) + "\n")
    steps = [0] + [int(r["timesteps"]) for r in rows]
    for row, tb in zip(rows, tensorboard_means(args.run, list(itertools.pairwise(steps))), strict=True):
        row.update(tb)
    table = markdown(rows)
    print(table)
    if args.out is not None:
        args.out.write_text(table)
    json_path.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
