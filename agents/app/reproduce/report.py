"""The reproduction's report: the table of the note's claims against the measurements, in words.

Everything here is text built from :class:`~agents.app.reproduce.measure.Measurements`'
numbers; nothing is measured here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.app.reproduce.measure import Measurements
from agents.app.reproduce.runs import LARGE_ROLL

#: Claims of the note, quoted for the table.
NOTE_ROLL_TIME_ORBITS = 7.0
NOTE_ZETA = 0.0495


def _agree(ok: bool, yes: str, no: str) -> str:
    return yes if ok else no


def _num(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def table_rows(m: Measurements) -> list[dict[str, Any]]:
    """The rows of the table: quantity, the note's claim, the measurement and the reason where they differ."""
    return [_roll_row(m), _zeta_row(m), _pitch_length_row(m), _deploy_row(m), _tension_row(m), _ten_row(m),
            _symmetry_row(m), _pitch_stroke_row(m), _length_row(m)]  # fmt: skip


def _roll_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    roll_t4, roll_t5 = nums["fig4_roll_time_orbits"], nums["fig5_roll_time_orbits"]
    return {
        "id": "roll_time",
        "quantity": "time for roll 0.2 -> 0.01 rad",
        "note": "about 7 orbits",
        "measured": f"{_num(roll_t4)} orbits (Fig. 4 case); {_num(roll_t5['min'])}-{_num(roll_t5['max'])} "
        f"over the {m.n_phases}-run Fig. 5 sweep",
        "value": roll_t4,
        "reason": _agree(abs(roll_t4 - NOTE_ROLL_TIME_ORBITS) <= 1.0, "agrees within an orbit", "differs"),
    }


def _zeta_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    zeta, roll_stroke = nums["zeta"], nums["roll_stroke_950_1050_s"]
    omega = m.params.orbit_rate
    consistent = abs(zeta["fit"] - zeta["from_time"]) <= 0.1 * zeta["fit"]
    return {
        "id": "zeta",
        "quantity": "effective roll damping ratio",
        "note": "0.0495 (instantaneous yo-yo (2/pi) ln(1050/950) = 0.0637)",
        "measured": f"{_num(zeta['fit'], 4)} (log-linear fit of the Eq. 12a amplitude, omega_n = 2 omega); "
        f"{_num(zeta['from_time'], 4)} from ln(0.2/0.01) / (2 omega T_0.01)",
        "value": zeta["fit"],
        "reason": f"below the instantaneous {nums['zeta_instantaneous']:.4f} because each roll stroke takes "
        f"{roll_stroke:.0f} s (950 <-> 1,050 m), {math.degrees(2 * omega * roll_stroke):.0f} deg of roll "
        "phase, not an impulse; the note's 0.0495 is inconsistent with its own 7 orbits (0.0495 would take "
        f"{math.log(20.0) / (2.0 * NOTE_ZETA * 2.0 * math.pi):.1f}), while the measured fit and time "
        f"{_agree(consistent, 'agree', 'disagree')} with each other",
    }


def _pitch_length_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    pl5, pl10, final_roll = (
        nums["fig5_pitch_length_orbits"],
        nums["ten_pitch_length_orbits"],
        nums["final_roll_amplitude"],
    )
    n = m.n_phases
    return {
        "id": "pitch_length_duration",
        "quantity": "duration of pitch + length control (roll damped -> captured)",
        "note": "less than one orbit",
        "measured": f"Fig. 5 sweep median {_num(pl5['median'])}, max {_num(pl5['max'])} orbits; "
        f"10 % sweep median {_num(pl10['median'])}, max {_num(pl10['max'])} orbits",
        "value": pl5["max"],
        "reason": _agree(pl5["max"] < 1.0 and pl10["max"] < 1.0, "agrees", "exceeds one orbit in some runs")
        + f"; the roll yo-yo restarted after a pitch or length stroke in {nums['fig5_roll_restarts']}/{n} and "
        f"{nums['ten_roll_restarts']}/{n} runs: the yo-yo stops just inside the barrier (final roll "
        f"{_num(final_roll['min'], 4)}-{_num(final_roll['max'], 4)} rad) and a pitch retraction the rate "
        "inhibit allows can lift it back over; a deployment started at the Eq. 13 angle leaves a residual "
        "pitch that needs another stroke half a pitch cycle later (see the pitch stroke row)",
    }


