"""The benchmark's text: the comparison with the yo-yo law, the Markdown table and the verdict sentences."""

from __future__ import annotations

import math
from typing import Any

from agents.app.optimal.reference import optimal_note
from agents.decision_cost import DecisionCost
from agents.evaluation import EvaluationResult
from tether_env import TetherParams
from tether_env.task.models import tether_model_of

REFERENCE = "yoyo"
DECISION_COLUMN = "decision (us)"
GOAL = "success rate at least the yo-yo's, median capture time at most 0.7x the yo-yo's, zero tension violations"


def comparison(results: dict[str, EvaluationResult], reference: str = REFERENCE) -> dict[str, dict[str, Any]]:
    """Each policy against the reference (the yo-yo law): ratios and differences."""
    if reference not in results:
        return {}
    ref = results[reference].summary()
    out: dict[str, dict[str, Any]] = {}
    rc = ref["capture_time_orbits"]
    for label, r in results.items():
        s = r.summary()
        c = s["capture_time_orbits"]
        out[label] = {
            "capture_time_median_ratio": _ratio(c["median"], rc["median"]),
            "capture_time_p90_ratio": _ratio(c["p90"], rc["p90"]),
            "success_rate_difference": s["success_rate"] - ref["success_rate"],
            "tension_violations_difference": s["tension_violations"] - ref["tension_violations"],
            "tether_travel_ratio": _ratio(s["tether_travel_m"], ref["tether_travel_m"]),
            "meets_goal": _meets_goal(s, ref) if label != reference else None,
        }
    return out


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _meets_goal(s: dict[str, Any], ref: dict[str, Any]) -> bool:
    ratio = _ratio(s["capture_time_orbits"]["median"], ref["capture_time_orbits"]["median"])
    return bool(
        s["success_rate"] >= ref["success_rate"] and ratio is not None and ratio <= 0.7 and s["tension_violations"] == 0
    )


def _fmt(x: float | None, digits: int = 2) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def format_us(value: float | None) -> str:
    """A time in microseconds for the tables: one decimal below 100 us, whole microseconds (with commas) above."""
    if value is None:
        return "-"
    return f"{value:.1f}" if value < 100 else f"{value:,.0f}"


def _duration(us: float) -> str:
    """A time given in microseconds in its readable unit: s, ms or us."""
    if us >= 1e6:
        return f"{us / 1e6:.1f} s"
    return f"{us / 1e3:.1f} ms" if us >= 1e3 else f"{us:.1f} us"


def summary_table(
    results: dict[str, EvaluationResult],
    vs_optimal: dict[str, Any] | None = None,
    decision_costs: dict[str, DecisionCost] | None = None,
) -> str:
    """The Markdown table of the metrics, with the median capture-time ratio against the yo-yo law.

    ``vs_optimal`` (:func:`agents.app.optimal.reference.compare_with_optimal`) adds the column "x optimal";
    ``decision_costs`` (when any) the last column, each policy's median cost per decision in microseconds.
    """
    comp = comparison(results)
    optimal = (vs_optimal or {}).get("policies", {})
    extra = " x optimal |" if vs_optimal is not None else ""
    costs = decision_costs or {}
    last = f" {DECISION_COLUMN} |" if costs else ""
    align = "|---|---:|---:|---:|---:|---:|" + ("---:|" if extra else "") + "---:|---:|---:|---:|---:|---:|"
    lines = [
        "| policy | success | capture median (orbits) | p90 | mean | median vs yo-yo |" + extra + " tension violations "
        "| min tension (N/kg) | final roll (rad) | final pitch (rad) | final length error (m) | tether travel (m) |"
        + last,
        align + ("---:|" if last else ""),
    ]
    for label, r in results.items():
        s = r.summary()
        c = s["capture_time_orbits"]
        ratio = comp.get(label, {}).get("capture_time_median_ratio")
        cell = ""
        if vs_optimal is not None:
            x = optimal.get(label, {}).get("ratio_median")
            cell = f" {'-' if x is None else f'{x:.2f}x'} |"
        lines.append(
            f"| {label} | {100 * s['success_rate']:.1f}% | {_fmt(c['median'])} | {_fmt(c['p90'])} | {_fmt(c['mean'])} "
            f"| {'-' if ratio is None else f'{ratio:.2f}x'} |{cell} {s['tension_violations']} | {s['min_tension']:.2e} "
            f"| {s['final_roll_amplitude']:.4f} | {s['final_pitch_amplitude']:.4f} | {s['final_length_error']:.2f} "
            f"| {s['tether_travel_m']:.0f} |"
            + (f" {format_us(costs[label].median_us if label in costs else None)} |" if costs else "")
        )
    return "\n".join(lines) + "\n"


def decision_cost_note(decision_costs: dict[str, DecisionCost] | None, mpc: dict[str, Any] | None = None) -> str:
    """The line under the table that says what the decision column means ('' without one), and the MPC's cost
    (timed apart: it is not benchmarked)."""
    lines = []
    if decision_costs:
        first = next(iter(decision_costs.values()))
        episodes = "episode 0" if first.episodes == 1 else f"episodes 0-{first.episodes - 1}"
        lines.append(
            f"{DECISION_COLUMN}: the median wall-clock time of one decision (one observation to one action, one env, "
            f"batch of 1, on this machine) over every decision of {episodes}, after {first.warmup_decisions} "
            "untimed; with measured angles it includes the estimator's step; p95 and what each includes in "
            "results.json."
        )
    if mpc is not None:
        lines.append(
            f"mpc (timed only, not benchmarked; a whole minimum-time search at every decision): median "
            f"{_duration(mpc['median_us'])}, p95 {_duration(mpc['p95_us'])} over {mpc['decisions']} "
            f"decisions of episode 0, after {mpc['warmup_decisions']} untimed."
        )
    return "\n\n".join(lines)


