"""Figures of evaluations and benchmarks (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation import EvaluationResult


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    _pyplot().close(fig)
    return path


def plot_trajectories(results: Mapping[str, EvaluationResult], path: Path, title: str | None = None) -> Path:
    """Time history of each result's recorded episode, overlaid: roll, pitch, length, tension, action."""
    plt = _pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    rows = [
        ("phi", "roll (deg)", np.degrees),
        ("theta", "pitch (deg)", np.degrees),
        ("length", "length (m)", None),
        ("tension", "tension (N/kg)", None),
        ("action", "action (normalized)", None),
    ]
    index = None
    for i, (label, result) in enumerate(results.items()):
        color = f"C{i}"
        trace = result.trace
        if not trace:
            continue
        index = result.trace_index
        t = trace["time"] / result.orbit_period
        for ax, (key, _, fn) in zip(axes, rows, strict=True):
            y = trace[key] if fn is None else fn(trace[key])
            if key == "action":
                ax.step(t, y, where="pre", label=label, lw=0.9, color=color)
            else:
                ax.plot(t, y, label=label, lw=1.0, color=color)
    for ax, (_, ylabel, _) in zip(axes, rows, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[3].axhline(0.0, color="k", lw=0.6)
    axes[-1].set_xlabel("time (orbits)")
    axes[0].legend(loc="upper right")
    first = next(iter(results.values()), None)
    if title is None and first is not None:
        state = first.episodes[0].initial_state if first.episodes else None
        title = f"episode {index} of scenario {first.scenario!r} (seed {first.seed})"
        if state is not None and first.episodes[0].index == index:
            e = first.episodes[0]
            title += (
                f": initial roll {e.initial_roll_amplitude:.3f} rad, pitch {e.initial_pitch_amplitude:.3f} rad, "
                f"length {state['length']:.0f} m"
            )
    if title:
        axes[0].set_title(title, fontsize=10)
    return _save(fig, path)


def plot_capture_times(results: Mapping[str, EvaluationResult], path: Path) -> Path:
    """Capture-time distributions: fraction captured by time t (left), histogram of successes (right)."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    all_times = [
        np.array([e.capture_time_orbits for e in r.episodes if e.success and e.capture_time_orbits is not None])
        for r in results.values()
    ]
    finite = np.concatenate([t for t in all_times if t.size] or [np.zeros(1)])
    hi = float(finite.max()) if finite.size else 1.0
    bins = np.linspace(0.0, max(hi, 1e-3) * 1.02, 40)
    for i, ((label, r), times) in enumerate(zip(results.items(), all_times, strict=True)):
        n = len(r.episodes)
        color = f"C{i}"
        if times.size:
            t = np.sort(times)
            frac = np.arange(1, t.size + 1) / n
            ax1.step(np.concatenate([[0.0], t]), np.concatenate([[0.0], frac]), where="post", label=label, color=color)
            ax2.hist(times, bins=bins, histtype="step", lw=1.3, label=f"{label} ({times.size}/{n})", color=color)
        else:
            ax1.plot([0.0, hi], [0.0, 0.0], label=f"{label} (none captured)", color=color)
    ax1.set_xlabel("capture time (orbits)")
    ax1.set_ylabel("fraction of episodes captured")
    ax1.set_ylim(0.0, 1.02)
    ax1.grid(alpha=0.3)
    ax1.legend(loc="lower right")
    ax2.set_xlabel("capture time (orbits), successful episodes")
    ax2.set_ylabel("episodes")
    ax2.grid(alpha=0.3)
    if ax2.get_legend_handles_labels()[0]:
        ax2.legend(loc="upper right")
    else:
        ax2.text(0.5, 0.5, "no successful episode", ha="center", va="center", transform=ax2.transAxes)
    return _save(fig, path)


def plot_success_vs_amplitude(results: Mapping[str, EvaluationResult], path: Path, bins: int = 8) -> Path:
    """Success rate against the initial roll amplitude (left) and pitch amplitude (right)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, attr, name in (
        (axes[0], "initial_roll_amplitude", "initial roll amplitude (rad)"),
        (axes[1], "initial_pitch_amplitude", "initial pitch amplitude (rad)"),
    ):
        values = [np.array([getattr(e, attr) for e in r.episodes]) for r in results.values()]
        hi = max((float(v.max()) for v in values if v.size), default=1.0)
        edges = np.linspace(0.0, hi * (1 + 1e-9) if hi > 0 else 1.0, bins + 1)
        centers = 0.5 * (edges[:-1] + edges[1:])
        for i, ((label, r), amp) in enumerate(zip(results.items(), values, strict=True)):
            ok = np.array([e.success for e in r.episodes], dtype=float)
            idx = np.clip(np.digitize(amp, edges) - 1, 0, bins - 1)
            rate = np.full(bins, np.nan)
            for b in range(bins):
                sel = idx == b
                if sel.any():
                    rate[b] = ok[sel].mean()
            ax.plot(centers, rate, marker="o", label=label, color=f"C{i}")
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].legend(loc="lower left")
    return _save(fig, path)
