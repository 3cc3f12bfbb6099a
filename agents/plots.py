"""Figures of evaluations and benchmarks (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation import EvaluationResult


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path) -> Path:
    """Write ``fig`` as a PNG (folders created), close it, return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    pyplot().close(fig)
    return path


def plot_trajectories(results: Mapping[str, EvaluationResult], path: Path, title: str | None = None) -> Path:
    """Time history of each result's recorded episode, overlaid: roll, pitch, length, tension, action."""
    plt = pyplot()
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
    _fit_tension_axis(axes[3], results)
    axes[3].axhline(0.0, color="k", lw=0.6)
    axes[-1].set_xlabel("time (orbits)")
    # Above the plots, where no curve runs.
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=max(1, len(results)), frameon=False)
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
        axes[0].set_title(title, fontsize=10, pad=24)  # room for the legend below it
    return save_figure(fig, path)


def tension_axis_range(tensions: list[np.ndarray]) -> tuple[float, float]:
    """The tension axis: 0 (or the lowest value) to about twice the 90th percentile, so that the brief spikes of
    a hard reel brake do not squash the near-zero minimum that decides slack."""
    values = np.concatenate([t[np.isfinite(t)] for t in tensions] or [np.zeros(1)])
    if not values.size:
        return -1.0, 1.0
    low, high = min(float(values.min()), 0.0), float(values.max())
    top = min(high, 2.0 * float(np.percentile(values, 90)))
    top = top if top > low else high
    span = max(top - low, 1e-12)
    return low - 0.05 * span, top + 0.08 * span


