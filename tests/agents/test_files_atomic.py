"""Atomic writes (agents.files): a file or a directory appears whole or not at all, and what a kill leaves
is cleared or put back."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from agents.files import (
    atomic_directory,
    atomic_open,
    atomic_write_json,
    atomic_write_text,
    recover_directory,
    remove_partial_writes,
)


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_write_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "results.json"
    target.write_text("old")
    atomic_write_json(target, {"a": np.float64(1.5), "b": np.arange(2)})
    assert json.loads(target.read_text()) == {"a": 1.5, "b": [0, 1]}
    assert _names(tmp_path) == ["results.json"]


def test_a_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="mid-write"), atomic_open(target) as fh:
        fh.write(b"half of the new")
        raise RuntimeError("mid-write")
    assert target.read_bytes() == b"old"
    assert _names(tmp_path) == ["out.bin"]


def test_the_file_mode_follows_the_umask(tmp_path: Path) -> None:
    previous = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644


def test_np_save_through_atomic_open(tmp_path: Path) -> None:
    with atomic_open(tmp_path / "a.npy") as fh:
        np.save(fh, np.arange(3.0))
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), [0.0, 1.0, 2.0])


def test_a_directory_is_replaced_whole(tmp_path: Path) -> None:
    target = tmp_path / "best_model"
    with atomic_directory(target) as tmp:
        (tmp / "model.zip").write_text("v1")
        assert not target.exists()  # nothing at the name until the folder is complete
    with atomic_directory(target) as tmp:
        (tmp / "model.zip").write_text("v2")
        (tmp / "model.json").write_text("{}")
        assert (target / "model.zip").read_text() == "v1" and not (target / "model.json").exists()
    assert _names(target) == ["model.json", "model.zip"] and (target / "model.zip").read_text() == "v2"
    assert _names(tmp_path) == ["best_model"]


def test_a_failed_directory_write_keeps_the_old_one(tmp_path: Path) -> None:
    target = tmp_path / "step_1"
    with atomic_directory(target) as tmp:
        (tmp / "model.zip").write_text("v1")
    with pytest.raises(OSError, match="disk full"), atomic_directory(target) as tmp:
        (tmp / "model.zip").write_text("half")
        raise OSError("disk full")
    assert (target / "model.zip").read_text() == "v1" and _names(tmp_path) == ["step_1"]


def test_a_kill_between_the_two_renames_is_undone(tmp_path: Path) -> None:
    """Killed after the old directory went aside and before the new one came in: the old one comes back."""
    (tmp_path / ".best_model.old-0123abcd").mkdir()
    (tmp_path / ".best_model.old-0123abcd" / "model.zip").write_text("old")
    (tmp_path / ".best_model.tmp-89abcdef").mkdir()  # the new one, complete or not: dropped
    assert recover_directory(tmp_path / "best_model")
    assert _names(tmp_path) == ["best_model"] and (tmp_path / "best_model" / "model.zip").read_text() == "old"
    assert not recover_directory(tmp_path / "best_model")  # nothing left to undo


def test_remove_partial_writes_touches_only_its_own_names(tmp_path: Path) -> None:
    for name in (".run.json.tmp-0011aabb", ".step_0000000128.tmp-ffee0011", ".model.old-00000000"):
        (tmp_path / name).mkdir() if "step" in name or "model" in name else (tmp_path / name).write_text("x")
    for name in ("run.json", ".hidden", "x.tmp", ".run.json.tmp-notahex"):
        (tmp_path / name).write_text("mine")
    removed = remove_partial_writes(tmp_path)
    assert sorted(p.name for p in removed) == [".model.old-00000000", ".run.json.tmp-0011aabb",
                                               ".step_0000000128.tmp-ffee0011"]  # fmt: skip
    # The model directory half-replaced (old aside, no new one) is put back under its name.
    assert _names(tmp_path) == [".hidden", ".run.json.tmp-notahex", "model", "run.json", "x.tmp"]
