"""Sizing options, integers, output folders and help: one line, exit 2, nothing written, before any work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from agents.values import as_int

ROOT = Path(__file__).resolve().parents[3]


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# -- sizes -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["reproduce", "--phases", "1e9"], ["--phases", "must be at most 256"]),
        (["reproduce", "--phases", "257"], ["--phases", "must be at most 256"]),
        (["reproduce", "--orbits", "1e9"], ["--orbits", "must be at most 120"]),
        (["simulate", "--orbits", "1e9"], ["--orbits", "must be at most 1,000"]),
        (["simulate", "--orbits", "2e4"], ["--orbits", "must be at most 1,000"]),
        (["evaluate", "--observation", "measured", "--sensor-history", "1e9"], ["--sensor-history", "at most 10,000"]),
        (["evaluate", "--episodes", "1e99"], ["--episodes", "must be at most 100,000"]),
        (["benchmark", "--episodes", "100001"], ["--episodes", "must be at most 100,000"]),
        (["robustness", "--episodes", "1e9"], ["--episodes", "must be at most 100,000"]),
        (["optimal", "--episodes", "1e9"], ["--episodes", "must be at most 10,000"]),
        (["optimal", "--max-solve-time", "1e99"], ["--max-solve-time", "must be at most 86,400"]),
        (["train", "--n-envs", "1e9"], ["--n-envs", "must be at most 1,024"]),
        (["train", "--n-envs", "100000"], ["--n-envs", "must be at most 1,024"]),
        (["train", "--timesteps", "1e99"], ["--timesteps", "must be at most 1,000,000,000"]),
        (["train", "--seed", "4294967296"], ["--seed", "must be at most 4,294,967,295"]),
        (["train", "--seed", "1e30"], ["--seed", "must be at most 4,294,967,295"]),
        (["evaluate", "--seed", "9007199254740993"], ["--seed", "must be at most 4,294,967,295"]),
        (["evaluate", "--seed", "1.5"], ["--seed", "must be a non-negative integer, got '1.5'"]),
        (["evaluate", "--episodes", "1e999999999"], ["--episodes", "too large"]),
        (["train", "--seeds", "0-1000000000"], ["--seeds", "at most 100 in one sweep"]),
        (["train", "--seeds", "4294967296"], ["--seeds", "above 4,294,967,295"]),
        (["train", "--seeds", "0", "--max-concurrent", "1e6"], ["--max-concurrent", "must be at most 256"]),
        (["train", "--seeds", "0", "--benchmark-episodes", "1e9"], ["--benchmark-episodes", "at most 100,000"]),
    ],
)
def test_sizes_above_their_bound_are_refused(
    cli: Any, one_line_error: Any, tmp_path: Path, args: list[str], fragments: list[str]
) -> None:
    out = tmp_path / "out"
    command = args[0]
    outputs = {"simulate": ["--plot", out / "p.png"], "evaluate": ["--json", out / "e.json"]}
    result = cli(*args, *outputs.get(command, ["--out", out]))
    one_line_error(result, *fragments)
    assert "overlap" not in result.err
    assert not out.exists()


def test_optimal_decision_steps_fit_the_capture_window(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    pytest.importorskip("casadi")
    out = tmp_path / "out"
    one_line_error(cli("optimal", "--decision-steps", "1e9", "--out", out), "--decision-steps", "at most 1,612")
    assert not out.exists()


def test_bounds_are_in_the_help(cli: Any) -> None:
    for command, bound in (("reproduce", "at most 256"), ("simulate", "at most 1,000"), ("evaluate", "at most 100,000"),
                           ("evaluate", "at most 10,000"), ("train", "at most 1,024"),
                           ("train", "at most 1,000,000,000"), ("train", "at most 4,294,967,295")):  # fmt: skip
        text = " ".join(cli(command, "--help").out.split())
        assert bound in text, (command, bound)


def test_api_bounds() -> None:
    from agents.app.reproduce import MAX_PHASES, reproduce
    from agents.app.simulate import MAX_ORBITS, run_simulation

    with pytest.raises(ValueError, match="n_phases"):
        reproduce(Path("/nonexistent/never-written"), n_phases=MAX_PHASES + 1)
    with pytest.raises(ValueError, match="orbits must be at most"):
        run_simulation(orbits=MAX_ORBITS * 2)


# -- integers ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "value"),
    [("12", 12), ("1_000", 1000), ("1e6", 10**6), ("2.5e3", 2500), ("4.294967295e9", 2**32 - 1),
     ("9007199254740993", 9007199254740993), ("9.007199254740993e15", 9007199254740993), ("-0", 0)],
)  # fmt: skip
def test_integer_text_is_read_exactly(text: str, value: int) -> None:
    assert as_int("n", text) == value


@pytest.mark.parametrize(
    ("text", "message"),
    [("2.5", "must be an integer"), ("1e-3", "must be an integer"), ("nan", "must be finite"),
     ("inf", "must be finite"), ("lots", "must be a number"), ("1e999999999", "too large"), ("9" * 200, "too large")],
)  # fmt: skip
def test_integer_text_refused(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        as_int("n", text)


def test_train_keeps_integers_exactly(cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The largest seed and '1e6'-style timesteps reach the trainer unchanged (the trainer is stubbed)."""
    from agents.learning import training

    seen: dict[str, Any] = {}

    def fake_train(config: Any, out: Path, **kwargs: Any) -> Any:
        seen["config"] = config
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "train", fake_train)
    cli("train", "--seed", "4294967295", "--timesteps", "1e6", "--n-envs", "1.6e1", "--out", tmp_path / "r")
    config = seen["config"]
    assert (config.seed, config.total_timesteps, config.n_envs) == (4294967295, 1_000_000, 16)