def verdict(results: dict[str, EvaluationResult], reference: str = REFERENCE) -> str:
    """Plain sentences: which policy wins on what, against the yo-yo law."""
    if not results:
        return "No policy finished."
    if reference not in results:
        best = max(results, key=lambda k: results[k].summary()["success_rate"])
        return f"Without the yo-yo law in the run there is no reference; the highest success rate is {best}'s."
    ref = results[reference].summary()
    sentences = []
    for label, r in results.items():
        if label == reference:
            continue
        s = r.summary()
        groups: dict[str, list[str]] = {"better": [], "worse": [], "equal": []}

        def compare(name: str, mine: float | None, theirs: float | None, text: str, lower_is_better: bool) -> None:
            kind = _compare(mine, theirs, lower_is_better)
            if kind is not None:
                groups[kind].append(f"{name} ({text})")  # noqa: B023 - used within the iteration

        sr, rsr = s["success_rate"], ref["success_rate"]
        compare("success rate", sr, rsr, f"{100 * sr:.1f}% vs {100 * rsr:.1f}%", lower_is_better=False)
        m, rm = s["capture_time_orbits"]["median"], ref["capture_time_orbits"]["median"]
        ratio = _ratio(m, rm)
        text = f"{ratio:.2f}x the yo-yo's" if ratio is not None else f"{_fmt(m)} vs {_fmt(rm)} orbits"
        compare("median capture time", m, rm, text, lower_is_better=True)
        tv, rtv = s["tension_violations"], ref["tension_violations"]
        compare("tension violations", tv, rtv, f"{tv} vs {rtv}", lower_is_better=True)
        tt, rtt = s["tether_travel_m"], ref["tether_travel_m"]
        compare("tether travel", tt, rtt, f"{tt:.0f} m vs {rtt:.0f} m", lower_is_better=True)
        parts = [f"{kind} on {_join(items)}" for kind, items in groups.items() if items]
        sentence = f"**{label}** against the yo-yo law: " + "; ".join(parts) + "."
        if label not in ("zero",):
            sentence += f" It {'meets' if _meets_goal(s, ref) else 'does not meet'} the goal ({GOAL})."
        sentences.append(sentence)
    return "\n\n".join(sentences) if sentences else "Only the yo-yo law was run."


def _compare(mine: float | None, theirs: float | None, lower_is_better: bool) -> str | None:
    """'better', 'worse' or 'equal' for one metric (None: neither has a value)."""
    if mine is None and theirs is None:
        return None
    if mine is None or theirs is None:
        return "worse" if mine is None else "better"
    if math.isclose(mine, theirs, rel_tol=1e-9, abs_tol=1e-12):
        return "equal"
    return "better" if (mine < theirs) == lower_is_better else "worse"


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def summary_markdown(
    results: dict[str, EvaluationResult],
    scenario: str,
    seed: int,
    episodes: int,
    command: str,
    partial: bool,
    params: TetherParams | None = None,
    sensing: str = "exact state",
    vs_optimal: dict[str, Any] | None = None,
    decision_costs: dict[str, DecisionCost] | None = None,
    mpc_decision_cost: dict[str, Any] | None = None,
) -> str:
    """The content of ``summary.md``; ``sensing``: what the policies were shown (a label); with ``vs_optimal``,
    the "x optimal" column and a note on its episodes; with ``decision_costs``, the decision column and the
    line that says what it is (and the MPC's cost, timed apart)."""
    n = {label: len(r.episodes) for label, r in results.items()}
    lines = [
        f"# Benchmark: scenario {scenario!r}, {episodes} episodes, seed {seed}",
        "",
        f"Made by `{command}`. Every policy starts from the same initial conditions "
        f"(episode i: a single env reset with seed {seed} + i).",
        "",
        f"Observation: {sensing}"
        + (
            "."
            if sensing == "exact state"
            else " (every state policy runs through the estimator; success and capture are judged on the true state)."
        ),
        "",
    ]
    p = params or TetherParams()
    if tether_model_of(p).has_reel:
        slew = f"reel slew limit {p.reel_jerk_limit:g} m/s^3" if p.reel_jerk_limit > 0 else "no reel slew limit"
        lines += [
            f"Tether: elastic (axial stiffness k = EA/m = {p.axial_stiffness:g} m/s^2, damping ratio "
            f"{p.axial_damping_ratio:g}, {slew}); the tension column is the spring-damper force.",
            "",
        ]
    if partial:
        lines += [
            "**Partial results: the run was interrupted.** Episodes finished per policy: "
            + ", ".join(f"{k} {v}" for k, v in n.items()),
            "",
        ]
    lines += [summary_table(results, vs_optimal, decision_costs)]
    note = decision_cost_note(decision_costs, mpc_decision_cost)
    if note:
        lines += [note, ""]
    if vs_optimal is not None:
        lines += [optimal_note(vs_optimal), ""]
    lines += [verdict(results), ""]
    lines += [
        "Capture time: the earliest time from which the roll and pitch equivalent amplitudes stay within "
        f"{p.capture_roll_amplitude:g} and {p.capture_pitch_amplitude:g} rad and the length error within "
        f"{p.capture_length_error:g} m until the end of the episode (horizon {p.horizon_orbits:g} orbits); "
        "success: captured with no termination. "
        "Median and p90 count failures as never captured; the mean is over successes. Final amplitudes and "
        "length error are medians over episodes; tether travel is the mean total reeled length per episode.",
        "",
    ]
    return "\n".join(lines)
