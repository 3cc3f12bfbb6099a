"""Record one episode of a policy as an MP4 video, its frames drawn straight into numpy arrays.

Needs the optional ``video`` extra (moviepy, which brings its own ffmpeg):
``pip install -c constraints.txt -e ".[video]"``.

The episode is simulated first; matplotlib then draws the frame's fixed parts once (axes, ticks,
labels, on ranges fitted to the whole episode), and every frame is that image with the tether and the
curves so far painted on with numpy.  This is the same picture as the env's ``render()`` (the tether
seen along the orbit normal and along the velocity; roll, pitch and length against time), except that
the curves cover the whole episode instead of the env's last 2000 steps, and the tether's angles can be
magnified (``angle_scale``, labelled "angles x K" on the frame): drawn to scale, a libration of a few
degrees looks vertical.  The curves always show the true angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.errors import UserError
from tether_env import Scenario, TetherLibrationEnv, TetherParams
from tether_env.envs.rendering import frame_panels, style_history_panels, style_tether_panels

VIDEO_EXTRA = "video"
#: Largest angle magnification: beyond it a 0.01-rad residual already fills the panel.
MAX_ANGLE_SCALE = 100.0
WIDTH, HEIGHT, DPI = 640, 320, 80

TETHER_RGB = (31, 119, 180)
END_MASS_RGB = (214, 39, 40)
REEL_RGB = (0, 0, 0)
CURVE_RGB = {"roll": (255, 127, 14), "pitch": (44, 160, 44), "length": (31, 119, 180)}


def require_moviepy() -> Any:
    """moviepy's ImageSequenceClip; UserError naming the extra when moviepy is missing."""
    try:
        from moviepy import ImageSequenceClip
    except ImportError:
        raise UserError(
            f"--video needs moviepy: install the '{VIDEO_EXTRA}' extra, pip install -c constraints.txt "
            f"-e '.[{VIDEO_EXTRA}]' (or pip install moviepy)"
        ) from None
    return ImageSequenceClip


def check_angle_scale(angle_scale: float) -> float:
    """``angle_scale`` if it is a finite number in [1, :data:`MAX_ANGLE_SCALE`], else ValueError."""
    if not (isinstance(angle_scale, (int, float)) and 1.0 <= angle_scale <= MAX_ANGLE_SCALE):
        raise ValueError(f"angle scale must be a number from 1 to {MAX_ANGLE_SCALE:g}, got {angle_scale!r}")
    return float(angle_scale)


@dataclass
class Trajectory:
    """One episode, step by step from the reset: time (s), roll and pitch (rad), length (m)."""

    time: npt.NDArray[np.float64]
    roll: npt.NDArray[np.float64]
    pitch: npt.NDArray[np.float64]
    length: npt.NDArray[np.float64]
    captured_at_end: bool

    @property
    def steps(self) -> int:
        return len(self.time) - 1


def run_episode(policy: Any, *, params: TetherParams, scenario: str | Scenario, seed: int) -> Trajectory:
    """Run one deterministic episode of ``policy`` from the env reset with ``seed``; record every step."""
    env = TetherLibrationEnv(params=params, scenario=scenario)
    obs, info = env.reset(seed=seed)
    rows = [(info["time"], env.state.phi, env.state.theta, env.state.length)]
    start = np.ones(1, dtype=np.bool_)
    done = False
    memory: Any = None  # SB3's state, carried as in evaluation: an LSTM's, the step limit's last command
    while not done:
        action, memory = policy.predict(obs.reshape(1, -1), state=memory, episode_start=start, deterministic=True)
        start[:] = False
        obs, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32).reshape(1))
        state = env.state
        rows.append((info["time"], state.phi, state.theta, state.length))
        done = terminated or truncated
    columns = np.asarray(rows, dtype=np.float64).T
    return Trajectory(columns[0], columns[1], columns[2], columns[3], bool(info["captured"]))