@pytest.mark.parametrize(
    ("yaml", "fragment"),
    [("seed: 4294967296\n", "seed must be at most 4,294,967,295"), ("n_envs: 2000\n", "n_envs must be in [1, 1,024]"),
     ("total_timesteps: 1e12\n", "total_timesteps must be at most 1,000,000,000")],
)  # fmt: skip
def test_config_values_are_bounded_before_config_yaml(
    cli: Any, one_line_error: Any, tmp_path: Path, yaml: str, fragment: str
) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(yaml)
    out = tmp_path / "run"
    one_line_error(cli("train", "--config", path, "--out", out), fragment)
    assert not out.exists()


def test_vector_env_reset_refuses_a_float_seed() -> None:
    from tether_env import TetherLibrationVectorEnv

    env = TetherLibrationVectorEnv(num_envs=2)
    for seed in (1.5, -1, [0, 1.5], "3"):
        with pytest.raises(ValueError, match="seed") as info:
            env.reset(seed=seed)  # type: ignore[arg-type]
        assert "\n" not in str(info.value)
    obs_list, _ = env.reset(seed=[4, None])
    obs_int, _ = env.reset(seed=4)
    assert (obs_list[0] == obs_int[0]).all()


# -- checking before writing -------------------------------------------------------------------


def test_sweep_options_need_seeds(cli: Any, one_line_error: Any, tmp_path: Path) -> None:
    out = tmp_path / "r"
    one_line_error(cli("train", "--address", "ray://x:1", "--out", out), "--address needs --seeds")
    one_line_error(cli("train", "--max-concurrent", "2", "--out", out), "--max-concurrent needs --seeds")
    one_line_error(cli("train", "--benchmark-episodes", "5", "--out", out), "--benchmark-episodes needs --seeds")
    assert not out.exists()


def test_resume_without_normalization_writes_nothing(
    cli: Any, one_line_error: Any, smoke_run: Path, tmp_path: Path
) -> None:
    import shutil

    ckpt = tmp_path / "ckpt"
    shutil.copytree(smoke_run / "checkpoints" / "step_0000002048", ckpt)
    (ckpt / "normalization.json").unlink()
    out = tmp_path / "continued"
    one_line_error(cli("train", "--resume", ckpt, "--timesteps", "8192", "--out", out), "normalization.json")
    assert not out.exists()


