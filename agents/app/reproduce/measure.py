"""Every measurement of the reproduction, as numbers: the runs, then what is read off them.

:func:`measure` runs all the cases and returns a :class:`Measurements`: the runs
themselves (for the figures) and a flat dict of numbers (for the report and
``results.json``).  No sentence is written here; :mod:`agents.app.reproduce.report`
turns the numbers into the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from agents.app.reproduce.runs import (
    FIG4_CASE,
    FIG5_CASE,
    TEN_PERCENT_CASE,
    BatchRun,
    eq9_deploy_time,
    orbits,
    pitch_stroke_residuals,
    roll_damping_ratio,
    roll_restarts,
    run_batch,
    spread,
    stroke_time,
    sweep_states,
    symmetry,
)
from baselines.yoyo import YoYoParams
from tether_env import TetherParams
from tether_env.physics.rigid import linear_mode_state

Progress = Callable[[str], None]


@dataclass
class Measurements:
    """The runs of the reproduction and the numbers read off them."""

    params: TetherParams
    law: YoYoParams
    n_phases: int
    main: BatchRun
    """Fig. 4 case (run 0), Fig. 5 sweep, 10 % sweep, the length-only case (last run)."""
    sweep5: BatchRun
    sweep10: BatchRun
    literal: BatchRun
    """Fig. 4 and Fig. 5 cases with the note's event thresholds alone."""
    fine: BatchRun | None
    """Fig. 4 and Fig. 5 cases at a 1-s control interval (None when skipped)."""
    numbers: dict[str, Any]


def _sub(run: BatchRun, sl: slice) -> BatchRun:
    return BatchRun(
        run.params,
        run.t,
        {k: v[:, sl] for k, v in run.series.items()},
        run.roll_time[sl],
        run.capture_time[sl],
        run.min_tension[sl],
        run.reason[sl],
        {k: v[sl] for k, v in run.final.items()},
        run.event_sources,
        run.wall_s,
    )


def measure(
    base: TetherParams, law: YoYoParams, n_phases: int, fine: bool, progress: Progress | None = None
) -> Measurements:
    """Run every case of the note with the yo-yo law and measure them."""
    say = progress or (lambda _: None)
    fig4 = sweep_states(FIG4_CASE, 1, base)
    fig5 = sweep_states(FIG5_CASE, n_phases, base)
    ten = sweep_states(TEN_PERCENT_CASE, n_phases, base)
    length_only = linear_mode_state(0.0, 0.0, 0.0, 0.0, 1100.0, base.orbit_rate).reshape(1, 6)
    say(f"main batch: Fig. 4 case, {n_phases}-run Fig. 5 and 10 % sweeps, length-only case")
    main = run_batch(np.vstack([fig4, fig5, ten, length_only]), base, law)
    fine_run = None
    if fine:
        say("Fig. 4 and Fig. 5 cases at a 1-s control interval")
        fine_run = run_batch(np.vstack([fig4, fig5]), replace(base, control_interval=1.0), law, record_every=10)
    say("Fig. 4 and Fig. 5 cases with the note's event thresholds alone")
    literal = run_batch(np.vstack([fig4, fig5]), base, replace(law, robust_events=False))
    m = Measurements(
        params=base,
        law=law,
        n_phases=n_phases,
        main=main,
        sweep5=_sub(main, slice(1, 1 + n_phases)),
        sweep10=_sub(main, slice(1 + n_phases, 1 + 2 * n_phases)),
        literal=literal,
        fine=fine_run,
        numbers={},
    )
    say("single strokes and pitch strokes")
    m.numbers = {**_capture_numbers(m), **_manoeuvre_numbers(base, law), **_tension_numbers(m)}
    return m


def _capture_numbers(m: Measurements) -> dict[str, Any]:
    base, n_phases = m.params, m.n_phases
    orbit = base.orbit_period
    main, sweep5, sweep10 = m.main, m.sweep5, m.sweep10
    final_roll = spread(np.concatenate([sweep5.final["roll_amplitude"], sweep10.final["roll_amplitude"]]))
    return {
        "zeta": roll_damping_ratio(main, 0),
        "zeta_instantaneous": (2.0 / math.pi) * math.log(m.law.upper_length / m.law.lower_length),
        "fig4_roll_time_orbits": orbits(main.roll_time[0], base),
        "fig5_roll_time_orbits": spread(sweep5.roll_time / orbit),
        "fig5_pitch_length_orbits": spread((sweep5.capture_time - sweep5.roll_time) / orbit),
        "ten_pitch_length_orbits": spread((sweep10.capture_time - sweep10.roll_time) / orbit),
        "fig5_capture_orbits": spread(sweep5.capture_time / orbit),
        "ten_capture_orbits": spread(sweep10.capture_time / orbit),
        "ten_over_7_orbits": int(np.sum(~(sweep10.capture_time <= 7.0 * orbit))),
        "fig5_roll_restarts": roll_restarts(sweep5),
        "ten_roll_restarts": roll_restarts(sweep10),
        "final_roll_amplitude": final_roll,
        "symmetry_mirror_k_k4": symmetry(sweep5, 4, mirror=True),
        "symmetry_same_k_k8": symmetry(sweep5, 8, mirror=False),
        "length_only_capture_orbits": orbits(main.capture_time[1 + 2 * n_phases], base),
        "fig5_final_length_error_m": spread(np.abs(sweep5.final["length_error"])),
    }