def _span(values: npt.NDArray[np.float64], floor: float) -> tuple[float, float]:
    """Axis limits around ``values`` with a 5% margin, at least ``floor`` wide."""
    low, high = float(np.min(values)), float(np.max(values))
    middle, half = (low + high) / 2, max((high - low) / 2, floor / 2) * 1.05
    return middle - half, middle + half


class FramePainter:
    """The frames of one :class:`Trajectory`: a background drawn once, the moving parts painted with numpy."""

    def __init__(self, trajectory: Trajectory, orbit_period: float, angle_scale: float = 1.0) -> None:
        self.trajectory = trajectory
        self.angle_scale = check_angle_scale(angle_scale)
        self.t_orbits = trajectory.time / orbit_period
        background, self._to_pixels = self._draw_background(trajectory, self.t_orbits, self.angle_scale)
        self._curves = background.copy()  # the background with the curves painted up to ``_drawn``
        self._drawn = 0
        self._disc = _disc_offsets(4.5)
        self._square = _square_offsets(4)

    @staticmethod
    def _draw_background(trajectory: Trajectory, t_orbits: npt.NDArray[np.float64], angle_scale: float) -> Any:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
        canvas = FigureCanvasAgg(fig)
        ax_plane, ax_roll, ax_angles, ax_length = frame_panels(fig)
        style_tether_panels(ax_plane, ax_roll)
        if angle_scale != 1.0:
            fig.text(0.27, 0.955, f"angles x {angle_scale:g}", ha="center", fontsize=9, color="tab:red",
                     weight="bold")  # fmt: skip
        degrees = np.degrees(np.concatenate([trajectory.roll, trajectory.pitch]))
        t_span = (0.0, max(float(t_orbits[-1]), 1e-6))
        ax_angles.set_xlim(*t_span)
        ax_angles.set_ylim(*_span(degrees, 0.5))
        ax_length.set_xlim(*t_span)
        ax_length.set_ylim(*_span(trajectory.length, 1.0))
        for name, color in (("roll", "tab:orange"), ("pitch", "tab:green")):
            ax_angles.plot([], [], color=color, label=name)
        style_history_panels(ax_angles, ax_length)
        canvas.draw()
        image = np.ascontiguousarray(np.asarray(canvas.buffer_rgba())[:, :, :3])
        height = image.shape[0]

        def to_pixels(ax: Any) -> Any:
            transform = ax.transData

            def convert(x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
                points = transform.transform(np.column_stack([np.ravel(x), np.ravel(y)]))
                return points[:, 0], height - points[:, 1]  # display y points up, image rows down

            return convert

        panels = {"plane": ax_plane, "roll": ax_roll, "angles": ax_angles, "length": ax_length}
        return image, {name: to_pixels(ax) for name, ax in panels.items()}

    def frame(self, step: int) -> npt.NDArray[np.uint8]:
        """The frame at ``step`` (steps must come in increasing order): an (H, W, 3) uint8 array."""
        self._paint_curves(step)
        image = self._curves.copy()
        k = self.angle_scale
        theta, phi = k * self.trajectory.pitch[step], k * self.trajectory.roll[step]
        # The tether's unit vector in (velocity, normal, -radial), as the env's render() draws it.
        along = -math.sin(theta) * math.cos(phi)
        cross = math.sin(phi)
        down = math.cos(theta) * math.cos(phi)
        for panel, horizontal in (("plane", along), ("roll", cross)):
            xs, ys = self._to_pixels[panel]([0.0, horizontal], [0.0, -down])
            _paint_line(image, xs, ys, TETHER_RGB, 2)
            _stamp(image, xs[1:], ys[1:], self._disc, END_MASS_RGB)
            _stamp(image, xs[:1], ys[:1], self._square, REEL_RGB)
        return image

    def _paint_curves(self, step: int) -> None:
        lo, hi = max(self._drawn - 1, 0), step + 1
        if hi - lo < 2:
            return
        t = self.t_orbits[lo:hi]
        traj = self.trajectory
        for panel, values, color in (
            ("angles", np.degrees(traj.roll[lo:hi]), CURVE_RGB["roll"]),
            ("angles", np.degrees(traj.pitch[lo:hi]), CURVE_RGB["pitch"]),
            ("length", traj.length[lo:hi], CURVE_RGB["length"]),
        ):
            xs, ys = self._to_pixels[panel](t, values)
            _paint_line(self._curves, xs, ys, color, 1)
        self._drawn = hi


def _disc_offsets(radius: float) -> npt.NDArray[np.int64]:
    r = math.ceil(radius)
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    inside = dx**2 + dy**2 <= radius**2
    return np.column_stack([dy[inside], dx[inside]])


def _square_offsets(half: int) -> npt.NDArray[np.int64]:
    dy, dx = np.mgrid[-half : half + 1, -half : half + 1]
    return np.column_stack([dy.ravel(), dx.ravel()])


def _stamp(image: np.ndarray, xs: np.ndarray, ys: np.ndarray, offsets: np.ndarray, color: tuple[int, int, int]) -> None:
    """Paint ``offsets`` (rows, columns) around each pixel point (x, y) in ``color``, clipped to the image."""
    rows = (np.rint(ys).astype(np.int64)[:, None] + offsets[None, :, 0]).ravel()
    cols = (np.rint(xs).astype(np.int64)[:, None] + offsets[None, :, 1]).ravel()
    keep = (rows >= 0) & (rows < image.shape[0]) & (cols >= 0) & (cols < image.shape[1])
    image[rows[keep], cols[keep]] = color


def _paint_line(image: np.ndarray, xs: np.ndarray, ys: np.ndarray, color: tuple[int, int, int], width: int) -> None:
    """Paint the polyline through the pixel points (xs, ys), ``width`` pixels wide."""
    dx, dy = np.diff(xs), np.diff(ys)
    samples = np.maximum(np.ceil(2 * np.maximum(np.abs(dx), np.abs(dy))).astype(np.int64), 1)
    segment = np.repeat(np.arange(len(dx)), samples)
    # Fraction along each segment: 0, 1/n, ..., (n-1)/n; the last point is added at the end.
    fraction = (np.arange(segment.size) - np.repeat(np.cumsum(samples) - samples, samples)) / samples[segment]
    px = np.append(xs[segment] + fraction * dx[segment], xs[-1])
    py = np.append(ys[segment] + fraction * dy[segment], ys[-1])
    low = -(width // 2)
    offsets = _square_offsets(0) if width <= 1 else np.column_stack(
        [g.ravel() for g in np.mgrid[low : low + width, low : low + width]])  # fmt: skip
    _stamp(image, px, py, offsets, color)


def record_episode(
    policy: Any,
    path: Path,
    *,
    params: TetherParams,
    scenario: str | Scenario,
    seed: int,
    every: int = 10,
    fps: int = 30,
    angle_scale: float = 1.0,
) -> dict[str, Any]:
    """Run one episode (the env reset with ``seed``) and write every ``every``-th step's frame to ``path``.

    ``angle_scale``: the factor (1 to :data:`MAX_ANGLE_SCALE`) the tether's drawn angles are multiplied
    by, labelled on the frame.  Returns the episode's length, whether it ended captured, and the number
    of frames.
    """
    angle_scale = check_angle_scale(angle_scale)
    clip_class = require_moviepy()
    trajectory = run_episode(policy, params=params, scenario=scenario, seed=seed)
    painter = FramePainter(trajectory, params.orbit_period, angle_scale)
    steps = trajectory.steps
    frame_steps = [0, *range(every, steps + 1, every)]
    if frame_steps[-1] != steps:
        frame_steps.append(steps)
    clip = clip_class([painter.frame(step) for step in frame_steps], fps=fps)
    clip.write_videofile(str(path), fps=fps, codec="libx264", audio=False, logger=None)
    return {"steps": steps, "captured_at_end": trajectory.captured_at_end, "frames": len(frame_steps),
            "path": str(path)}  # fmt: skip
