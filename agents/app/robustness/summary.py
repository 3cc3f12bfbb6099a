"""The robustness sweep's table and plot (:mod:`agents.app.robustness.run`)."""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path
from typing import Any

from agents.plots import pyplot, save_figure
from tether_env import SensorParams

EXACT = "exact"
"""The estimator column of the exact-state reference runs."""


def _cell(run: dict[str, Any] | None) -> str:
    if run is None:
        return ""
    median = run["capture_time_orbits"]["median"]
    text = f"{100 * run['success_rate']:.1f} %, {'-' if median is None else f'{median:.2f}'}"
    return f"{text}, {run['tension_violations']}"


def robustness_markdown(
    runs: list[dict[str, Any]], noises: list[float], header: dict[str, Any], breaks: dict[str, Any]
) -> str:
    """The Markdown page: settings, the table (success, median capture in orbits, tension violations
    per noise level) and where each policy falls below 90 % success."""
    default = asdict(SensorParams())
    others = {k: v for k, v in header["sensor"].items() if k != "angle_noise_std" and v != default[k]}
    lines = [
        f"# Robustness to angle noise: {header['episodes']} {header['scenario']!r} episodes, seed {header['seed']}",
        "",
        f"Made by `{header['command']}`. Each cell: success rate, median capture time (orbits; '-' when more "
        "than half fail), tension violations. The policies see the state estimated from measured angles with "
        "white noise of the given standard deviation on pitch and roll"
        + (f" (other sensor settings: {others})" if others else " (exact reel encoder)")
        + "; success is judged on the true state. 'exact' is the exact-state run.",
        "",
    ]
    if header.get("partial"):
        lines += ["**Partial results: the sweep was interrupted.**", ""]
    columns = [f"{n:g} rad" for n in noises]
    lines += ["| policy | estimator | exact state | " + " | ".join(columns) + " |",
              "|---|---|---|" + "---|" * len(columns)]  # fmt: skip
    policies = list(dict.fromkeys(r["policy"] for r in runs))
    for policy in policies:
        exact = next((r for r in runs if r["policy"] == policy and r["estimator"] == EXACT), None)
        estimators = list(
            dict.fromkeys(r["estimator"] for r in runs if r["policy"] == policy and r["estimator"] != EXACT)
        )
        for estimator in estimators:
            cells = [
                _cell(next((r for r in runs if r["policy"] == policy and r["estimator"] == estimator
                            and r["angle_noise_std"] == n), None))
                for n in noises
            ]  # fmt: skip
            lines.append(f"| {policy} | {estimator} | {_cell(exact)} | " + " | ".join(cells) + " |")
    lines += ["", "Where success falls below 90 % (within the swept levels):", ""]
    for policy, by_estimator in breaks.items():
        for estimator, b in by_estimator.items():
            if b["below_90"] is None:
                text = f"at or above 90 % up to {b['last_at_or_above_90']:g} rad, the largest level swept"
            elif b["last_at_or_above_90"] is None:
                text = f"below 90 % already at {b['below_90']:g} rad"
            else:
                text = f"between {b['last_at_or_above_90']:g} rad (>= 90 %) and {b['below_90']:g} rad (< 90 %)"
            lines.append(f"- {policy}, {estimator}: {text}")
    lines.append("")
    return "\n".join(lines)


def plot_robustness(runs: list[dict[str, Any]], path: Path) -> Path:
    """Success rate and median capture time against the angle noise, one line per policy and estimator
    (log x axis; zero noise is drawn a decade below the smallest noise, the exact state, a star, left of it)."""
    plt = pyplot()
    positive = sorted({r["angle_noise_std"] for r in runs if r["angle_noise_std"]})
    zero_at = (positive[0] if positive else 1e-4) / 10.0
    exact_at = zero_at / 3.0
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    policies = list(dict.fromkeys(r["policy"] for r in runs))
    colors = {p: f"C{i}" for i, p in enumerate(policies)}
    styles = {"kalman": "-", "difference": "--"}
    for policy in policies:
        exact = next((r for r in runs if r["policy"] == policy and r["estimator"] == EXACT), None)
        for r_est in dict.fromkeys(r["estimator"] for r in runs if r["policy"] == policy and r["estimator"] != EXACT):
            rows = sorted((r for r in runs if r["policy"] == policy and r["estimator"] == r_est),
                          key=lambda r: r["angle_noise_std"])  # fmt: skip
            x = [r["angle_noise_std"] or zero_at for r in rows]
            medians = [r["capture_time_orbits"]["median"] for r in rows]
            kw = {
                "color": colors[policy],
                "linestyle": styles.get(r_est, ":"),
                "marker": "o",
                "label": f"{policy}, {r_est}",
            }
            axes[0].plot(x, [100 * r["success_rate"] for r in rows], **kw)
            axes[1].plot(x, [math.nan if m is None else m for m in medians], **kw)
        if exact is not None:
            axes[0].plot([exact_at], [100 * exact["success_rate"]], marker="*", markersize=11, color=colors[policy],
                         linestyle="none", label=f"{policy}, exact state")  # fmt: skip
            median = exact["capture_time_orbits"]["median"]
            if median is not None:
                axes[1].plot([exact_at], [median], marker="*", markersize=11, color=colors[policy], linestyle="none")
    ticks = [exact_at, zero_at, *positive]
    for ax, label in ((axes[0], "success rate (%)"), (axes[1], "median capture time (orbits)")):
        ax.set_xscale("log")
        ax.set_xticks(ticks)
        ax.set_xticklabels(["exact", "0"] + [f"{t:g}" for t in positive])
        ax.minorticks_off()
        ax.set_xlabel("white angle noise std (rad)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].axhline(90.0, color="gray", linewidth=0.8, linestyle=":")
    axes[0].set_ylim(-3, 103)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Policies on measured angles, through each estimator (stars: exact state)")
    return save_figure(fig, path)
