"""Every algorithm (PPO, SAC, TQC, CrossQ, RecurrentPPO): smoke training through the command line, its run
directory and model directory, evaluation in a fresh process, an interrupted off-policy run resumed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from agents.learning.algorithms import ALGOS, OFF_POLICY
from agents.learning.config import run_config
from agents.learning.model_dir import REPLAY_BUFFER_FILE
from agents.learning.training.train import train

ROOT = Path(__file__).resolve().parents[3]
H = 0.3  # orbits: short validation episodes
#: A few hundred steps of any algorithm: keys of one algorithm only are set per algorithm below.
TINY = f"""
total_timesteps: 512
n_envs: 4
eval_every: 256
eval_episodes: 2
checkpoint_every: 256
net_arch: [16, 16]
env: {{horizon_orbits: {H}}}
"""
OWN_KEYS = {
    "PPO": "kickstart: none\nn_steps: 64\nbatch_size: 128\nn_epochs: 1\n",
    "RecurrentPPO": "n_steps: 64\nbatch_size: 128\nn_epochs: 1\nlstm_hidden_size: 8\n",
    "SAC": "batch_size: 64\nlearning_starts: 128\nbuffer_size: 4096\n",
    "TQC": "batch_size: 64\nlearning_starts: 128\nbuffer_size: 4096\n",
    "CrossQ": "batch_size: 64\nlearning_starts: 128\nbuffer_size: 4096\n",
}


def _read(path: Path) -> Any:
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def runs(cli: Any, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One tiny run of each algorithm, through ``tether-rl train --algo NAME --config FILE``: the file is laid
    over the algorithm's shipped config (PPO's: the shipped hybrid; the others' are end-to-end)."""
    root = tmp_path_factory.mktemp("algos")
    out = {}
    for algo in ALGOS:
        config = root / f"{algo}.yaml"
        config.write_text(TINY + OWN_KEYS[algo])
        result = cli("train", "--algo", algo.lower(), "--config", config, "--out", root / algo, "--no-progress")
        assert result.code == 0, result.err
        assert result.err.startswith(f"training {algo} to 512 timesteps on 4 envs")
        out[algo] = root / algo
    return out


@pytest.mark.parametrize("algo", ALGOS)
def test_run_and_model_directories_record_the_algorithm(runs: dict[str, Path], algo: str) -> None:
    run = runs[algo]
    record = _read(run / "run.json")
    assert record["status"] == "completed" and record["config"]["algo"] == algo and record["timesteps_done"] == 512
    assert [r["timesteps"] for r in map(json.loads, (run / "evaluations.jsonl").read_text().splitlines())] == [256, 512]
    assert (run / "tensorboard" / f"{algo}_1").is_dir()
    meta = _read(run / "model" / "model.json")
    assert meta["algorithm"] == algo and meta["policy"]["net_arch"] == [16, 16]
    assert meta["policy"]["activation"] == ("relu" if algo in OFF_POLICY else "tanh")
    assert ("log_std_init" in meta["policy"]) == (algo not in OFF_POLICY)
    assert meta["env_id"] == ("TetherLibration-v0" if algo == "PPO" else "TetherLibrationCapture-v0")
    # Only an off-policy checkpoint keeps the replay buffer; the final and best models are for evaluating.
    checkpoints = sorted((run / "checkpoints").iterdir())
    assert [c.name for c in checkpoints] == ["step_0000000256", "step_0000000512"]
    for folder in (*checkpoints, run / "model", run / "best_model"):
        kept = folder.parent.name == "checkpoints" and algo in OFF_POLICY
        assert (folder / REPLAY_BUFFER_FILE).is_file() == kept, folder
        assert ("replay_buffer" in _read(folder / "model.json")["files"]) == kept


def test_each_model_evaluates_in_a_fresh_process(runs: dict[str, Path], tmp_path: Path) -> None:
    """``tether-rl evaluate`` of every saved model, in one new interpreter: nothing of the training process."""
    lines = [
        "import sys",
        "from agents.app.cli import main",
        *(f"assert main(['evaluate', '--policy', {str(runs[a] / 'model')!r}, '--episodes', '2', '--env', "
          f"'horizon_orbits={H}', '--json', {str(tmp_path / a)!r} + '.json', '--no-progress']) == 0"
          for a in ALGOS),
    ]  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", "\n".join(lines)], capture_output=True, text=True, cwd=ROOT,
                          timeout=600, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    for algo in ALGOS:
        result = _read(tmp_path / f"{algo}.json")
        assert result["n_episodes"] == 2 and len(result["episodes"]) == 2, algo