def _fit_tension_axis(ax: Any, results: Mapping[str, EvaluationResult]) -> None:
    """Clip the tension axis (:func:`tension_axis_range`), say so, and mark each policy's lowest tension."""
    traced = [(i, label, r) for i, (label, r) in enumerate(results.items()) if r.trace]
    if not traced:
        return
    low, high = tension_axis_range([np.asarray(r.trace["tension"]) for _, _, r in traced])
    ax.set_ylim(low, high)
    peak = max(float(np.nanmax(r.trace["tension"])) for _, _, r in traced)
    if peak > high:
        ax.set_ylabel(f"tension (N/kg)\nclipped; peak {peak:.2g}")
    lowest = []
    for i, label, r in traced:
        tension = np.asarray(r.trace["tension"])
        k = int(np.nanargmin(tension))
        ax.plot([r.trace["time"][k] / r.orbit_period], [tension[k]], marker="v", ms=8, color=f"C{i}", mec="k",
                mew=0.6, zorder=5)  # fmt: skip
        lowest.append(f"{label} {tension[k]:.2g}")
    ax.text(0.995, 0.97, "lowest (v): " + ", ".join(lowest) + " N/kg", transform=ax.transAxes, ha="right",
            va="top", fontsize=7, bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.7"})  # fmt: skip


def plot_capture_times(results: Mapping[str, EvaluationResult], path: Path) -> Path:
    """Capture-time distributions: fraction captured by time t (left), histogram of successes (right)."""
    plt = pyplot()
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
    return save_figure(fig, path)


#: Marker and line style per policy, cycled: coincident lines stay distinguishable.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
LINESTYLES = ("-", "--", "-.", ":")


def _binned_success(episodes: list[Any], attr: str, edges: np.ndarray) -> np.ndarray:
    """Success rate of the episodes in each amplitude bin (NaN for an empty bin)."""
    bins = len(edges) - 1
    amp = np.array([getattr(e, attr) for e in episodes])
    ok = np.array([e.success for e in episodes], dtype=float)
    idx = np.clip(np.digitize(amp, edges) - 1, 0, bins - 1)
    return np.array([ok[idx == b].mean() if np.any(idx == b) else np.nan for b in range(bins)])


def success_axis_range(rates: list[np.ndarray]) -> tuple[float, float]:
    """The success-rate axis: from a little below the lowest rate of at least 0.5 (a policy that always
    fails, such as zero control, would squash the band where the others differ) to a little above 1."""
    finite = np.concatenate([r[np.isfinite(r)] for r in rates] or [np.zeros(0)])
    finite = finite[finite >= 0.5] if np.any(finite >= 0.5) else finite
    low = float(finite.min()) if finite.size else 0.0
    margin = max(0.1 * (1.0 - low), 0.02)
    return max(low - margin, -0.02), 1.0 + margin


def plot_success_vs_amplitude(results: Mapping[str, EvaluationResult], path: Path, bins: int = 8) -> Path:
    """Success rate against the initial roll amplitude (left) and pitch amplitude (right).

    Each policy has its own marker and line style, and its points are shifted a little sideways, so lines
    that coincide (two policies at 100 %) both show.  The y axis is fitted to the rates; when it does not
    start at 0 the axis label says so.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True)
    all_rates: list[np.ndarray] = []
    n = len(results)
    for ax, attr, name in (
        (axes[0], "initial_roll_amplitude", "initial roll amplitude (rad)"),
        (axes[1], "initial_pitch_amplitude", "initial pitch amplitude (rad)"),
    ):
        values = [np.array([getattr(e, attr) for e in r.episodes]) for r in results.values()]
        hi = max((float(v.max()) for v in values if v.size), default=1.0)
        edges = np.linspace(0.0, hi * (1 + 1e-9) if hi > 0 else 1.0, bins + 1)
        centers = 0.5 * (edges[:-1] + edges[1:])
        shift = 0.06 * (edges[1] - edges[0])  # each policy's sideways offset, a fraction of a bin
        for i, (label, r) in enumerate(results.items()):
            rate = _binned_success(r.episodes, attr, edges)
            all_rates.append(rate)
            style = {"marker": MARKERS[i % len(MARKERS)], "ls": LINESTYLES[i % len(LINESTYLES)], "color": f"C{i}"}
            ax.plot(centers + (i - (n - 1) / 2) * shift, rate, ms=6, mfc="none", mew=1.4, label=label, **style)
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    low, high = success_axis_range(all_rates)
    axes[0].set_ylim(low, high)
    for line, rate in zip(axes[0].get_lines() + axes[1].get_lines(), all_rates, strict=True):
        if np.nanmax(rate, initial=-1.0) < low:  # the whole line is under the fitted axis: say so in the legend
            line.set_label(f"{line.get_label()} (below the axis: at most {np.nanmax(rate):.2f})")
    axes[0].set_ylabel("success rate" if low < 0 else f"success rate (axis from {low:.3g}, not 0)")
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=max(1, min(n, 3)), frameon=False)
    fig.text(0.99, -0.02, "each policy's points shifted sideways, so that coinciding lines show", ha="right",
             va="top", fontsize=8, color="0.4")  # fmt: skip
    return save_figure(fig, path)


def plot_training_curve(evaluations_jsonl: Path, path: Path) -> Path | None:
    """Validation metrics against training timesteps, from a run's ``evaluations.jsonl``.

    Returns None (and writes nothing) when the run has no evaluation yet.
    """
    source = Path(evaluations_jsonl)
    if not source.is_file():
        return None
    rows = [json.loads(line) for line in source.read_text().splitlines() if line.strip()]
    if not rows:
        return None
    steps = np.array([r["timesteps"] for r in rows], dtype=np.float64) / 1e6

    def column(name: str) -> np.ndarray:
        return np.array([np.nan if r.get(name) is None else r[name] for r in rows], dtype=np.float64)

    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(steps, column("mean_return"), marker=".")
    axes[0].set_ylabel("mean return")
    axes[1].plot(steps, 100 * column("success_rate"), marker=".")
    axes[1].set_ylabel("success (%)")
    axes[2].plot(steps, column("capture_time_median_orbits"), marker=".", label="median")
    axes[2].plot(steps, column("capture_time_mean_orbits"), marker=".", label="mean of successes")
    axes[2].set_ylabel("capture time (orbits)")
    axes[2].legend(fontsize=8)
    axes[3].semilogy(steps, column("final_roll_amplitude"), marker=".", label="roll (rad)")
    axes[3].semilogy(steps, column("final_pitch_amplitude"), marker=".", label="pitch (rad)")
    axes[3].semilogy(steps, np.abs(column("final_length_error")) / 100.0, marker=".", label="length error / 100 m")
    axes[3].set_ylabel("final (median)")
    axes[3].legend(fontsize=8)
    axes[3].set_xlabel("training timesteps (millions)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("validation set during training")
    return save_figure(fig, path)
