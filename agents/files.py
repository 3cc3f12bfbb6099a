"""Output files: checking that a path can be written before any work starts, and writing JSON.

Every command checks its outputs with :func:`check_output_file` / :func:`check_output_dir`
first, so that a typo in ``--out`` costs one line, not a finished run.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import UserError


def _nearest_existing(path: Path) -> Path:
    current = path
    while not current.exists():
        if current.parent == current:
            break
        current = current.parent
    return current


def check_output_dir(
    path: Path, what: str = "--out", *, own: tuple[str, ...] = (), command: str = "", force: bool = False
) -> Path:
    """``path`` as a directory that can be created and written; UserError otherwise.

    Creates nothing: the nearest existing ancestor must be a writable directory (a regular file
    on the way is refused), and an existing ``path`` must be a writable directory.

    ``own``: the names (files or folders) of which any one marks an earlier output of ``command``, e.g. a
    benchmark's ``summary.md``.  With it, an existing non-empty ``path`` holding none of them is refused
    unless ``force``, as ``train`` refuses one, so that ``--out /`` or ``--out ~`` does not scatter the
    outputs among unrelated files; a folder holding an earlier output is written over.
    """
    path = Path(path).expanduser()
    if path.exists() and not path.is_dir():
        raise UserError(f"{what} {path} exists and is not a directory")
    if own and not force and path.is_dir() and not any((path / name).exists() for name in own):
        try:
            occupied = next(iter(path.iterdir()), None) is not None
        except OSError as exc:
            raise UserError(f"{what} {path}: cannot list it ({exc.strerror or exc})") from None
        if occupied:
            raise UserError(
                f"{what} {path} is not empty and holds no {command} output; choose an empty or new directory, "
                "or pass --force"
            )
    _check_folder(path, what, path)
    return path


def check_output_file(path: Path, what: str) -> Path:
    """``path`` as a file that can be written (its folder may not exist yet); UserError otherwise."""
    path = Path(path).expanduser()
    if path.is_dir():
        raise UserError(f"{what} {path} is a directory, not a file")
    _check_folder(path.parent, what, path)
    if path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{what} {path} is not writable")
    return path


def _check_folder(folder: Path, what: str, target: Path) -> None:
    """The nearest existing ancestor of ``folder`` (itself included) is a directory we can write in."""
    base = _nearest_existing(folder)
    if base.exists() and not base.is_dir():
        raise UserError(f"{what} {target}: {base} is a file, not a directory")
    _probe_writable(base, what, target)


def _probe_writable(directory: Path, what: str, target: Path) -> None:
    """Create and remove a temporary file in ``directory`` (``os.access`` is not enough on /proc, /sys)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".tether-rl-write-test-", dir=directory)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise UserError(f"{what} {target}: cannot write in {directory} ({exc.strerror or exc})") from None


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` (folders created); UserError if that fails."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def json_default(obj: Any) -> Any:
    """``json.dumps`` default: numpy scalars and arrays, and paths."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def finite(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def dumps(data: Any, indent: int = 1) -> str:
    """Strict JSON text (non-finite floats as null) with a final newline."""
    return json.dumps(finite(data), indent=indent, allow_nan=False, default=json_default) + "\n"


def write_json_atomic(path: Path, data: Any, indent: int = 2) -> None:
    """Write JSON through a temporary file and a rename, so a reader never sees half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=indent, default=json_default) + "\n")
    tmp.replace(path)
