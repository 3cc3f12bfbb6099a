"""Capture tracking over an episode: the one definition of capture time and success.

The capture time of an episode is the earliest time from which the roll and
pitch equivalent amplitudes and the length error all stay inside the capture
bounds (``info["captured"]``) until the episode ends; an episode that is not
inside the bounds at its end, or that ended by a termination, has none, and is
not a success.  :class:`CaptureTracker` follows that per sub-env of a batch,
one control step at a time.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


class CaptureTracker:
    """Per sub-env: the last control step at which the capture bounds did not hold.

    Build it from the ``captured`` flags of the initial states, then call
    :meth:`update` after every control step with that step's flags; sub-envs stop
    being tracked once their episode ends (terminated or truncated).
    """

    def __init__(self, captured_at_start: npt.ArrayLike) -> None:
        captured = np.asarray(captured_at_start, dtype=np.bool_).reshape(-1)
        #: Step index (1-based) of the last step outside the bounds; -1: inside from the start.
        self.last_outside = np.where(captured, -1, 0).astype(np.int64)
        #: Control steps taken by each sub-env's episode.
        self.steps = np.zeros(captured.shape[0], dtype=np.int64)
        #: The episode ended by a termination (slack tether, length stop, angle limit).
        self.terminated = np.zeros(captured.shape[0], dtype=np.bool_)
        #: The episode is still running.
        self.running = np.ones(captured.shape[0], dtype=np.bool_)

    def update(
        self,
        step: int,
        captured: npt.ArrayLike,
        terminated: npt.ArrayLike,
        truncated: npt.ArrayLike,
    ) -> npt.NDArray[np.bool_]:
        """Record control step ``step`` (1-based) of the running sub-envs; returns which were running."""
        live = self.running.copy()
        ended = np.asarray(terminated, dtype=np.bool_)
        self.steps[live] = step
        self.last_outside[live & ~np.asarray(captured, dtype=np.bool_)] = step
        self.terminated |= live & ended
        self.running = live & ~(ended | np.asarray(truncated, dtype=np.bool_))
        return live

    @property
    def success(self) -> npt.NDArray[np.bool_]:
        """Captured at the end of the episode with no termination."""
        return ~self.terminated & (self.last_outside < self.steps)

    def capture_steps(self) -> npt.NDArray[np.float64]:
        """Capture time in control steps (0 when inside the bounds from the start); NaN where no success."""
        return np.where(self.success, self.last_outside + 1.0, np.nan)
