"""Progress bars on stderr (tqdm), for long evaluations and benchmarks."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def progress_bar(enabled: bool, total: int, desc: str) -> tuple[Any, Callable[[int], None] | None]:
    """A tqdm bar and its update function, or (None, None) when not ``enabled``."""
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, desc=f"{desc:>12}", unit="step", unit_scale=True, leave=True, dynamic_ncols=True)
    return bar, bar.update
