"""PPO training throughput of this tree against a git ref (default ``main``), side by side, and their identity.

The OLD setting is the code at ``--ref`` (exported once with ``git archive`` to a cache folder, numba compiling
its own kernels there on first use), the NEW one this working tree.  Each runs in a worker process of its own
(the two code bases cannot share one interpreter: they are the same packages); the script drives both, one
at a time, alternating their trials, so that machine noise falls on both alike.  Per shipped config
(``agents/configs/ppo_default.yaml``, the hybrid; ``agents/configs/ppo_e2e.yaml``, end to end) it prints the
env steps per second of each (SB3 ``learn()`` of whole rollouts, env and PPO update together, the config's
``n_envs``, one torch thread) and the ratio NEW / OLD of the medians.  ``--env-only`` times the env stack
alone too (random actions, no policy).  The model is kickstarted first, as ``tether-rl train`` does (the
config's ``kickstart``; ``--no-kickstart``: PPO from a fresh policy; ``--kickstart-steps`` and
``--kickstart-epochs`` shorten it, on a busy machine).  Each figure is given per second of wall
time and per second of the worker's CPU time (the steadier one on a machine busy with other work).
``--own-configs`` gives each tree its own copy of the config file (the OLD setting as it was shipped then,
against this tree's).  ``--check`` trains each config (the kickstart, then ``--check-rollouts`` rollouts) from
its seed in both trees and compares the policy's weights and the reward-normalization statistics bit for bit.

    python scripts/speed/bench_throughput.py [--ref main] [--trials 5] [--iterations 1] [--env-only] [--check] [--pin]
                                             [--own-configs]
                                             [--no-kickstart | --kickstart-steps N --kickstart-epochs E]
"""

from __future__ import annotations

import timing  # first: keeps numpy and numba single-threaded

# isort: split
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = {"ppo_default": "agents/configs/ppo_default.yaml", "ppo_e2e": "agents/configs/ppo_e2e.yaml"}
REPLY = "@@bench "


# -- worker side: runs in the tree given by PYTHONPATH -------------------------------------------------------


class Worker:
    """One config's model and env stack, in the code base this process imports."""

    def __init__(self, config_path: str, kickstart: bool, kickstart_steps: int, kickstart_epochs: int) -> None:
        import torch

        from agents.learning.config import default_config, load_config

        config = load_config(Path(config_path), base=default_config())
        shorter = {"kickstart_steps": kickstart_steps, "kickstart_epochs": kickstart_epochs}
        self.config = config.replace(**{k: v for k, v in shorter.items() if v})  # 0: the config's
        torch.set_num_threads(self.config.torch_threads)
        self.rollout = self.config.n_steps * self.config.n_envs
        self.kickstart = kickstart
        self.model: Any = None
        self.env: Any = None

    def _make_model(self) -> Any:
        """A fresh model on a fresh env stack, kickstarted as ``tether-rl train`` does (unless ``--no-kickstart``)."""
        from agents.learning.training import make_model, make_training_env

        env = make_training_env(self.config)
        model = make_model(self.config, env, tensorboard_log=None)
        if self.kickstart and self.config.kickstart != "none":
            from agents.learning.training.envs import make_interface
            from agents.learning.training.kickstart import kickstart

            c = self.config
            kickstart(model, env, make_interface(c), c.kickstart, c.kickstart_steps, c.kickstart_epochs, c.seed,
                      reference=c.kickstart_reference or None)  # fmt: skip
        return model

    def learn_rate(self, iterations: int) -> list[float]:
        if self.model is None:
            self.model = self._make_model()
            self.model.learn(total_timesteps=self.rollout, progress_bar=False)  # warm-up
        steps = iterations * self.rollout
        return _rates(steps, lambda: self.model.learn(total_timesteps=steps, reset_num_timesteps=False,
                                                      progress_bar=False))  # fmt: skip

    def env_rate(self, steps: int) -> list[float]:
        import numpy as np

        from agents.learning.training import make_training_env

        if self.env is None:
            self.env = make_training_env(self.config)
            self.env.seed(self.config.seed)
            self.env.reset()
            self.actions = np.random.default_rng(0).uniform(-1, 1, (steps, self.config.n_envs, 1)).astype(np.float32)
            for action in self.actions[:200]:
                self.env.step(action)

        def run() -> None:
            for action in self.actions[:steps]:
                self.env.step(action)

        return _rates(steps * self.config.n_envs, run)

    def weights(self, rollouts: int, out: str) -> dict[str, Any]:
        import numpy as np

        model = self._make_model()
        model.learn(total_timesteps=rollouts * self.rollout, progress_bar=False)
        arrays = {f"policy/{k}": v.detach().cpu().numpy() for k, v in model.policy.state_dict().items()}
        env = model.get_env()
        if hasattr(env, "ret_rms"):
            arrays.update({"ret_rms/mean": np.asarray(env.ret_rms.mean), "ret_rms/var": np.asarray(env.ret_rms.var)})
        np.savez(out, **arrays)
        return {"path": out, "timesteps": int(model.num_timesteps)}