def test_each_model_acts_as_its_library_predicts(runs: dict[str, Path]) -> None:
    """LearnedPolicy's deterministic action is the SB3 / sb3-contrib model's own ``predict`` on the features,
    through the interface, step by step (RecurrentPPO: with the LSTM state carried, and reset where an episode
    starts)."""
    from agents.learning.algorithms import algorithm_class
    from agents.learning.policies import load_policy
    from tether_env import TetherLibrationVectorEnv, TetherParams

    params = TetherParams(horizon_orbits=H)
    obs0, _ = TetherLibrationVectorEnv(3, params=params).reset(seed=11)
    rng = np.random.default_rng(0)
    observations = [(obs0 + rng.normal(0, 0.05 * k, obs0.shape)).astype(np.float32) for k in range(4)]
    for algo in (*OFF_POLICY, "RecurrentPPO"):  # (PPO's run is the hybrid: its finisher takes over the action)
        policy = load_policy(runs[algo] / "model", params)
        library = algorithm_class(algo).load(runs[algo] / "model" / "model.zip", device="cpu")
        ours_state: Any = None
        sb3_state: Any = None
        for k, obs in enumerate(observations):
            starts = np.array([k == 0, k in (0, 2), k == 0])  # env 1 starts a new episode at step 2
            ours, ours_state = policy.predict(obs, state=ours_state, episode_start=starts)
            output, sb3_state = library.predict(policy.interface.features(obs), state=sb3_state,
                                                episode_start=starts, deterministic=True)  # fmt: skip
            expected = policy.interface.command(np.clip(output, -1, 1).astype(np.float64).reshape(-1, 1), obs)
            np.testing.assert_allclose(ours, expected.astype(np.float32), rtol=1e-5, atol=1e-6, err_msg=f"{algo} {k}")
        if algo == "RecurrentPPO":
            assert isinstance(ours_state.lstm, tuple) and ours_state.lstm[0].shape == (1, 3, 8)


class _InterruptAt(BaseCallback):
    def __init__(self, timesteps: int) -> None:
        super().__init__()
        self.at = timesteps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


class _AtStart(BaseCallback):
    """What the resumed model holds when training starts: its buffer position and entropy coefficient."""

    def _on_training_start(self) -> None:
        self.pos = int(self.model.replay_buffer.pos)  # type: ignore[attr-defined]
        self.log_ent_coef = float(self.model.log_ent_coef.item())  # type: ignore[attr-defined]

    def _on_step(self) -> bool:
        return True


def test_interrupted_sac_resumes_with_its_replay_buffer_and_temperature(tmp_path: Path) -> None:
    config = run_config(None, "SAC").replace(
        total_timesteps=512, n_envs=4, eval_every=0, checkpoint_every=0, net_arch=(16, 16), batch_size=64,
        learning_starts=128, buffer_size=4096, env={"horizon_orbits": H},
    )  # fmt: skip
    first = train(config, tmp_path / "run", progress=False, callbacks=[_InterruptAt(300)])
    assert first.interrupted and first.timesteps == 300 and first.checkpoint_dir is not None
    with np.load(first.checkpoint_dir / REPLAY_BUFFER_FILE) as saved:
        pos = int(saved["pos"])
        observations = saved["observations"].copy()
    # The interrupted step's transitions were not stored yet (SB3 stores them after the callbacks).
    assert pos == 300 // 4 - 1 and observations.shape == (pos, 4, 13)
    log_ent_coef = float(first.model.log_ent_coef.item())  # type: ignore[attr-defined]
    assert log_ent_coef != 0.0  # learned since its start at ln 1

    at_start = _AtStart()
    resumed = train(config, tmp_path / "run", resume=tmp_path / "run", progress=False, callbacks=[at_start])
    assert not resumed.interrupted and resumed.timesteps == 512
    assert at_start.pos == pos and at_start.log_ent_coef == pytest.approx(log_ent_coef)
    buffer = resumed.model.replay_buffer  # type: ignore[attr-defined]
    assert buffer.pos == pos + (512 - 300) // 4
    np.testing.assert_array_equal(buffer.observations[:pos], observations)
    record = _read(tmp_path / "run" / "run.json")
    assert [(s["timesteps_start"], s["timesteps_end"], s["status"]) for s in record["segments"]] == [
        (0, 300, "interrupted"), (300, 512, "completed")]  # fmt: skip


def test_off_policy_resume_needs_the_replay_buffer(cli: Any, runs: dict[str, Path], one_line_error: Any,
                                                   tmp_path: Path) -> None:  # fmt: skip
    one_line_error(cli("train", "--resume", runs["TQC"] / "model", "--timesteps", "1024", "--out", tmp_path / "a"),
                   "holds no replay buffer (replay_buffer.npz)", "checkpoint")  # fmt: skip
    import shutil

    broken = tmp_path / "run" / "checkpoints" / "step_0000000512"
    shutil.copytree(runs["TQC"] / "checkpoints" / "step_0000000512", broken)
    (broken / REPLAY_BUFFER_FILE).write_bytes(b"not a zip")
    one_line_error(cli("train", "--resume", broken, "--timesteps", "1024", "--out", tmp_path / "b"),
                   "is not a replay buffer file")  # fmt: skip
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_loaded_crossq_acts_in_evaluation_mode(runs: dict[str, Path]) -> None:
    """CrossQ's batch renormalization: the loaded actor, in evaluation mode, gives one action per observation
    whatever else is in the batch (its running statistics, not the batch's)."""
    from agents.learning.policies import load_policy
    from tether_env import TetherLibrationVectorEnv, TetherParams

    params = TetherParams(horizon_orbits=H)
    policy = load_policy(runs["CrossQ"] / "model", params)
    obs, _ = TetherLibrationVectorEnv(5, params=params).reset(seed=3)
    alone = np.concatenate([policy.predict(obs[i : i + 1])[0] for i in range(5)])
    together, _ = policy.predict(obs)
    np.testing.assert_allclose(together, alone, rtol=1e-5, atol=1e-6)
    assert not policy.network.training
