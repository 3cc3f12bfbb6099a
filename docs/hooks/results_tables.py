"""Results tables rendered from the data files that made them (docs/data/).

A Markdown file marks each generated table as

    <!-- generated: NAME -->
    ...the table...
    <!-- end generated -->

As an mkdocs hook (mkdocs.yml ``hooks:``) every marked block is rendered afresh from its data file when the
site is built. Run as a script, it rewrites the blocks in README.md and docs/*.md (``--write``) or reports the
stale ones and exits 1 (``--check``); tests/docs/test_results_pages.py runs the check.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "docs" / "data"
BLOCK = re.compile(r"(<!-- generated: ([a-z0-9_]+) -->\n)(.*?)(<!-- end generated -->)", re.DOTALL)


def load(relative: str) -> Any:
    return json.loads((DATA / relative).read_text())


def _pct(rate: float) -> str:
    return f"{100 * rate:.1f}%"


def _num(value: float | None, fmt: str = ".2f") -> str:
    return "-" if value is None else format(value, fmt)


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}x"


def _table(header: list[str], align: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _us(value: float | None) -> str:
    """A decision's cost in microseconds, as the benchmark's summary.md writes it."""
    if value is None:
        return "-"
    return f"{value:.1f}" if value < 100 else f"{value:,.0f}"


def benchmark_full(run: str) -> str:
    """The benchmark's summary table, as `tether-rl benchmark` writes it to summary.md."""
    return benchmark_table(load(f"benchmark/{run}/results.json"))


def benchmark_table(results: dict[str, Any]) -> str:
    """The summary table of a benchmark's results.json, as its summary.md has it: the "x optimal" column where
    the run compared with the limit, the "decision (us)" column only where the run timed decisions (runs made
    before it existed have none), "-" for a policy it did not time."""
    names = results["benchmark"]["policies"]
    timed = any("decision_cost" in results["policies"][name] for name in names)
    optimal = results.get("comparison_vs_optimal")
    rows = []
    for name in names:
        p = results["policies"][name]
        ct = p["capture_time_orbits"]
        ratio = results["comparison_vs_yoyo"][name]["capture_time_median_ratio"]
        rows.append([
            name, _pct(p["success_rate"]), _num(ct["median"]), _num(ct["p90"]), _num(ct["mean"]), _ratio(ratio),
            *([_ratio(optimal["policies"][name]["ratio_median"])] if optimal else []),
            str(p["tension_violations"]), f"{p['min_tension']:.2e}", f"{p['final_roll_amplitude']:.4f}",
            f"{p['final_pitch_amplitude']:.4f}", f"{p['final_length_error']:.2f}", f"{p['tether_travel_m']:.0f}",
        ])
        if timed:
            rows[-1].append(_us(p.get("decision_cost", {}).get("median_us")))
    header = ["policy", "success", "capture median (orbits)", "p90", "mean", "median vs yo-yo",
              *(["x optimal"] if optimal else []), "tension violations", "min tension (N/kg)", "final roll (rad)",
              "final pitch (rad)", "final length error (m)", "tether travel (m)"] + (["decision (us)"] if timed else [])
    return _table(header, ["---"] + ["---:"] * (len(header) - 1), rows)


def benchmark_headline(run: str) -> str:
    """The README's short form of the benchmark table."""
    results = load(f"benchmark/{run}/results.json")
    optimal = results.get("comparison_vs_optimal")
    rows = []
    for name in results["benchmark"]["policies"]:
        p = results["policies"][name]
        ratio = results["comparison_vs_yoyo"][name]["capture_time_median_ratio"]
        rows.append([f"`{name}`", _pct(p["success_rate"]), _num(p["capture_time_orbits"]["median"]), _ratio(ratio),
                     *([_ratio(optimal["policies"][name]["ratio_median"])] if optimal else []),
                     str(p["tension_violations"]), f"{p['tether_travel_m']:.0f}"])
    header = ["policy", "success", "capture median (orbits)", "vs yo-yo", *(["x optimal"] if optimal else []),
              "tension violations", "tether travel (m)"]
    return _table(header, ["---"] + ["---:"] * (len(header) - 1), rows)


def benchmark_run(run: str) -> str:
    """One line on how the run was made: its command, commit, episodes and seed."""
    bench = load(f"benchmark/{run}/results.json")["benchmark"]
    command = re.sub(r"--out \S+", "--out DIR", bench["command"])
    return (f"Made by `{command}` at commit {bench['git_commit'][:7]}: {bench['episodes']:,} "
            f"\"{bench['scenario']}\" episodes from seed {bench['seed']:,}, every policy on the same initial states, "
            f"in {bench['wall_time_s']:.0f} s.\n")


def seeds_table(models: list[str]) -> str:
    """Each seed's benchmark figures, side by side for several sweeps."""
    sweeps = [load(f"models/{m}/seeds.json") for m in models]
    header = ["seed"]
    for m in models:
        header += [f"{m}: success", "median (orbits)", "vs yo-yo", "time to goal (s)"]
    rows = []
    for i, seed in enumerate(sweeps[0]["seeds"]):
        row = [str(seed["seed"])]
        for sweep in sweeps:
            s = sweep["seeds"][i]
            b = s["benchmark"]
            row += [_pct(b["success_rate"]), _num(b["capture_time_orbits"]["median"]),
                    _ratio(b["median_ratio_to_yoyo"]), _num(s["time_to_goal_s"], ".0f")]
        rows.append(row)
    return _table(header, ["---:"] * len(header), rows)


