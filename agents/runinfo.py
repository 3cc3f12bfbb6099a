"""Provenance of a run: package version, git commit, command line, library versions."""

from __future__ import annotations

import platform
import shlex
import subprocess
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

_REPO_ROOT = Path(__file__).resolve().parent.parent


def package_version() -> str:
    """Installed version of the ``tether-rl`` distribution."""
    try:
        return metadata.version("tether-rl")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        import tether_env

        return str(tether_env.__version__)


def git_commit() -> dict[str, Any]:
    """``{"commit": sha or "unknown", "dirty": bool or None}`` of the source tree in use."""
    try:
        sha = subprocess.run(
            ["git", "-C", str(_REPO_ROOT), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        status = subprocess.run(
            ["git", "-C", str(_REPO_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown", "dirty": None}
    if not sha:
        return {"commit": "unknown", "dirty": None}
    return {"commit": sha, "dirty": bool(status.strip())}


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as typed (``sys.argv`` unless given), shell-quoted."""
    args = list(sys.argv if argv is None else argv)
    if args and args[0].endswith(("tether-rl", "cli.py")):
        args[0] = "tether-rl"
    elif args and args[0].endswith(".py"):
        args.insert(0, "python")
    return shlex.join(args)


def library_versions() -> dict[str, str]:
    """Versions of the libraries that decide the numbers."""
    out = {"python": platform.python_version()}
    for name in ("stable-baselines3", "torch", "gymnasium", "numpy", "numba"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def now_iso() -> str:
    """Current UTC time, ISO 8601, to the second."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()
