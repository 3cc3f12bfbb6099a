"""Output files: checking that a path can be written before any work starts, and writing it whole.

Every command checks its outputs with :func:`check_output_file` / :func:`check_output_dir`
first, so that a typo in ``--out`` costs one line, not a finished run.

Every checkpoint and result is written atomically (:func:`atomic_write_bytes`,
:func:`atomic_write_text`, :func:`atomic_write_json`, :func:`atomic_open`): into a temporary file
in the same folder, flushed to disk, then renamed onto its name, so that a run killed at any moment
(``kill -9``, power loss) leaves the old file or the new one, never half of one.  A directory of
several files (a model checkpoint) is written the same way by :func:`atomic_directory`.  The
temporary names are hidden (``.NAME.tmp-XXXXXXXX``); :func:`remove_partial_writes` clears those a
killed run left behind.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import secrets
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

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
    """Write ``text`` to ``path`` atomically (folders created); UserError if that fails."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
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


# -- atomic writes -----------------------------------------------------------------------------

#: A temporary name made by this module: ``.NAME.tmp-XXXXXXXX`` (being written) or
#: ``.NAME.old-XXXXXXXX`` (a directory being replaced).
_PARTIAL = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-[0-9a-f]{8}$")


def _sibling(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}-{secrets.token_hex(4)}")


def _fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (where the platform allows opening a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: Path) -> Iterator[BinaryIO]:
    """A binary file opened for writing that appears at ``path`` whole, or not at all.

    It is a temporary file in ``path``'s folder; on a clean exit it is flushed to disk and renamed
    onto ``path`` (replacing it); on an exception it is removed and ``path`` is left as it was.
    """
    path = Path(path)
    tmp = _sibling(path, "tmp")
    # O_EXCL: never follow or reuse someone else's file; 0o666 so that the umask applies as for open().
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file, fsync and a rename (see :func:`atomic_open`)."""
    with atomic_open(path) as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_open`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path, data: Any, indent: int = 2) -> Path:
    """Write ``data`` as JSON (numpy values and paths allowed) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(data, indent=indent, default=json_default) + "\n")


def _fsync_tree(directory: Path) -> None:
    for root, _dirs, files in os.walk(directory):
        for name in files:
            fd = os.open(os.path.join(root, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(Path(root))


@contextlib.contextmanager
def atomic_directory(path: Path) -> Iterator[Path]:
    """An empty temporary folder to fill, that then replaces ``path`` whole.

    On a clean exit its files are flushed to disk and it is renamed onto ``path``: readers see the
    old directory or the new one, never a mix.  Replacing an existing ``path`` takes two renames
    (the old one aside, the new one in); a process killed between them leaves ``path`` missing and
    the old one aside, which :func:`recover_directory` (called here first, and by whoever reads
    the folder after a crash) puts back.  On an exception the temporary folder is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    recover_directory(path)
    tmp = _sibling(path, "tmp")
    tmp.mkdir()
    try:
        yield tmp
        _fsync_tree(tmp)
        if path.exists():
            old = _sibling(path, "old")
            os.rename(path, old)
            os.rename(tmp, path)
            _fsync_dir(path.parent)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, path)
            _fsync_dir(path.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def recover_directory(path: Path) -> bool:
    """Undo what a kill in the middle of :func:`atomic_directory` on ``path`` left; True if it put one back.

    A missing ``path`` with an old copy set aside gets that copy back; temporary folders and old
    copies of ``path`` are then removed.
    """
    path = Path(path)
    if not path.parent.is_dir():
        return False
    olds = sorted(_partials(path.parent, path.name, "old"), key=lambda p: p.stat().st_mtime)
    restored = False
    if olds and not path.exists():
        os.rename(olds.pop(), path)
        restored = True
    for leftover in [*olds, *_partials(path.parent, path.name, "tmp")]:
        _remove(leftover)
    return restored


def remove_partial_writes(folder: Path) -> list[Path]:
    """Remove the temporary files and folders a killed write left in ``folder``; returns what it removed.

    A directory replaced half-way is put back first (:func:`recover_directory`).  Only names made
    by this module (``.NAME.tmp-XXXXXXXX``, ``.NAME.old-XXXXXXXX``) are touched.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = [p for p in folder.iterdir() if _PARTIAL.match(p.name)]
    for name in sorted({m.group("name") for p in found if (m := _PARTIAL.match(p.name))}):
        recover_directory(folder / name)
    for leftover in found:
        _remove(leftover)
    return [p for p in found if not os.path.lexists(p)]


def _partials(folder: Path, name: str, kind: str) -> list[Path]:
    out = []
    for entry in folder.iterdir():
        match = _PARTIAL.match(entry.name)
        if match and match.group("name") == name and match.group("kind") == kind:
            out.append(entry)
    return out


def _remove(path: Path) -> None:
    """Remove a file or folder if it is there (what cannot be removed stays)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()
