"""The table of a benchmark of algorithms from scratch, from its ``results.json`` alone.

``tether-rl algorithms`` writes it to ``table.md``, and the docs page's generated block renders it from the
published ``docs/data/algorithms/results.json`` (``docs/hooks/results_tables.py``): the published table is
this function's output, never typed.  Only the standard library, so that the docs hook imports it cheaply.
"""

from __future__ import annotations

import re
from typing import Any

HEADER = ["algorithm", "seeds", "success IQM", "capture time IQM (orbits)", "tension violations per episode IQM",
          "P(captures sooner than the yo-yo law)", "CPU time per run (s)"]  # fmt: skip
"""The columns; each aggregate is its point estimate and its 95 % stratified-bootstrap CI."""
NOT_RUN = ("**Not yet run at full budget.** The table appears here once `docs/data/algorithms/results.json` holds "
           "the results of a full run (see above).\n")  # fmt: skip


def _estimate(value: dict[str, Any] | None, fmt: str, scale: float = 1.0, unit: str = "") -> str:
    """``point (low-high)`` of an rliable estimate; "-" for none (e.g. a ratio to a law that captured nothing)."""
    if value is None or value.get("point") is None:
        return "-"
    low, high = (None if x is None else x * scale for x in value["ci95"])
    ci = "" if low is None or high is None else f" ({low:{fmt}}-{high:{fmt}}{unit})"
    return f"{value['point'] * scale:{fmt}}{unit}{ci}"


def _median(values: list[float | None]) -> float | None:
    known = sorted(v for v in values if v is not None)
    if not known:
        return None
    mid = len(known) // 2
    return known[mid] if len(known) % 2 else (known[mid - 1] + known[mid]) / 2


def results_rows(data: dict[str, Any]) -> list[list[str]]:
    """The table's rows: the yo-yo law's (its figures on the same episodes), then one per algorithm."""
    law = data["yoyo"]
    rows = [["yo-yo law", "-", f"{100 * law['success_rate']:.1f}%", f"{law['capture_time_iqm_orbits']:.2f}",
             f"{law['tension_violations_per_episode']:.3f}", "-", "-"]]  # fmt: skip
    for algo, entry in data["algorithms"].items():
        agg = entry["aggregate"]
        cpu = _median([r.get("cpu_time_s") for r in entry["runs"]])
        rows.append([
            algo, str(agg["n_seeds"]), _estimate(agg["success_rate_iqm"], ".1f", 100.0, "%"),
            _estimate(agg["capture_time_iqm_orbits"], ".2f"),
            _estimate(agg["tension_violations_per_episode_iqm"], ".3f"),
            _estimate(agg["probability_of_improvement_over_yoyo"], ".2f"),
            "-" if cpu is None else f"{cpu:,.0f}",
        ])  # fmt: skip
    return rows


def results_markdown(data: dict[str, Any]) -> str:
    """A line on how the benchmark was run (budget, seeds, episodes, command, commit), then the table."""
    budget = data["budget"]
    bench = data["benchmark"]
    rounded = "" if budget["timesteps"] == budget["timesteps_asked"] else f" (asked {budget['timesteps_asked']:,})"
    command = re.sub(r"--out \S+", "--out DIR", data["command"])
    lines = [
        f"Budget: {budget['timesteps']:,} env steps per run{rounded}, the same for every algorithm; "
        f"{len(data['seeds'])} seeds each; each run judged by its validation-best model on "
        f"{bench['episodes']:,} benchmark episodes from seed {bench['seed']:,}, the yo-yo law on the same ones; "
        "IQMs over seeds with 95 % stratified-bootstrap CIs (rliable). "
        f"Made by `{command}` at commit {str(data['git_commit'])[:7]}.",
        "",
        "| " + " | ".join(HEADER) + " |",
        "|---|" + "---:|" * (len(HEADER) - 1),
    ]
    lines += ["| " + " | ".join(row) + " |" for row in results_rows(data)]
    return "\n".join(lines) + "\n"