def _rates(steps: int, run: Any) -> list[float]:
    """Env steps per second of wall time and per second of this process's CPU time, of ``run()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return [steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)]


def worker_main(pin: bool) -> None:
    if pin:
        timing.pin_to_one_core()
    workers: dict[str, Worker] = {}
    for line in sys.stdin:
        request = json.loads(line)
        op, config = request["op"], request["config"]
        if config not in workers:
            workers[config] = Worker(config, request["kickstart"], request["kickstart_steps"],
                                     request["kickstart_epochs"])  # fmt: skip
        worker = workers[config]
        if op == "learn":
            reply: Any = worker.learn_rate(request["iterations"])
        elif op == "env":
            reply = worker.env_rate(request["steps"])
        else:
            reply = worker.weights(request["rollouts"], request["out"])
        print(REPLY + json.dumps(reply), flush=True)


# -- driver side -------------------------------------------------------------------------------------------


def export_ref(ref: str, cache: Path) -> Path:
    """The tree of git ``ref`` in ``cache``/<commit> (exported once; numba's cache lives there too)."""
    commit = subprocess.run(["git", "rev-parse", ref], cwd=ROOT, check=True, capture_output=True, text=True)
    tree = cache / commit.stdout.strip()
    if not (tree / "agents").is_dir():
        tree.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", commit.stdout.strip()], cwd=ROOT, check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    return tree


class Remote:
    """A worker process on one code base, asked one thing at a time."""

    def __init__(self, tree: Path, pin: bool) -> None:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        command = [sys.executable, __file__, "--worker", *(["--pin"] if pin else [])]
        self.proc = subprocess.Popen(command, cwd=tree, env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)  # fmt: skip

    def ask(self, **request: Any) -> Any:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        for line in self.proc.stdout:
            if line.startswith(REPLY):
                return json.loads(line[len(REPLY) :])
        raise RuntimeError(f"the worker exited (code {self.proc.wait()})")

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()


def side_by_side(remotes: dict[str, Remote], trials: int, **request: Any) -> dict[str, list[list[float]]]:
    """Alternating trials (the order rotating), after one untimed warm-up of each: per code base, the
    trials' [wall, CPU] rates."""
    for remote in remotes.values():
        remote.ask(**request)
    rates: dict[str, list[list[float]]] = {name: [] for name in remotes}
    names = list(remotes)
    for t in range(trials):
        for name in names[t % 2 :] + names[: t % 2]:
            rates[name].append(remotes[name].ask(**request))
    return rates


def report(label: str, rates: dict[str, list[list[float]]]) -> None:
    """Medians of the wall-time and CPU-time rates of each code base, and their ratios new / old."""
    for k, clock in enumerate(("wall", "CPU")):
        medians = {}
        for name, trials in rates.items():
            values = [trial[k] for trial in trials]
            medians[name] = statistics.median(values)
            runs = ", ".join(f"{v:,.0f}" for v in values)
            print(f"  {label} {name}: median {medians[name]:>8,.0f} env steps per {clock} second  (trials: {runs})")
        print(f"  {label} ratio new / old ({clock} time): {medians['new'] / medians['old']:.2f}")


def check(remotes: dict[str, Remote], common: dict[str, Any], rollouts: int) -> bool:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        files = {name: r.ask(op="weights", rollouts=rollouts, out=f"{tmp}/{name}.npz", **common)
                 for name, r in remotes.items()}  # fmt: skip
        old, new = (np.load(files[name]["path"]) for name in ("old", "new"))
        same = sorted(old.files) == sorted(new.files)
        worst = 0.0
        for key in old.files:
            if key in new.files:
                same &= bool(np.array_equal(old[key], new[key]))
                worst = max(worst, float(np.max(np.abs(old[key] - new[key]))))
    verdict = "bit-identical" if same else f"DIFFERENT (largest difference {worst:.3g})"
    start = f"the kickstart ({common['kickstart_steps'] or 'config'} steps) and " if common["kickstart"] else ""
    print(f"  weights and reward normalization after {start}{rollouts} PPO rollouts "
          f"({files['new']['timesteps']:,} steps): {verdict}")  # fmt: skip
    return same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--ref", default="main", help="git ref of the OLD code (default: main)")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "tether-rl-bench-ref",
                        help="folder of the exported refs")  # fmt: skip
    parser.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    parser.add_argument("--trials", type=int, default=5, help="timed trials of each code base per config")
    parser.add_argument("--iterations", type=int, default=1, help="PPO iterations (rollout + update) per trial")
    parser.add_argument("--env-only", action="store_true", help="also time the env stack alone")
    parser.add_argument("--env-steps", type=int, default=1000, help="batched steps per env-only trial")
    parser.add_argument("--check", action="store_true", help="compare trained weights instead of timing")
    parser.add_argument("--check-rollouts", type=int, default=2, help="rollouts of the --check training")
    parser.add_argument("--pin", action="store_true", help="pin both workers to one CPU (on a quiet machine)")
    parser.add_argument("--own-configs", action="store_true",
                        help="each tree trains its own copy of the config (old code with its old settings)")
    parser.add_argument("--no-kickstart", action="store_true",
                        help="time PPO from a fresh policy (default: after the config's kickstart, as training does)")
    parser.add_argument("--kickstart-steps", type=int, default=0, help="kickstart rollout steps (0: the config's)")
    parser.add_argument("--kickstart-epochs", type=int, default=0, help="kickstart fit epochs (0: the config's)")
    args = parser.parse_args()
    if args.worker:
        worker_main(args.pin)
        return
    old_tree = export_ref(args.ref, args.cache)
    remotes = {"old": Remote(old_tree, args.pin), "new": Remote(ROOT, args.pin)}
    pinned = "both workers pinned to one CPU" if args.pin else "not pinned"
    print(f"old: {args.ref} ({old_tree.name[:10]}), new: this tree ({ROOT}); {pinned}")
    try:
        ok = True
        for name in args.configs:
            config = CONFIGS[name] if args.own_configs else str(ROOT / CONFIGS[name])  # relative: the worker's tree
            print(f"{name}:")
            common = {"config": config, "kickstart": not args.no_kickstart, "kickstart_steps": args.kickstart_steps,
                      "kickstart_epochs": args.kickstart_epochs}  # fmt: skip
            if args.check:
                ok &= check(remotes, common, args.check_rollouts)
                continue
            if args.env_only:
                report("env stack alone,", side_by_side(remotes, args.trials, op="env", steps=args.env_steps, **common))
            report(f"training ({args.iterations} PPO it.),",
                   side_by_side(remotes, args.trials, op="learn", iterations=args.iterations, **common))
    finally:
        for remote in remotes.values():
            remote.close()
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