AGGREGATES = [
    ("capture_time_iqm_orbits", "IQM of capture time (orbits)"),
    ("success_rate_iqm", "IQM of success"),
    ("median_capture_ratio_iqm", "IQM of the median-capture ratio to the law"),
    ("probability_of_improvement_over_yoyo", "P(a seed captures an episode sooner than the law)"),
]


def seeds_aggregates(models: list[str]) -> str:
    """rliable's aggregates over the seeds, with their 95 % stratified-bootstrap CIs."""
    sweeps = [load(f"models/{m}/seeds.json") for m in models]
    rows = []
    for key, label in AGGREGATES:
        row = [label]
        for sweep in sweeps:
            a = sweep["aggregate"][key]
            row.append(f"{a['point']:.3f} ({a['ci95'][0]:.3f}-{a['ci95'][1]:.3f})")
        rows.append(row)
    rows.append(["median time to goal (s)"] + [f"{s['time_to_goal_median_s']:.0f}" for s in sweeps])
    rows.append(["every seed meets the goal"] + ["yes" if s["all_meet_goal"] else "no" for s in sweeps])
    return _table([""] + [f"`{m}`" for m in models], ["---"] * (len(models) + 1), rows)


def training_records(models: list[str]) -> str:
    """What each shipped model's training run recorded."""
    rows = []
    for m in models:
        r = load(f"models/{m}/training_run.json")
        best = r["best_eval"]
        rows.append([f"`{m}`", f"`{r['command']}`", str(r["seed"]), f"{r['timesteps_done']:,}",
                     f"{r['wall_time_s']:.0f}", r["git_commit"][:7] + (" (dirty)" if r["git_dirty"] else ""),
                     f"{best['timesteps']:,}", _pct(best["success_rate"]), _num(best["capture_time_median_orbits"])])
    header = ["model", "command", "seed", "steps", "wall time (s)", "commit", "best checkpoint (steps)",
              "its validation success", "its validation median (orbits)"]
    return _table(header, ["---", "---", "---:", "---:", "---:", "---", "---:", "---:", "---:"], rows)


def algorithms_from_scratch() -> str:
    """The table of `tether-rl algorithms` from docs/data/algorithms/results.json, by the function that wrote the
    run's table.md; a marked note while no full run is published."""
    path = DATA / "algorithms" / "results.json"
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))  # mkdocs loads this hook by path: the project may not be importable yet
    from agents.app.algorithms.table import NOT_RUN, results_markdown

    return results_markdown(json.loads(path.read_text())) if path.is_file() else NOT_RUN


RENDERERS: dict[str, Callable[[], str]] = {
    "benchmark_rigid": lambda: benchmark_full("rigid"),
    "benchmark_rigid_headline": lambda: benchmark_headline("rigid"),
    "benchmark_rigid_run": lambda: benchmark_run("rigid"),
    "benchmark_elastic": lambda: benchmark_full("elastic"),
    "benchmark_elastic_run": lambda: benchmark_run("elastic"),
    "benchmark_measured": lambda: benchmark_full("measured"),
    "benchmark_measured_run": lambda: benchmark_run("measured"),
    "seeds_rigid": lambda: seeds_table(["ppo_default", "ppo_e2e"]),
    "seeds_rigid_aggregates": lambda: seeds_aggregates(["ppo_default", "ppo_e2e"]),
    "seeds_elastic": lambda: seeds_table(["ppo_elastic"]),
    "seeds_elastic_aggregates": lambda: seeds_aggregates(["ppo_elastic"]),
    "algorithms_from_scratch": algorithms_from_scratch,
    "training_records": lambda: training_records(["ppo_default", "ppo_e2e", "ppo_elastic", "ppo_measured"]),
}


def render_blocks(markdown: str) -> str:
    """The Markdown with every generated block rendered afresh; an unknown block name is an error."""

    def replace(match: re.Match[str]) -> str:
        name = match.group(2)
        if name not in RENDERERS:
            raise KeyError(f"unknown generated block {name!r} (known: {', '.join(sorted(RENDERERS))})")
        return match.group(1) + RENDERERS[name]() + match.group(4)

    return BLOCK.sub(replace, markdown)


def block_names(markdown: str) -> list[str]:
    return [m.group(2) for m in BLOCK.finditer(markdown)]


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    return render_blocks(markdown)


def main(argv: list[str]) -> int:
    if argv not in (["--write"], ["--check"]):
        print("usage: python docs/hooks/results_tables.py --write | --check", file=sys.stderr)
        return 2
    stale = []
    for path in pages():
        text = path.read_text()
        fresh = render_blocks(text)
        if fresh != text:
            stale.append(path.relative_to(ROOT))
            if argv == ["--write"]:
                path.write_text(fresh)
    verb = "rewrote" if argv == ["--write"] else "stale"
    for path in stale:
        print(f"{verb}: {path}")
    return 1 if stale and argv == ["--check"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
