"""Progress bars and lines on stderr (tqdm), for long evaluations, benchmarks, training and solves.

Every bar is off when ``enabled`` is False (the commands' ``--no-progress``) and when stderr is not a
terminal, so logs and pipes get no carriage-return noise.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any


def progress_enabled(enabled: bool) -> bool:
    """Whether progress is shown: asked for, and stderr is a terminal."""
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(enabled and isatty is not None and isatty())


#: Shortest time between two redraws of a bar (s): tqdm's own default.
MIN_REDRAW_S = 0.1


def progress_bar(
    enabled: bool,
    total: int,
    desc: str,
    *,
    initial: int = 0,
    unit: str = "step",
    unit_scale: bool = True,
    leave: bool = True,
) -> tuple[Any, Callable[[int], None] | None]:
    """A tqdm bar on stderr and its update function, or (None, None) when progress is off.

    ``initial``: the count the bar starts from (a resumed run), ``total`` the count it ends at.
    ``leave=False``: the bar is erased when closed (a nested bar, such as a validation's).
    """
    if not progress_enabled(enabled):
        return None, None
    from tqdm import tqdm

    bar = tqdm(
        total=total, initial=initial, desc=f"{desc:>12}", unit=unit, unit_scale=unit_scale, leave=leave,
        dynamic_ncols=True, file=sys.stderr, mininterval=MIN_REDRAW_S,
    )  # fmt: skip
    return bar, bar.update