def _deploy_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    h0 = m.params.control_interval
    deploy_h0, deploy_1 = nums["deploy_100m"][f"{h0:g}s"]["time_s"], nums["deploy_100m"]["1s"]["time_s"]
    cosh_time, eq9_time = nums["cosh_100m_s"], nums["eq9_100m_s"]
    return {
        "id": "deploy_100m",
        "quantity": "time for a 100 m deployment (1,000 -> 1,100 m, rest to rest)",
        "note": "about 250 s",
        "measured": f"{_num(deploy_h0, 0)} s at {h0:g} s control, {_num(deploy_1, 0)} s at 1 s "
        f"(exact cosh profile {cosh_time:.0f} s + brake); retraction "
        f"{_num(nums['retract_100m'][f'{h0:g}s']['time_s'], 0)} s",
        "value": deploy_h0,
        "reason": f"the law uses the exact profile L = L0 cosh(1.5 omega t) ({cosh_time:.0f} s for 100 m), "
        f"not the series of Eq. 9 ({eq9_time:.0f} s integrated, and Eq. 9 asks for more than "
        "3 omega^2 L late in the stroke); the rest is the brake and the whole-interval timing",
    }


def _tension_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    lowest, omega2l = nums["min_tension_law_runs"], nums["omega2_l_nominal"]
    viol = nums["tension_violations"]
    return {
        "id": "min_tension",
        "quantity": "minimum tension over all runs",
        "note": "never negative",
        "measured": f"{lowest:.3g} N/kg = {lowest / omega2l:.3f} m omega^2 L_nom over the law's "
        f"runs; tension violations: {viol['default_interval']} at {m.params.control_interval:g} s, "
        f"{viol['fine_interval']} at 1 s",
        "value": lowest,
        "reason": _agree(lowest > 0, "agrees", "a tension violation occurred")
        + f" (margin {lowest / omega2l:.3f} m omega^2 L_nom): the lowest tension comes when a "
        "retraction is slowed at (1.5 omega)^2 L while the pumped pitch librates at about 0.2 rad "
        "against the orbit direction",
    }


def _ten_row(m: Measurements) -> dict[str, Any]:
    nums = m.numbers
    cap10, cap5, n = nums["ten_capture_orbits"], nums["fig5_capture_orbits"], m.n_phases
    return {
        "id": "ten_percent",
        "quantity": "roll 0.1 rad, pitch 0.1 rad, length +10 % (1,100 m): time to capture",
        "note": "damped within 6 to 7 orbits",
        "measured": f"median {_num(cap10['median'])}, range {_num(cap10['min'])}-{_num(cap10['max'])} orbits "
        f"over {n} roll phases ({cap10['missing']} not captured); the Fig. 5 case (roll 0.2 rad): "
        f"median {_num(cap5['median'])}, max {_num(cap5['max'])}",
        "value": cap10["median"],
        "reason": _agree(cap10["max"] <= 7.0 and cap10["missing"] == 0, "agrees", "mostly agrees")
        + f": {nums['ten_over_7_orbits']} of {n} runs take longer than 7 orbits (the end game, see the pitch + "
        "length row); the time is set by the initial roll (the Fig. 5 case, 0.2 rad, takes longer)",
    }


def _symmetry_row(m: Measurements) -> dict[str, Any]:
    mirror, same = m.numbers["symmetry_mirror_k_k4"], m.numbers["symmetry_same_k_k8"]
    worst = max(mirror["theta_rad"], mirror["phi_rad"])
    return {
        "id": "symmetry",
        "quantity": "runs 180 deg of roll phase apart (k, k + 4 in the 1/16-orbit sweep)",
        "note": "identical",
        "measured": f"largest difference in theta {mirror['theta_rad']:.1e} rad, in L "
        f"{mirror['length_m']:.1e} m, largest phi_k + phi_k+4 {mirror['phi_rad']:.1e} rad over "
        f"{mirror['pairs']} pairs; runs 180 deg of orbit apart (k, k + 8, same initial state): largest "
        f"difference in L {same['length_m']:.1e} m",
        "value": worst,
        "reason": _agree(
            worst < 1e-6 and mirror["length_m"] < 1e-3,
            "agrees: mirror images in roll, identical in pitch and length",
            "disagrees: an event fell on the other side of a sample in one of a pair",
        ),
    }


