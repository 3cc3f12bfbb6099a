"""An off-policy algorithm's replay buffer on disk: plain arrays in ``replay_buffer.npz``, nothing pickled.

SB3's own ``save_replay_buffer`` pickles the buffer object; a checkpoint here keeps only its arrays (the
observations, next observations, actions, rewards, dones and time-outs of the transitions stored so far) and
its ring position, written with ``numpy.savez`` inside the checkpoint's atomic directory
(:func:`agents.files.atomic_directory`) and read back with ``numpy.load(allow_pickle=False)`` into the buffer
of the resumed model, which has the same size and shapes (the config cannot change on resume).  The rewards
are the env's own: SB3 stores them before VecNormalize scales them, and scales a sample with the statistics
of the moment (``normalization.json``, saved beside).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import UserError

ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
"""The arrays of SB3's ``ReplayBuffer`` that a checkpoint keeps, each ``(steps, n_envs, ...)``."""


def save_replay_buffer(buffer: Any, path: Path) -> None:
    """Write ``buffer``'s stored transitions (all of them once it is full) and ring position to ``path``."""
    stored = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: getattr(buffer, name)[:stored] for name in ARRAYS}
    with open(path, "wb") as fh:
        np.savez(fh, pos=np.int64(buffer.pos), full=np.bool_(buffer.full), **arrays)


def check_replay_buffer(path: Path) -> None:
    """UserError unless ``path`` is a replay buffer file with every array (its table of contents is read, not
    the arrays)."""
    if not path.is_file():
        raise UserError(f"{path} is missing: the replay buffer is needed to resume")
    try:
        with zipfile.ZipFile(path) as archive:
            names = {Path(n).stem for n in archive.namelist()}
    except (OSError, zipfile.BadZipFile) as exc:
        raise UserError(f"{path} is not a replay buffer file (a numpy .npz archive): {exc}") from None
    missing = sorted({"pos", "full", *ARRAYS} - names)
    if missing:
        raise UserError(f"{path} is not a whole replay buffer: it lacks {missing}")


def restore_replay_buffer(buffer: Any, path: Path) -> int:
    """Load ``path`` into ``buffer`` (an empty buffer of the same size and shapes); returns the transitions
    stored (counted per sub-env step, as SB3's ``pos``).  UserError if the file does not fit."""
    check_replay_buffer(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            pos, full = int(data["pos"]), bool(data["full"])
            stored = buffer.buffer_size if full else pos
            if not 0 <= pos <= buffer.buffer_size or (full and pos == buffer.buffer_size):
                raise UserError(f"{path}: position {pos} does not fit a buffer of {buffer.buffer_size} steps")
            for name in ARRAYS:
                array, target = data[name], getattr(buffer, name)
                if array.shape != (stored, *target.shape[1:]):
                    raise UserError(
                        f"{path}: {name} has shape {array.shape}, this run's buffer {(stored, *target.shape[1:])}"
                    )
                target[:stored] = array
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise UserError(f"cannot read the replay buffer {path}: {exc}") from None
    buffer.pos, buffer.full = pos, full
    return stored
