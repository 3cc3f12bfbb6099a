"""Shared fixtures of the agents tests: a CLI runner and one smoke-trained model."""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from agents.app.cli import main

#: A short horizon keeps evaluation episodes cheap (0.5 orbit = 323 steps of 10 s).
SHORT_HORIZON = 0.5
# The plain agent (no hybrid: the env's own reward), so that the tests below can check its actions by
# hand; the shipped hybrid config is smoke-trained through the CLI in test_cli_agents.py.
SMOKE_CONFIG = f"""
base_policy: none
total_timesteps: 4096
n_envs: 8
n_steps: 64
batch_size: 256
n_epochs: 2
eval_every: 2048
eval_episodes: 3
checkpoint_every: 2048
env: {{horizon_orbits: {SHORT_HORIZON}}}
"""


@dataclass
class CliResult:
    code: int
    out: str
    err: str


def run_cli(*args: str) -> CliResult:
    """Run ``tether-rl ARGS`` in this process; capture exit code, stdout and stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse usage errors
            code = int(exc.code or 0)
    return CliResult(code, out.getvalue(), err.getvalue())


def read_json(path: Path) -> Any:
    return json.loads(Path(path).read_text())


def assert_one_line_error(result: CliResult, *fragments: str) -> None:
    """Exit status 2, one line on stderr containing every fragment, and no traceback."""
    assert result.code == 2, (result.code, result.err)
    assert "Traceback" not in result.err and "Traceback" not in result.out
    lines = [line for line in result.err.splitlines() if line.strip()]
    assert len(lines) == 1, result.err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture(scope="session")
def one_line_error() -> Callable[..., None]:
    """``one_line_error(result, *fragments)``: see :func:`assert_one_line_error`."""
    return assert_one_line_error


@pytest.fixture(scope="session")
def cli() -> Callable[..., CliResult]:
    return run_cli


@pytest.fixture(scope="session")
def smoke_config_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("config") / "smoke.yaml"
    path.write_text(SMOKE_CONFIG)
    return path


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory: pytest.TempPathFactory, smoke_config_file: Path) -> Path:
    """A run directory made by ``tether-rl train`` with the smoke config (a few thousand steps)."""
    run_dir = tmp_path_factory.mktemp("runs") / "smoke"
    result = run_cli("train", "--config", smoke_config_file, "--out", run_dir, "--no-progress", "--seed", "3")
    assert result.code == 0, result.err
    return run_dir


@pytest.fixture(scope="session")
def smoke_model(smoke_run: Path) -> Path:
    return smoke_run / "model"


@pytest.fixture(autouse=True)
def _sb3_log_dir(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """SB3 makes a log folder (SB3-<timestamp> in $TMPDIR) for runs without one: keep it in pytest's tmp."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))
