"""Learning curves of a benchmark of algorithms: validation success and median capture time against env steps,
per algorithm the mean over its seeds with a 95 % bootstrap band, from each run's ``evaluations.csv``."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.learning.seeds_report import bootstrap_band
from agents.plots import pyplot, save_figure

EVALUATIONS = "evaluations.csv"


def read_curve(run_dir: Path) -> list[dict[str, float]]:
    """A run's validation rows: timesteps, success rate, median capture (NaN where nothing was captured)."""
    path = Path(run_dir) / EVALUATIONS
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    return [
        {
            "timesteps": float(row["timesteps"]),
            "success_rate": float(row["success_rate"]),
            "capture_median": float(row["capture_time_median_orbits"] or "nan"),
        }
        for row in rows
    ]


def plot_learning_curves(runs: Mapping[str, Sequence[Path]], path: Path, law: Mapping[str, Any] | None = None
                         ) -> Path | None:  # fmt: skip
    """One line and band per algorithm (``runs``: its seeds' run directories); None if no run evaluated.

    The seeds of an algorithm share its validation steps; the curve stops at the fewest rows any seed has.
    ``law``: the yo-yo law's success rate and median capture (``capture_time_orbits``), drawn as dotted lines."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    drawn = False
    for i, (algo, dirs) in enumerate(runs.items()):
        curves = [c for c in (read_curve(d) for d in dirs) if c]
        if not curves:
            continue
        n = min(len(c) for c in curves)
        steps = np.array([[row["timesteps"] for row in c[:n]] for c in curves]).mean(axis=0)
        colour = f"C{i}"
        for ax, key in ((ax1, "success_rate"), (ax2, "capture_median")):
            values = np.array([[row[key] for row in c[:n]] for c in curves])
            mean, low, high = bootstrap_band(values)
            ax.plot(steps, mean, color=colour, marker=".", label=f"{algo} ({len(curves)} seeds)")
            ax.fill_between(steps, low, high, color=colour, alpha=0.2)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if law is not None:
        ax1.axhline(law["success_rate"], color="k", lw=0.8, ls=":", label="yo-yo law (benchmark episodes)")
        if law["capture_time_orbits"]["median"] is not None:  # None: the law captured nothing
            ax2.axhline(law["capture_time_orbits"]["median"], color="k", lw=0.8, ls=":", label="yo-yo law")
    for ax, label in ((ax1, "validation success"), (ax2, "validation median capture (orbits)")):
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax1.legend(loc="best", fontsize=8, title="mean, 95 % bootstrap band", title_fontsize=8)
    return save_figure(fig, path)
