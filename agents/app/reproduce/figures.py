"""The reproduction's figures (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.app.reproduce.runs import BatchRun


def plot_case(path: Path, runs: list[tuple[BatchRun, int, str, str]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True, layout="constrained")
    for run, index, label, style in runs:
        t = run.t / run.params.orbit_period
        s = run.series
        axes[0].plot(t, np.degrees(s["phi"][:, index]), style, lw=0.8, label=label)
        axes[1].plot(t, np.degrees(s["theta"][:, index]), style, lw=0.8, label=label)
        axes[2].plot(t, s["length"][:, index], style, lw=0.8, label=label)
        omega2l = run.params.orbit_rate**2 * run.params.nominal_length
        axes[3].plot(t, s["tension"][:, index] / omega2l, style, lw=0.8, label=label)
    axes[0].set_ylabel("roll phi (deg)")
    axes[1].set_ylabel("pitch theta (deg)")
    axes[2].set_ylabel("length L (m)")
    # Two short lines: one long label is taller than its panel and runs into the tick labels above.
    axes[3].set_ylabel("T / (m $\\omega^2$ $L_{nom}$)\nclipped at 5")
    axes[3].axhline(0.0, color="k", lw=0.5)
    axes[3].set_ylim(-0.5, 5.0)  # the brake's short tension peaks (up to ~100) are clipped
    axes[3].set_xlabel("time (orbits)")
    for ax in axes:
        ax.grid(alpha=0.3)
    if len(runs) > 1:
        axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    fig.align_ylabels(axes)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)


def plot_sweep(path: Path, run: BatchRun, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = run.t / run.params.orbit_period
    cmap = plt.get_cmap("viridis")
    for k in range(run.n):
        color = cmap(k / max(1, run.n - 1))
        axes[0].semilogy(t, run.series["roll_amplitude"][:, k], color=color, lw=0.7)
        axes[1].semilogy(t, np.maximum(run.series["pitch_amplitude"][:, k], 1e-5), color=color, lw=0.7)
        axes[2].plot(t, run.series["length"][:, k], color=color, lw=0.7)
        if np.isfinite(run.capture_time[k]):
            axes[0].axvline(run.capture_time[k] / run.params.orbit_period, color=color, lw=0.4, ls=":")
    bound = run.params.capture_roll_amplitude
    axes[0].axhline(bound, color="r", lw=0.6, label=f"capture bound {bound:g} rad")
    axes[1].axhline(run.params.capture_pitch_amplitude, color="r", lw=0.6,
                    label=f"capture bound {run.params.capture_pitch_amplitude:g} rad")  # fmt: skip
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].legend(loc="upper right", fontsize=8)
    # Run k starts k/16 orbit later on the roll mode: a roll-phase step of pi/4 per run.
    mappable = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, max(1, run.n - 1)))
    bar = fig.colorbar(mappable, ax=list(axes), pad=0.01, fraction=0.03)
    bar.set_label("run k (initial roll phase advanced k/16 orbit)")
    axes[0].set_ylabel("roll amplitude (rad)")
    axes[1].set_ylabel("pitch amplitude (rad)")
    axes[2].set_ylabel("length (m)")
    axes[2].set_xlabel("time (orbits)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