def _manoeuvre_numbers(base: TetherParams, law: YoYoParams) -> dict[str, Any]:
    h0 = base.control_interval
    intervals = (h0, 1.0)
    deploy = {f"{h:g}s": stroke_time(replace(base, control_interval=h), 1000.0, 1100.0) for h in intervals}
    retract = {f"{h:g}s": stroke_time(replace(base, control_interval=h), 1100.0, 1000.0) for h in intervals}
    return {
        "deploy_100m": deploy,
        "retract_100m": retract,
        "roll_stroke_950_1050_s": stroke_time(base, law.lower_length, law.upper_length)["time_s"],
        "cosh_100m_s": math.acosh(1.1) / (law.deploy_rate_factor * base.orbit_rate),
        "eq9_100m_s": eq9_deploy_time(base, 1000.0, 100.0, law.deploy_rate_factor),
        "pitch_stroke_eq13": pitch_stroke_residuals(base, 0.05, 8, law),
        "pitch_stroke_deploy_0444": pitch_stroke_residuals(base, 0.05, 8, replace(law, pitch_start_coeff_deploy=0.444)),
    }


def _tension_numbers(m: Measurements) -> dict[str, Any]:
    runs = [m.main, m.literal] + ([m.fine] if m.fine is not None else [])
    min_tension = min(float(np.nanmin(r.min_tension)) for r in runs)
    law_runs = [m.main] + ([m.fine] if m.fine is not None else [])
    return {
        "min_tension_all_runs": min_tension,
        "min_tension_law_runs": min(float(np.nanmin(r.min_tension)) for r in law_runs),
        "omega2_l_nominal": m.params.orbit_rate**2 * m.params.nominal_length,
        "tension_violations": {
            "default_interval": sum(r == "tension" for r in m.main.reason),
            "fine_interval": sum(r == "tension" for r in m.fine.reason) if m.fine is not None else None,
            "note_thresholds_only": sum(r == "tension" for r in m.literal.reason),
        },
    }


def interval_numbers(m: Measurements) -> dict[str, Any]:
    """The comparison of control intervals (``results.json``'s ``intervals``)."""
    base, n_phases, orbit = m.params, m.n_phases, m.params.orbit_period
    nums = m.numbers
    literal = m.literal
    out: dict[str, Any] = {
        "default": {
            "control_interval_s": base.control_interval,
            "fig4_roll_time_orbits": nums["fig4_roll_time_orbits"],
            "fig5_roll_time_orbits": nums["fig5_roll_time_orbits"],
            "fig5_capture_orbits": nums["fig5_capture_orbits"],
            "min_tension": float(np.nanmin(m.main.min_tension[: 1 + n_phases])),
            "tension_violations": nums["tension_violations"]["default_interval"],
            "roll_event_sources": m.main.event_sources,
            "fig5_final_length_error_m": nums["fig5_final_length_error_m"],
        },
        "note_thresholds_only_default_interval": {
            "fig4_roll_time_orbits": orbits(literal.roll_time[0], base),
            "fig5_capture_orbits": spread(literal.capture_time[1:] / orbit),
            "terminations": {r or "none": literal.reason.count(r) for r in sorted(set(literal.reason))},
            "roll_event_sources": literal.event_sources,
            "min_tension": float(np.nanmin(literal.min_tension)),
        },
    }
    if m.fine is not None:
        fine = m.fine
        out["1s"] = {
            "control_interval_s": 1.0,
            "fig4_roll_time_orbits": orbits(fine.roll_time[0], fine.params),
            "fig5_roll_time_orbits": spread(fine.roll_time[1:] / orbit),
            "fig5_capture_orbits": spread(fine.capture_time[1:] / orbit),
            "min_tension": float(np.nanmin(fine.min_tension)),
            "tension_violations": nums["tension_violations"]["fine_interval"],
            "fig5_final_length_error_m": spread(np.abs(fine.final["length_error"][1:])),
            "roll_event_sources": fine.event_sources,
        }
    return out