@pytest.mark.parametrize("command", ["benchmark", "robustness", "reproduce", "optimal"])
def test_out_holding_other_files_is_refused(cli: Any, one_line_error: Any, tmp_path: Path, command: str) -> None:
    """As train: a non-empty --out that holds no output of the command is refused unless --force."""
    one_line_error(cli(command, "--out", "/"), "--out /", f"holds no {command} output", "--force")
    (tmp_path / "notes.txt").write_text("mine")
    one_line_error(cli(command, "--out", tmp_path), f"holds no {command} output")
    assert _files(tmp_path) == ["notes.txt"]


def test_benchmark_out_with_force_or_an_earlier_benchmark(
    cli: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from agents.app.benchmark import run

    class RanError(Exception):
        pass

    def fake_run(*args: Any, **kwargs: Any) -> Any:
        raise RanError

    monkeypatch.setattr(run, "run_benchmark", fake_run)
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(RanError):
        cli("benchmark", "--out", tmp_path, "--force")
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "summary.md").write_text("an earlier benchmark")
    with pytest.raises(RanError):
        cli("benchmark", "--out", earlier)


# -- messages ----------------------------------------------------------------------------------


def test_evaluate_into_a_closed_pipe_exits_141() -> None:
    """With stdout buffered (no PYTHONUNBUFFERED), as in a user's shell."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    read, write = os.pipe()
    os.close(read)  # the reader went away before the first line
    try:
        done = subprocess.run(
            [sys.executable, "-m", "agents.app.cli", "evaluate", "--policy", "zero", "--episodes", "1",
             "--env", "horizon_orbits=0.05", "--no-progress"],
            stdout=write, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT, check=False,
        )  # fmt: skip
    finally:
        os.close(write)
    assert done.returncode == 141, done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr


def test_only_actionable_notes_are_printed(capsys: pytest.CaptureFixture[str]) -> None:
    from agents.app.commands.common import print_notes

    notes = ["capture_hold_orbits=1.0 (this env: 0.0)", "horizon_orbits=0.5 (this env: 12.0)",
             "tether_model='rigid' (this env: 'elastic')", "sensor angle_noise_std=0.001 (this run: 0.003)"]
    print_notes("m", notes)
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "tether-rl: note: m was trained with tether_model='rigid' (this env: 'elastic')",
        "tether-rl: note: m was trained with sensor angle_noise_std=0.001 (this run: 0.003)",
    ]


def test_ppo_e2e_prints_no_note(cli: Any) -> None:
    result = cli("evaluate", "--policy", "ppo_e2e", "--episodes", "1", "--env", "horizon_orbits=0.05", "--no-progress")
    assert result.code == 0, result.err
    assert "note:" not in result.err


# -- help --------------------------------------------------------------------------------------


def test_help_lists_the_real_policies_and_defaults(cli: Any) -> None:
    from agents.app.benchmark.run import DEFAULT_POLICIES
    from agents.learning.policies import POLICY_NAMES

    def text(*args: str) -> str:
        result = cli(*args, "--help")
        assert result.code == 0
        return " ".join(result.out.split())

    bench = text("benchmark")
    assert f"default: {', '.join(DEFAULT_POLICIES[:-1])} and {DEFAULT_POLICIES[-1]}" in bench
    evaluate = text("evaluate")
    assert "{" + ",".join((*POLICY_NAMES, "PATH")) + "}" in evaluate
    for name in POLICY_NAMES:
        assert name in evaluate.split("--episodes")[0]
    for command in ("robustness", "optimal"):
        assert "['" not in text(command) and "default: yoyo,ppo" in text(command)
    assert text("optimal").count("yoyo,ppo,ppo_e2e") == 1
    train = text("train")
    for default in ("the shipped config's 2,000,000", "the shipped config's 0", "the shipped config's 32",
                    "the shipped ppo_default.yaml"):  # fmt: skip
        assert default in train, default
