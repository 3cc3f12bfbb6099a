"""A fingerprint of short seeded PPO runs of the shipped configs: does a change leave PPO training as it was?

    python scripts/checks/ppo_fingerprint.py OUT.json [--work DIR]

For each shipped PPO config (``agents/configs/ppo_*.yaml``), train two whole rollouts (validating and
checkpointing after each, with a short kickstart), then resume the first checkpoint to three rollouts.  The
fingerprint holds, per config, a hash of the final policy weights of both runs, their validation rows (wall
times left out) and the model.json of the final model (its volatile entries left out).  Run it before and
after a change and compare the two files (``diff`` or ``cmp``): equal files mean the same numbers.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.learning.config import default_config, load_config  # noqa: E402
from agents.learning.training.train import policy_params_snapshot, train  # noqa: E402

CONFIGS = ("ppo_default", "ppo_e2e", "ppo_elastic", "ppo_measured")
VOLATILE = {"saved_at", "wall_time_s", "git_commit", "git_dirty", "command", "libraries", "package_version"}


def weights_hash(model: Any) -> str:
    digest = hashlib.sha256()
    for name, array in sorted(policy_params_snapshot(model).items()):
        digest.update(name.encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def rows(run: Path) -> list[dict[str, Any]]:
    lines = (run / "evaluations.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(line).items() if k != "wall_time_s"} for line in lines]


def stable(meta: Any) -> Any:
    if isinstance(meta, dict):
        return {k: stable(v) for k, v in meta.items() if k not in VOLATILE}
    return meta


def fingerprint(name: str, work: Path) -> dict[str, Any]:
    shipped = load_config(ROOT / "agents" / "configs" / f"{name}.yaml", base=default_config())
    rollout = shipped.n_steps * shipped.n_envs
    config = shipped.replace(total_timesteps=2 * rollout, eval_every=rollout, eval_episodes=3,
                             checkpoint_every=rollout, kickstart_steps=256, kickstart_epochs=2)  # fmt: skip
    first = train(config, work / name, progress=False, command="fingerprint")
    checkpoint = work / name / "checkpoints" / f"step_{rollout:010d}"
    resumed = train(config.replace(total_timesteps=3 * rollout), work / f"{name}-resumed", resume=checkpoint,
                    progress=False, command="fingerprint")  # fmt: skip
    return {
        "weights": weights_hash(first.model),
        "evaluations": rows(work / name),
        "model_json": stable(json.loads((work / name / "model" / "model.json").read_text())),
        "resumed_weights": weights_hash(resumed.model),
        "resumed_evaluations": rows(work / f"{name}-resumed"),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--work", type=Path, default=None, help="where the runs go (default: a temporary folder)")
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated config names")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        result = {}
        for name in args.configs.split(","):
            result[name] = fingerprint(name, work)
            print(f"{name}: weights {result[name]['weights'][:16]}, resumed {result[name]['resumed_weights'][:16]}")
    args.out.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
