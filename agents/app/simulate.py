"""A short uncontrolled (or constant-command) simulation: print and plot a libration."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from tether_env.params import TetherParams
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude
from tether_env.physics.rigid_integrator import simulate

MAX_ORBITS = 1000.0
"""Longest free libration (orbits): the trajectory is kept at every 1-s physics substep, about 6,450
samples (0.4 MB) per orbit with the plot's copy, so 1,000 orbits take 0.4 GB and (measured on a loaded
2-core machine) about 0.6 s per orbit."""


def run_simulation(
    *,
    roll: float = 0.2,
    pitch: float = 0.1,
    length: float = 1000.0,
    orbits: float = 2.0,
    params: TetherParams | None = None,
    plot: Path | None = None,
) -> dict[str, Any]:
    """Free libration from rest at the given angles; returns a summary (and writes a PNG)."""
    params = params or TetherParams()
    if not (0 <= abs(roll) < params.angle_limit and 0 <= abs(pitch) < params.angle_limit):
        raise ValueError(f"initial angles must be inside the angle limit {params.angle_limit:.3f} rad")
    if not params.min_length < length < params.max_length:
        raise ValueError(f"length must lie inside the stops ({params.min_length}, {params.max_length}) m")
    if not (orbits > 0 and math.isfinite(orbits)):
        raise ValueError("orbits must be a positive number")
    if orbits > MAX_ORBITS:
        raise ValueError(f"orbits must be at most {MAX_ORBITS:g} (the trajectory is kept at every 1-s step)")
    omega = params.orbit_rate
    duration = orbits * params.orbit_period
    traj = simulate([pitch, 0.0, roll, 0.0, length, 0.0], omega, duration, step=params.physics_substep)
    t = np.arange(traj.shape[0]) * params.physics_substep
    summary: dict[str, Any] = {
        "orbit_rate_rad_s": omega,
        "orbit_period_s": params.orbit_period,
        "duration_orbits": orbits,
        "max_roll_rad": float(np.max(np.abs(traj[:, 2]))),
        "max_pitch_rad": float(np.max(np.abs(traj[:, 0]))),
        "final_roll_amplitude_rad": float(roll_amplitude(traj[-1, 2], traj[-1, 3], omega)),
        "final_pitch_amplitude_rad": float(pitch_amplitude(traj[-1, 0], traj[-1, 1], omega)),
    }
    if plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(t / params.orbit_period, np.degrees(traj[:, 2]), label="roll phi")
        ax.plot(t / params.orbit_period, np.degrees(traj[:, 0]), label="pitch theta")
        ax.set_xlabel("time (orbits)")
        ax.set_ylabel("angle (deg)")
        ax.set_title(f"Free libration, L = {length:.0f} m, no reeling")
        ax.grid(alpha=0.3)
        ax.legend()
        plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(plot, dpi=100, bbox_inches="tight")
        plt.close(fig)
        summary["plot"] = str(plot)
    return summary
