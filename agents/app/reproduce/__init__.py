"""Reproduce the note's results with the yo-yo law in the environment.

``tether-rl reproduce --out DIR`` (or :func:`reproduce`) runs, all through the
vector environment so the same limits apply as for any other policy:

* the note's Fig. 4 case: roll 0.2 rad from rest at a 1-km tether, pitch zero
  (roll damping pumps pitch);
* the Fig. 5 case, a typical capture with roll, pitch and length perturbed
  (roll 0.2 rad, pitch 0.1 rad, 1,100 m);
* the phase sweep: the Fig. 5 case with the initial roll phase advanced by
  1/16 orbit per run, 16 runs;
* the "simultaneous 10 %" case (roll 0.1 rad, pitch 0.1 rad, 1,100 m), also
  swept over 16 roll phases;
* single strokes (100 m deployment and retraction), one pitch stroke from a
  pitch-only libration, length 1,100 m -> 1,000 m;
* the Fig. 5 sweep again at a 1-s control interval, and at 10 s with the note's
  event thresholds alone.

Reading of the phase sweep.  "Advancing the phase of the initial roll angle
by 1/16 of an orbit period" is read as starting the roll libration
``T_orbit / 16`` later along its linear mode: with the roll frequency 2 omega
that is a roll-phase step of ``2 omega T_orbit / 16 = pi / 4``, so the 16 runs
cover two roll cycles.  "Initial roll conditions separated by 180 deg" is read
as 180 deg of roll phase, runs ``k`` and ``k + 4``: their initial rolls are
mirror images (phi, phi_dot) -> (-phi, -phi_dot), and Eqs. (1)-(3) are
symmetric under that mirror, so pitch and length must agree exactly and roll
must be mirrored (this tests that the law has no sign bias).  Runs ``k`` and
``k + 8`` (180 deg of orbit) start from the same state and agree trivially;
both disagreements are measured and reported.

Every number in the table is measured by this code at run time
(:mod:`~agents.app.reproduce.measure`); the sentences of the table are written from
those numbers (:mod:`~agents.app.reproduce.report`).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.app.reproduce.figures import plot_case, plot_sweep
from agents.app.reproduce.measure import Measurements, Progress, interval_numbers, measure
from agents.app.reproduce.report import NOTE_ZETA, markdown, table_rows
from agents.app.reproduce.runs import FIG4_CASE, FIG5_CASE, TEN_PERCENT_CASE, BatchRun, run_batch, sweep_states
from agents.files import atomic_write_text
from baselines.yoyo import YoYoParams, YoYoPolicy
from tether_env import TetherParams

OUTPUT_FILES = ("fig4.png", "fig5.png", "phase_sweep.png", "results.md", "results.json")

MAX_PHASES = 256
"""Runs of each phase sweep: every run keeps its whole trajectory, and the sweep is run again at a 1-s
control interval; 16 runs take 343 MB in all and 64 runs 457 MB (measured), about 2.4 MB per run of
12 orbits, so 256 runs take about 1 GB.  (16 runs already cover two roll cycles.)"""
MAX_HORIZON_ORBITS = 120.0
"""Horizon of every run (orbits): the memory grows with it, 10 times the env's 12 orbits at most."""


