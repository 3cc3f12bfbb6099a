"""Record one episode of a policy as an MP4 video, from the env's ``render_mode="rgb_array"`` frames.

Needs the optional ``video`` extra (moviepy, which brings its own ffmpeg):
``pip install -c constraints.txt -e ".[video]"``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import UserError
from tether_env import Scenario, TetherLibrationEnv, TetherParams

VIDEO_EXTRA = "video"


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


def record_episode(
    policy: Any,
    path: Path,
    *,
    params: TetherParams,
    scenario: str | Scenario,
    seed: int,
    every: int = 10,
    fps: int = 30,
) -> dict[str, Any]:
    """Run one episode (the env reset with ``seed``) and write every ``every``-th step's frame to ``path``.

    Returns the episode's length, whether it ended captured, and the number of frames.
    """
    clip_class = require_moviepy()
    env = TetherLibrationEnv(params=params, scenario=scenario, render_mode="rgb_array")
    obs, info = env.reset(seed=seed)
    frames = [env.render()]
    start = np.ones(1, dtype=np.bool_)
    steps = 0
    done = False
    while not done:
        action, _ = policy.predict(obs.reshape(1, -1), episode_start=start, deterministic=True)
        start[:] = False
        obs, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32).reshape(1))
        steps += 1
        done = terminated or truncated
        if steps % every == 0 or done:
            frames.append(env.render())
    clip = clip_class([np.asarray(f) for f in frames if f is not None], fps=fps)
    clip.write_videofile(str(path), fps=fps, codec="libx264", audio=False, logger=None)
    return {"steps": steps, "captured_at_end": bool(info["captured"]), "frames": len(frames), "path": str(path)}
