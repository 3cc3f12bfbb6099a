"""rgb_array frames: tether direction in the orbit frame and recent history."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env.params import TetherParams
from tether_env.physics.elastic import ElasticTetherState
from tether_env.physics.rigid import TetherState


def render_frame(
    state: TetherState | ElasticTetherState, params: TetherParams, history: Sequence[tuple[float, float, float, float]]
) -> npt.NDArray[np.uint8]:
    """Draw one frame (H, W, 3) uint8.

    Left: the tether seen along the orbit normal (pitch, in-plane) and along
    the velocity (roll, out-of-plane), local vertical pointing down.  Right:
    roll, pitch (deg) and length (m) over the recorded history (orbits).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax_plane, ax_roll, ax_angles, ax_length = frame_panels(fig)

    # Tether unit vector in (velocity, normal, -radial) after pitch then roll rotations.  Pitch is
    # positive in the sense of the orbital rate (radial towards velocity, see the Newton check in
    # tests/tether_env/test_dynamics.py), so a positive pitch swings a hanging end mass backwards.
    theta, phi = state.theta, state.phi
    along = -math.sin(theta) * math.cos(phi)
    cross = math.sin(phi)
    down = math.cos(theta) * math.cos(phi)
    for ax, horiz in ((ax_plane, along), (ax_roll, cross)):
        ax.plot([0, horiz], [0, -down], color="tab:blue", lw=2)
        ax.plot([horiz], [-down], "o", color="tab:red", ms=8)
        ax.plot([0], [0], "s", color="k", ms=8)
    style_tether_panels(ax_plane, ax_roll)

    if history:
        hist = np.asarray(history, dtype=np.float64)
        t_orbits = hist[:, 0] / params.orbit_period
        ax_angles.plot(t_orbits, np.degrees(hist[:, 1]), label="roll", color="tab:orange")
        ax_angles.plot(t_orbits, np.degrees(hist[:, 2]), label="pitch", color="tab:green")
        ax_length.plot(t_orbits, hist[:, 3], color="tab:blue")
    style_history_panels(ax_angles, ax_length)

    canvas.draw()
    buffer = np.asarray(canvas.buffer_rgba())
    return np.ascontiguousarray(buffer[:, :, :3])


def frame_panels(fig: Any) -> tuple[Any, Any, Any, Any]:
    """The frame's panels on matplotlib figure ``fig`` (8 x 4 in): the tether along the orbit normal
    (pitch) and along the velocity (roll), then roll and pitch, and length, against time."""
    return (
        fig.add_axes((0.04, 0.12, 0.22, 0.76)),
        fig.add_axes((0.28, 0.12, 0.22, 0.76)),
        fig.add_axes((0.6, 0.55, 0.37, 0.38)),
        fig.add_axes((0.6, 0.1, 0.37, 0.38)),
    )


def style_tether_panels(ax_plane: Any, ax_roll: Any) -> None:
    """Ranges, titles and labels of the two tether panels (unit tether, local vertical down)."""
    for ax, title in ((ax_plane, "in-plane (pitch)"), (ax_roll, "out-of-plane (roll)")):
        ax.axvline(0, color="0.8", lw=0.8, ls="--")
        ax.set_xlim(-1.1, 1.1)
        ax.set_ylim(-1.2, 0.2)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(title, fontsize=9)
    ax_plane.set_xlabel("velocity ->", fontsize=8)
    ax_roll.set_xlabel("orbit normal ->", fontsize=8)


def style_history_panels(ax_angles: Any, ax_length: Any) -> None:
    """Labels, legend (of the curves already drawn) and grid of the two time panels."""
    ax_angles.set_ylabel("deg", fontsize=8)
    ax_angles.legend(fontsize=7, loc="upper right")
    ax_length.set_ylabel("length (m)", fontsize=8)
    ax_length.set_xlabel("time (orbits)", fontsize=8)
    for ax in (ax_angles, ax_length):
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