def reproduce(
    out: Path,
    n_phases: int = 16,
    horizon_orbits: float | None = None,
    fine: bool = True,
    params: TetherParams | None = None,
    law: YoYoParams | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run every case, write :data:`OUTPUT_FILES` into ``out``; return the JSON content.

    ``progress`` is called with a line before each stage of runs.  ValueError, before anything is
    written, for ``n_phases`` outside 1 ... :data:`MAX_PHASES` or a horizon above :data:`MAX_HORIZON_ORBITS`.
    """
    t_start = time.perf_counter()
    if isinstance(n_phases, bool) or not isinstance(n_phases, int) or not 1 <= n_phases <= MAX_PHASES:
        raise ValueError(f"n_phases must be an integer from 1 to {MAX_PHASES}, got {n_phases!r}")
    if horizon_orbits is not None and not 0 < horizon_orbits <= MAX_HORIZON_ORBITS:
        raise ValueError(f"horizon_orbits must be > 0 and at most {MAX_HORIZON_ORBITS:g}, got {horizon_orbits!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = params if params is not None else TetherParams()
    if horizon_orbits is not None:
        base = replace(base, horizon_orbits=horizon_orbits)
    law = law if law is not None else YoYoParams()
    m = measure(base, law, n_phases, fine, progress)
    if progress is not None:
        progress("figures and report")
    _write_figures(out, m)
    result = _result(m)
    result["wall_s"] = time.perf_counter() - t_start
    atomic_write_text(out / "results.json", json.dumps(_plain(result), indent=2) + "\n")
    atomic_write_text(out / "results.md", markdown(result))
    return result


def _write_figures(out: Path, m: Measurements) -> None:
    h0 = m.params.control_interval
    fig4_runs = [(m.main, 0, f"{h0:g} s control", "-")]
    fig5_runs = [(m.main, 1, f"{h0:g} s control", "-")]
    if m.fine is not None:
        fig4_runs.append((m.fine, 0, "1 s control", "--"))
        fig5_runs.append((m.fine, 1, "1 s control", "--"))
    plot_case(out / "fig4.png", fig4_runs, "Fig. 4 case: capture for initial pitch = 0 (roll 0.2 rad, 1,000 m)")
    plot_case(
        out / "fig5.png", fig5_runs, "Fig. 5 case: typical capture (roll 0.2 rad, pitch 0.1 rad, 1,100 m, 600 nmi)"
    )
    plot_sweep(
        out / "phase_sweep.png",
        m.sweep5,
        f"Fig. 5 case, initial roll phase advanced 1/16 orbit per run ({m.n_phases} runs); dotted: capture",
    )


def _result(m: Measurements) -> dict[str, Any]:
    nums, base = m.numbers, m.params
    orbit = base.orbit_period
    omega2l = nums["omega2_l_nominal"]
    return {
        "table": table_rows(m),
        "intervals": interval_numbers(m),
        "cases": {
            "fig4": dict(zip(("roll_rad", "pitch_rad", "length_m"), FIG4_CASE, strict=True)),
            "fig5": dict(zip(("roll_rad", "pitch_rad", "length_m"), FIG5_CASE, strict=True)),
            "ten_percent": dict(zip(("roll_rad", "pitch_rad", "length_m"), TEN_PERCENT_CASE, strict=True)),
            "phase_sweep": {"runs": m.n_phases, "roll_phase_step_rad": 2 * base.orbit_rate * orbit / 16},
        },
        "details": {
            "zeta": {**nums["zeta"], "instantaneous": nums["zeta_instantaneous"], "note": NOTE_ZETA},
            **{
                key: nums[key]
                for key in (
                    "deploy_100m",
                    "retract_100m",
                    "cosh_100m_s",
                    "roll_stroke_950_1050_s",
                    "eq9_100m_s",
                    "pitch_stroke_eq13",
                    "pitch_stroke_deploy_0444",
                    "min_tension_all_runs",
                    "tension_violations",
                    "symmetry_mirror_k_k4",
                    "symmetry_same_k_k8",
                )
            },
            "min_tension_over_omega2L": nums["min_tension_all_runs"] / omega2l,
            "fig5_sweep": {
                "roll_time_orbits": m.sweep5.roll_time / orbit,
                "capture_time_orbits": m.sweep5.capture_time / orbit,
                "min_tension": m.sweep5.min_tension,
                "reason": m.sweep5.reason,
            },
            "ten_percent_sweep": {
                "capture_time_orbits": m.sweep10.capture_time / orbit,
                "reason": m.sweep10.reason,
            },
        },
        "config": {
            "law": YoYoPolicy(base, params=m.law).describe(),
            "horizon_orbits": base.horizon_orbits,
            "orbit_period_s": orbit,
            "capture_bounds": [base.capture_roll_amplitude, base.capture_pitch_amplitude, base.capture_length_error],
        },
    }


def _plain(obj: Any) -> Any:
    """Plain JSON data: numpy scalars and arrays become Python numbers and lists."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


__all__ = ["MAX_HORIZON_ORBITS", "MAX_PHASES", "OUTPUT_FILES", "BatchRun", "reproduce", "run_batch", "sweep_states"]