def _pitch_stroke_row(m: Measurements) -> dict[str, Any]:
    note, alt = m.numbers["pitch_stroke_eq13"], m.numbers["pitch_stroke_deploy_0444"]
    return {
        "id": "pitch_stroke",
        "quantity": "one pitch stroke from a 0.05-rad pitch-only libration: residual amplitude",
        "note": "reduced to well within the desired minimum (0.01 rad)",
        "measured": "over 8 pitch phases, median / max: retraction "
        f"{_num(note['retract']['median_residual_amplitude'], 4)} / "
        f"{_num(note['retract']['max_residual_amplitude'], 4)} rad, deployment "
        f"{_num(note['deploy']['median_residual_amplitude'], 4)} / "
        f"{_num(note['deploy']['max_residual_amplitude'], 4)} rad with Eq. 13 (0.222), deployment "
        f"{_num(alt['deploy']['median_residual_amplitude'], 4)} / "
        f"{_num(alt['deploy']['max_residual_amplitude'], 4)} rad with 0.444; pitch energy removed "
        f">= {100 * (1 - note['max_energy_ratio']):.1f} % in every run",
        "value": note["max_energy_ratio"],
        "reason": "Eq. 13's 0.222 (theta_dot/omega)^1.5 is what a first-order analysis gives for a retraction "
        "that starts fast; a deployment from rest needs twice that (0.444); the maxima are the runs that "
        "start at the pitch zero crossing, already past theta_start",
    }


def _length_row(m: Measurements) -> dict[str, Any]:
    len_time = m.numbers["length_only_capture_orbits"]
    return {
        "id": "length_1100",
        "quantity": "length 1,100 -> 1,000 m (no libration): time to capture",
        "note": "length control in less than one orbit (with pitch)",
        "measured": f"{_num(len_time, 3)} orbits",
        "value": len_time,
        "reason": _agree(len_time < 1.0, "agrees", "slower than one orbit")
        + f": two steps half a pitch period ({math.pi / math.sqrt(3.0) / (2.0 * math.pi):.2f} orbit) apart",
    }


def _sources(counts: dict[str, dict[str, int]]) -> str:
    parts = []
    for key, label in (("all", "while roll > phi_m"), ("large", f"while roll > {LARGE_ROLL:g} rad")):
        total = sum(counts[key].values())
        if total:
            shares = ", ".join(f"{100 * v / total:.0f} % {k}" for k, v in counts[key].items())
            parts.append(f"{total} {label} ({shares})")
    return "; ".join(parts) if parts else "none"


def markdown(result: dict[str, Any]) -> str:
    lines = [
        "# The note's results reproduced with the yo-yo law",
        "",
        "All values measured by `tether-rl reproduce` in `TetherLibration-v0` (same limits as every policy).",
        "",
        "| quantity | note | measured | reason where they differ |",
        "|---|---|---|---|",
    ]
    for row in result["table"]:
        cells = [str(row[key]).replace("|", "\\|") for key in ("quantity", "note", "measured", "reason")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Control interval", ""]
    iv = result["intervals"]
    d = iv["default"]
    lines.append(
        f"- {d['control_interval_s']:g} s: Fig. 4 roll 0.2 -> 0.01 rad in {_num(d['fig4_roll_time_orbits'])} orbits; "
        f"Fig. 5 sweep captured in {_num(d['fig5_capture_orbits']['min'])}-{_num(d['fig5_capture_orbits']['max'])} "
        f"orbits, final |length error| <= {_num(d['fig5_final_length_error_m']['max'], 3)} m, "
        f"min tension {d['min_tension']:.3g} N/kg, {d['tension_violations']} tension violations. Roll events "
        f"detected: {_sources(d['roll_event_sources'])}."
    )
    if "1s" in iv:
        f = iv["1s"]
        lines.append(
            f"- 1 s: Fig. 4 roll in {_num(f['fig4_roll_time_orbits'])} orbits; Fig. 5 sweep captured in "
            f"{_num(f['fig5_capture_orbits']['min'])}-{_num(f['fig5_capture_orbits']['max'])} orbits, final |length "
            f"error| <= {_num(f['fig5_final_length_error_m']['max'], 3)} m, min tension {f['min_tension']:.3g} N/kg, "
            f"{f['tension_violations']} tension violations. Roll events detected: {_sources(f['roll_event_sources'])}."
        )
    lit = iv["note_thresholds_only_default_interval"]
    lines.append(
        f"- {d['control_interval_s']:g} s with the note's thresholds alone (|phi| < 0.001 rad, |phi_dot| < 0.001 "
        f"omega, no event prediction): terminations {lit['terminations']}, min tension {lit['min_tension']:.3g} "
        f"N/kg. Roll events detected: {_sources(lit['roll_event_sources'])}."
    )
    lines += ["", f"Wall time {result['wall_s']:.1f} s.", ""]
    return "\n".join(lines)
