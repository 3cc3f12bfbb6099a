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

Every number in the table is measured by this code at run time.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.yoyo import STROKE_LENGTH, STROKE_PITCH, STROKE_ROLL, LengthStrokePolicy, YoYoParams, YoYoPolicy
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.dynamics import STATE_FIELDS, linear_mode_state

FloatArray = npt.NDArray[np.float64]

#: The cases of the note, as (roll amplitude rad, pitch amplitude rad, length m); pitch starts at rest.
FIG4_CASE = (0.2, 0.0, 1000.0)
FIG5_CASE = (0.2, 0.1, 1100.0)
TEN_PERCENT_CASE = (0.1, 0.1, 1100.0)

#: Claims of the note, quoted for the table.
NOTE_ROLL_TIME_ORBITS = 7.0
NOTE_ZETA = 0.0495
NOTE_DEPLOY_100M_S = 250.0
#: Roll amplitude above which event detections are also counted separately (rad).
LARGE_ROLL = 0.05


def sweep_states(
    case: tuple[float, float, float], n_phases: int, params: TetherParams, phase_step_orbits: float = 1.0 / 16.0
) -> FloatArray:
    """Initial states of a phase sweep: run k starts the roll mode k * phase_step_orbits later.

    Roll phase psi_k = 2 omega * k * phase_step_orbits * T_orbit (pi/4 per run for 1/16 orbit);
    pitch and length are the same in every run.
    """
    roll, pitch, length = case
    omega = params.orbit_rate
    k = np.arange(n_phases, dtype=np.float64)
    psi = 2.0 * omega * k * phase_step_orbits * params.orbit_period
    return linear_mode_state(
        np.full(n_phases, roll), psi, np.full(n_phases, pitch), np.zeros(n_phases), np.full(n_phases, length), omega
    )


@dataclass
class BatchRun:
    """Recorded trajectories (every ``record_every`` steps) and per-run summaries of a batch."""

    params: TetherParams
    t: FloatArray
    """Record times (s), shape (K,)."""
    series: dict[str, FloatArray]
    """(K, N) arrays: theta, phi, length, length_dot (SI), roll_amplitude, pitch_amplitude (rad),
    tension (N/kg, lowest in the step), action, kind (stroke kind)."""
    roll_time: FloatArray
    """First time the roll equivalent amplitude is <= the capture bound (s; nan if never)."""
    capture_time: FloatArray
    """Earliest time from which the run stays captured to the end (s; nan if not captured at the end)."""
    min_tension: FloatArray
    """Lowest tension per unit mass over the run (N/kg)."""
    reason: list[str]
    """Termination reason per run ('' if it ran to the horizon)."""
    final: dict[str, FloatArray] = field(default_factory=dict)
    """Final roll and pitch amplitude (rad), length error (m)."""
    event_sources: dict[str, dict[str, int]] = field(default_factory=dict)
    """Roll events by how they were detected (all runs): "all" while the roll amplitude exceeds phi_m,
    "large" while it exceeds LARGE_ROLL."""
    wall_s: float = 0.0

    @property
    def n(self) -> int:
        return len(self.reason)


def run_batch(
    initial: FloatArray,
    params: TetherParams,
    law: YoYoParams | None = None,
    record_every: int = 1,
    policy: Any = None,
) -> BatchRun:
    """Run the yo-yo law (or ``policy``) from each initial state (rows of ``initial``) to the horizon."""
    initial = np.atleast_2d(np.asarray(initial, dtype=np.float64))
    n = initial.shape[0]
    env = TetherLibrationVectorEnv(n, params=params)
    obs, info = env.reset(options={"initial_state": {name: initial[:, i] for i, name in enumerate(STATE_FIELDS)}})
    pol = policy if policy is not None else YoYoPolicy(env, params=law)
    steps = params.max_episode_steps
    h = params.control_interval
    n_rec = steps // record_every + 1
    names = ("theta", "phi", "length", "length_dot", "roll_amplitude", "pitch_amplitude", "tension", "action", "kind")
    series = {name: np.full((n_rec, n), np.nan) for name in names}
    t_rec = np.zeros(n_rec)

    def record(j: int, step_info: dict[str, Any], action: FloatArray, kind: FloatArray, alive: Any) -> None:
        s = env.state
        t_rec[j] = step * h
        for name, value in (("theta", s.theta), ("phi", s.phi), ("length", s.length), ("length_dot", s.length_dot)):
            series[name][j] = np.where(alive, value, np.nan)
        for name in ("roll_amplitude", "pitch_amplitude", "tension"):
            series[name][j] = np.where(alive, step_info[name], np.nan)
        series["action"][j] = np.where(alive, action, np.nan)
        series["kind"][j] = np.where(alive, kind, np.nan)

    alive = np.ones(n, dtype=np.bool_)
    reason = [""] * n
    bound = params.capture_roll_amplitude
    roll_time = np.where(info["roll_amplitude"] <= bound, 0.0, np.nan)
    last_uncaptured = np.where(info["captured"], -1.0, 0.0)  # time of the last uncaptured sample
    min_tension = info["tension"].astype(np.float64).copy()
    step = 0
    record(0, info, np.zeros(n), np.zeros(n), alive)
    t0 = time.perf_counter()
    kind = np.zeros(n)
    sources = np.zeros(4, dtype=np.int64)
    sources_large = np.zeros(4, dtype=np.int64)
    for step in range(1, steps + 1):
        seen_roll = info["roll_amplitude"]
        action, _ = pol.predict(obs)
        if hasattr(pol, "stroke_kind"):
            kind = pol.stroke_kind.astype(np.float64)
            rolling = alive & (seen_roll > bound)
            src = pol.last_event_source
            sources += np.bincount(src[rolling], minlength=4)[:4]
            sources_large += np.bincount(src[alive & (seen_roll > LARGE_ROLL)], minlength=4)[:4]
        obs, _, terminated, _, info = env.step(action)
        tnow = step * h
        min_tension = np.where(alive, np.minimum(min_tension, info["tension"]), min_tension)
        newly = np.flatnonzero(terminated & alive)
        for i in newly:
            reason[i] = str(info["termination_reason"][i])
        ok = alive & ~terminated
        roll_time = np.where(np.isnan(roll_time) & ok & (info["roll_amplitude"] <= bound), tnow, roll_time)
        last_uncaptured = np.where(alive & ~(info["captured"] & ok), tnow, last_uncaptured)
        if step % record_every == 0:
            record(step // record_every, info, action.reshape(n).astype(np.float64), kind, alive)
        alive = ok
    wall = time.perf_counter() - t0
    end = steps * h
    capture_time = np.where(last_uncaptured < end, last_uncaptured + h, np.nan)
    capture_time = np.where(last_uncaptured < 0, 0.0, capture_time)
    capture_time = np.where(np.array([r == "" for r in reason]), capture_time, np.nan)
    final = {
        "roll_amplitude": np.asarray(info["roll_amplitude"], dtype=np.float64),
        "pitch_amplitude": np.asarray(info["pitch_amplitude"], dtype=np.float64),
        "length_error": np.asarray(info["length_error"], dtype=np.float64),
    }
    for key in final:
        final[key] = np.where(alive, final[key], np.nan)
    names3 = ((1, "threshold"), (2, "predicted"), (3, "late"))
    event_sources = {
        "all": {name: int(sources[code]) for code, name in names3},
        "large": {name: int(sources_large[code]) for code, name in names3},
    }
    return BatchRun(params, t_rec, series, roll_time, capture_time, min_tension, reason, final, event_sources, wall)


# ---------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------


def roll_damping_ratio(run: BatchRun, index: int = 0) -> dict[str, float]:
    """Effective roll damping ratio of one run, two ways.

    ``fit``: least-squares slope of ln(A_roll) against time from the start to the first time
    A_roll <= phi_m (A_roll the Eq. 12a equivalent amplitude), zeta = -slope / omega_n with the roll
    frequency omega_n = 2 omega.  ``from_time``: zeta = ln(A0 / phi_m) / (omega_n T) from the time
    T to reach phi_m.
    """
    omega_n = 2.0 * run.params.orbit_rate
    amp = run.series["roll_amplitude"][:, index]
    t = run.t
    t_end = run.roll_time[index]
    if not np.isfinite(t_end):
        return {"fit": math.nan, "from_time": math.nan}
    sel = (t <= t_end) & np.isfinite(amp) & (amp > 0)
    slope = np.polyfit(t[sel], np.log(amp[sel]), 1)[0]
    a0 = amp[0]
    return {
        "fit": float(-slope / omega_n),
        "from_time": float(math.log(a0 / run.params.capture_roll_amplitude) / (omega_n * t_end)),
    }


def stroke_time(params: TetherParams, start: float, target: float) -> dict[str, float]:
    """Time of one tension-safe stroke from rest at ``start`` to rest at ``target`` (no libration)."""
    env = TetherLibrationVectorEnv(1, params=params)
    obs, _ = env.reset(options={"initial_state": {"length": start}})
    pol = LengthStrokePolicy(env, target)
    h = params.control_interval
    max_rate = 0.0
    for k in range(1, params.max_episode_steps + 1):
        action, _ = pol.predict(obs)
        if pol.done[0]:
            s = env.state
            return {
                "time_s": (k - 1) * h,
                "final_length": float(s.length[0]),
                "final_rate": float(s.length_dot[0]),
                "max_rate": max_rate,
            }
        obs, _, terminated, _, _ = env.step(action)
        max_rate = max(max_rate, abs(float(env.state.length_dot[0])))
        if terminated[0]:
            break
    return {"time_s": math.nan, "final_length": math.nan, "final_rate": math.nan, "max_rate": max_rate}


def eq9_deploy_time(params: TetherParams, length: float, distance: float, factor: float = 1.5) -> float:
    """Time of a deployment that follows the note's Eq. 9, Ldot = f omega [dL + (2 L dL)^(1/2)],
    with L the current length (integrated with u = sqrt(dL), where dt = 2 du / (f omega (u + sqrt(2 L))))."""
    k = factor * params.orbit_rate
    u = np.linspace(0.0, math.sqrt(distance), 20001)
    f = 2.0 / (k * (u + np.sqrt(2.0 * (length + u * u))))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(u)))


def pitch_stroke_residuals(
    params: TetherParams, amplitude: float, n_phases: int, law: YoYoParams | None = None
) -> dict[str, Any]:
    """A pitch-only libration (roll zero, 1 km): pitch energy after / before its first pitch stroke.

    The pitch phase is swept over ``n_phases`` values; reported per stroke direction.
    """
    omega = params.orbit_rate
    psi = np.linspace(0.0, 2.0 * np.pi, n_phases, endpoint=False)
    init = linear_mode_state(
        np.zeros(n_phases), np.zeros(n_phases), np.full(n_phases, amplitude), psi, np.full(n_phases, 1000.0), omega
    )
    short = replace(params, horizon_orbits=min(params.horizon_orbits, 1.0))
    env = TetherLibrationVectorEnv(n_phases, params=short)
    obs, _ = env.reset(options={"initial_state": {name: init[:, i] for i, name in enumerate(STATE_FIELDS)}})
    pol = YoYoPolicy(env, params=law)
    before = np.full(n_phases, np.nan)
    after = np.full(n_phases, np.nan)
    direction = np.zeros(n_phases)
    prev = np.zeros(n_phases, dtype=np.int64)
    for _ in range(short.max_episode_steps):
        action, _ = pol.predict(obs)
        kind = pol.stroke_kind
        s = env.state
        energy = s.theta_dot**2 + 3.0 * omega**2 * s.theta**2
        started = (kind == STROKE_PITCH) & (prev != STROKE_PITCH) & np.isnan(before)
        before[started] = energy[started]
        direction[started] = np.sign(pol.stroke_target[started] - s.length[started])
        ended = (kind != STROKE_PITCH) & (prev == STROKE_PITCH) & np.isnan(after)
        after[ended] = energy[ended]
        prev = kind
        obs, *_ = env.step(action)
    ratio = after / before
    residual = np.sqrt(after) / (math.sqrt(3.0) * omega)
    out: dict[str, Any] = {"amplitude": amplitude, "phases": n_phases, "ratio": ratio.tolist()}
    for name, sign in (("deploy", 1.0), ("retract", -1.0)):
        sel = direction == sign
        out[name] = {
            "runs": int(sel.sum()),
            "max_energy_ratio": float(np.nanmax(ratio[sel])) if sel.any() else math.nan,
            "max_residual_amplitude": float(np.nanmax(residual[sel])) if sel.any() else math.nan,
            "median_residual_amplitude": float(np.nanmedian(residual[sel])) if sel.any() else math.nan,
        }
    out["max_energy_ratio"] = float(np.nanmax(ratio))
    return out


def roll_restarts(run: BatchRun) -> int:
    """Runs in which a roll stroke starts after a pitch or length stroke (roll pumped back over E_b)."""
    kind = run.series["kind"]
    count = 0
    for k in range(run.n):
        is_roll = kind[:, k] == STROKE_ROLL
        starts = np.flatnonzero(is_roll[1:] & ~is_roll[:-1]) + 1
        other = np.flatnonzero((kind[:, k] == STROKE_PITCH) | (kind[:, k] == STROKE_LENGTH))
        if other.size and starts.size and starts.max() > other.min():
            count += 1
    return count


def symmetry(run: BatchRun, offset: int, mirror: bool) -> dict[str, float]:
    """Largest disagreement between runs k and k + offset over the whole record.

    ``mirror``: roll compared as phi_k + phi_{k+offset} (mirror images); else phi_k - phi_{k+offset}.
    """
    n = run.n
    pairs = [(k, k + offset) for k in range(n - offset)]
    if not pairs:
        return {"pairs": 0, "theta_rad": math.nan, "phi_rad": math.nan, "length_m": math.nan}
    s = run.series
    d_theta = d_phi = d_len = 0.0
    for a, b in pairs:
        d_theta = max(d_theta, float(np.nanmax(np.abs(s["theta"][:, a] - s["theta"][:, b]))))
        other = -s["phi"][:, b] if mirror else s["phi"][:, b]
        d_phi = max(d_phi, float(np.nanmax(np.abs(s["phi"][:, a] - other))))
        d_len = max(d_len, float(np.nanmax(np.abs(s["length"][:, a] - s["length"][:, b]))))
    return {"pairs": len(pairs), "theta_rad": d_theta, "phi_rad": d_phi, "length_m": d_len}


def _orbits(value: float, params: TetherParams) -> float:
    return value / params.orbit_period


def _stats(values: FloatArray) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return {"min": math.nan, "median": math.nan, "max": math.nan, "missing": int(v.size)}
    return {
        "min": float(finite.min()),
        "median": float(np.median(finite)),
        "max": float(finite.max()),
        "missing": int(v.size - finite.size),
    }


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------


def _plot_case(path: Path, runs: list[tuple[BatchRun, int, str, str]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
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
    axes[3].set_ylabel("T / (m omega^2 L_nom), clipped")
    axes[3].axhline(0.0, color="k", lw=0.5)
    axes[3].set_ylim(-0.5, 5.0)  # the brake's short tension peaks (up to ~100) are clipped
    axes[3].set_xlabel("time (orbits)")
    for ax in axes:
        ax.grid(alpha=0.3)
    if len(runs) > 1:
        axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _plot_sweep(path: Path, run: BatchRun, title: str) -> None:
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
    axes[0].axhline(bound, color="r", lw=0.6)
    axes[1].axhline(run.params.capture_pitch_amplitude, color="r", lw=0.6)
    axes[0].set_ylabel("roll amplitude (rad)")
    axes[1].set_ylabel("pitch amplitude (rad)")
    axes[2].set_ylabel("length (m)")
    axes[2].set_xlabel("time (orbits)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ---------------------------------------------------------------------------
# The whole reproduction
# ---------------------------------------------------------------------------


def _agree(ok: bool, yes: str, no: str) -> str:
    return yes if ok else no


def _fmt(value: float, digits: int = 2) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def reproduce(
    out: Path,
    n_phases: int = 16,
    horizon_orbits: float | None = None,
    fine: bool = True,
    params: TetherParams | None = None,
    law: YoYoParams | None = None,
) -> dict[str, Any]:
    """Run every case, write ``fig4.png``, ``fig5.png``, ``phase_sweep.png``, ``results.md``
    and ``results.json`` into ``out``; return the JSON content."""
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = params if params is not None else TetherParams()
    if horizon_orbits is not None:
        base = replace(base, horizon_orbits=horizon_orbits)
    law = law if law is not None else YoYoParams()
    omega = base.orbit_rate
    orbit = base.orbit_period
    phi_m = base.capture_roll_amplitude

    # --- the main batch at the default control interval: Fig. 4, Fig. 5 sweep, 10 % sweep -------
    fig4 = sweep_states(FIG4_CASE, 1, base)
    fig5 = sweep_states(FIG5_CASE, n_phases, base)
    ten = sweep_states(TEN_PERCENT_CASE, n_phases, base)
    length_only = linear_mode_state(0.0, 0.0, 0.0, 0.0, 1100.0, omega).reshape(1, 6)
    main = run_batch(np.vstack([fig4, fig5, ten, length_only]), base, law)
    i4 = 0
    i5 = slice(1, 1 + n_phases)
    i10 = slice(1 + n_phases, 1 + 2 * n_phases)
    i_len = 1 + 2 * n_phases

    def sub(run: BatchRun, sl: slice) -> BatchRun:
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

    sweep5 = sub(main, i5)
    sweep10 = sub(main, i10)

    # --- the same at a 1-s control interval, and at 10 s with the note's thresholds only ---------
    fine_params = replace(base, control_interval=1.0)
    fine_run = None
    if fine:
        fine_run = run_batch(np.vstack([fig4, fig5]), fine_params, law, record_every=10)
    literal = run_batch(np.vstack([fig4, fig5]), base, replace(law, robust_events=False))

    # --- single manoeuvres ----------------------------------------------------------------------
    deploy = {
        f"{h:g}s": stroke_time(replace(base, control_interval=h), 1000.0, 1100.0) for h in (base.control_interval, 1.0)
    }
    retract = {
        f"{h:g}s": stroke_time(replace(base, control_interval=h), 1100.0, 1000.0) for h in (base.control_interval, 1.0)
    }
    roll_stroke = stroke_time(base, law.lower_length, law.upper_length)["time_s"]
    cosh_time = math.acosh(1.1) / (law.deploy_rate_factor * omega)
    eq9_time = eq9_deploy_time(base, 1000.0, 100.0, law.deploy_rate_factor)
    pitch_note = pitch_stroke_residuals(base, 0.05, 8, law)
    pitch_alt = pitch_stroke_residuals(base, 0.05, 8, replace(law, pitch_start_coeff_deploy=0.444))

    # --- measurements -----------------------------------------------------------------------------
    zeta = roll_damping_ratio(main, i4)
    zeta_instant = (2.0 / math.pi) * math.log(law.upper_length / law.lower_length)
    roll_t4 = _orbits(main.roll_time[i4], base)
    roll_t5 = _stats(sweep5.roll_time / orbit)
    pl5 = _stats((sweep5.capture_time - sweep5.roll_time) / orbit)
    pl10 = _stats((sweep10.capture_time - sweep10.roll_time) / orbit)
    cap5 = _stats(sweep5.capture_time / orbit)
    cap10 = _stats(sweep10.capture_time / orbit)
    all_runs = [main, literal] + ([fine_run] if fine_run is not None else [])
    min_tension = min(float(np.nanmin(r.min_tension)) for r in all_runs)
    omega2l = omega**2 * base.nominal_length
    tension_viol = {
        "default_interval": sum(r == "tension" for r in main.reason),
        "fine_interval": sum(r == "tension" for r in fine_run.reason) if fine_run is not None else None,
        "note_thresholds_only": sum(r == "tension" for r in literal.reason),
    }
    min_tension_law = min(
        float(np.nanmin(main.min_tension)), float(np.nanmin(fine_run.min_tension)) if fine_run else math.inf
    )
    sym_mirror = symmetry(sweep5, 4, mirror=True)
    sym_same = symmetry(sweep5, 8, mirror=False)
    len_time = _orbits(main.capture_time[i_len], base)
    over7 = int(np.sum(~(sweep10.capture_time <= 7.0 * orbit)))
    restarts5 = roll_restarts(sweep5)
    restarts10 = roll_restarts(sweep10)
    final_roll = _stats(np.concatenate([sweep5.final["roll_amplitude"], sweep10.final["roll_amplitude"]]))

    h0 = base.control_interval
    deploy_h0 = deploy[f"{h0:g}s"]["time_s"]
    deploy_1 = deploy["1s"]["time_s"]

    rows: list[dict[str, Any]] = [
        {
            "id": "roll_time",
            "quantity": "time for roll 0.2 -> 0.01 rad",
            "note": "about 7 orbits",
            "measured": f"{_fmt(roll_t4)} orbits (Fig. 4 case); {_fmt(roll_t5['min'])}-{_fmt(roll_t5['max'])} "
            f"over the {n_phases}-run Fig. 5 sweep",
            "value": roll_t4,
            "reason": _agree(abs(roll_t4 - NOTE_ROLL_TIME_ORBITS) <= 1.0, "agrees within an orbit", "differs"),
        },
        {
            "id": "zeta",
            "quantity": "effective roll damping ratio",
            "note": "0.0495 (instantaneous yo-yo (2/pi) ln(1050/950) = 0.0637)",
            "measured": f"{_fmt(zeta['fit'], 4)} (log-linear fit of the Eq. 12a amplitude, omega_n = 2 omega); "
            f"{_fmt(zeta['from_time'], 4)} from ln(0.2/0.01) / (2 omega T_0.01)",
            "value": zeta["fit"],
            "reason": f"below the instantaneous {zeta_instant:.4f} because each roll stroke takes "
            f"{roll_stroke:.0f} s (950 <-> 1,050 m), {math.degrees(2 * omega * roll_stroke):.0f} deg of roll "
            "phase, not an "
            f"impulse; the note's 0.0495 is inconsistent with its own 7 orbits (0.0495 would take "
            f"{math.log(20.0) / (2.0 * NOTE_ZETA * 2.0 * math.pi):.1f}), while the measured fit and time "
            f"{_agree(abs(zeta['fit'] - zeta['from_time']) <= 0.1 * zeta['fit'], 'agree', 'disagree')} with each other",
        },
        {
            "id": "pitch_length_duration",
            "quantity": "duration of pitch + length control (roll damped -> captured)",
            "note": "less than one orbit",
            "measured": f"Fig. 5 sweep median {_fmt(pl5['median'])}, max {_fmt(pl5['max'])} orbits; "
            f"10 % sweep median {_fmt(pl10['median'])}, max {_fmt(pl10['max'])} orbits",
            "value": pl5["max"],
            "reason": _agree(pl5["max"] < 1.0 and pl10["max"] < 1.0, "agrees", "exceeds one orbit in some runs")
            + f"; the roll yo-yo restarted after a pitch or length stroke in {restarts5}/{n_phases} and "
            f"{restarts10}/{n_phases} runs: the yo-yo stops just inside the barrier (final roll "
            f"{_fmt(final_roll['min'], 4)}-{_fmt(final_roll['max'], 4)} rad) and a pitch retraction the rate "
            "inhibit allows can lift it back over; a deployment started at the Eq. 13 angle leaves a residual "
            "pitch that needs another stroke half a pitch cycle later (see the pitch stroke row)",
        },
        {
            "id": "deploy_100m",
            "quantity": "time for a 100 m deployment (1,000 -> 1,100 m, rest to rest)",
            "note": "about 250 s",
            "measured": f"{_fmt(deploy_h0, 0)} s at {h0:g} s control, {_fmt(deploy_1, 0)} s at 1 s "
            f"(exact cosh profile {cosh_time:.0f} s + brake); retraction "
            f"{_fmt(retract[f'{h0:g}s']['time_s'], 0)} s",
            "value": deploy_h0,
            "reason": f"the law uses the exact profile L = L0 cosh(1.5 omega t) ({cosh_time:.0f} s for 100 m), "
            f"not the series of Eq. 9 ({eq9_time:.0f} s integrated, and Eq. 9 asks for more than "
            "3 omega^2 L late in the stroke); the rest is the brake and the whole-interval timing",
        },
        {
            "id": "min_tension",
            "quantity": "minimum tension over all runs",
            "note": "never negative",
            "measured": f"{min_tension_law:.3g} N/kg = {min_tension_law / omega2l:.3f} m omega^2 L_nom over the law's "
            f"runs; tension violations: {tension_viol['default_interval']} at {h0:g} s, "
            f"{tension_viol['fine_interval']} at 1 s",
            "value": min_tension_law,
            "reason": _agree(min_tension_law > 0, "agrees", "a tension violation occurred")
            + f" (margin {min_tension_law / omega2l:.3f} m omega^2 L_nom): the lowest tension comes when a "
            "retraction is slowed at (1.5 omega)^2 L while the pumped pitch librates at about 0.2 rad "
            "against the orbit direction",
        },
        {
            "id": "ten_percent",
            "quantity": "roll 0.1 rad, pitch 0.1 rad, length +10 % (1,100 m): time to capture",
            "note": "damped within 6 to 7 orbits",
            "measured": f"median {_fmt(cap10['median'])}, range {_fmt(cap10['min'])}-{_fmt(cap10['max'])} orbits "
            f"over {n_phases} roll phases ({cap10['missing']} not captured); the Fig. 5 case (roll 0.2 rad): "
            f"median {_fmt(cap5['median'])}, max {_fmt(cap5['max'])}",
            "value": cap10["median"],
            "reason": _agree(cap10["max"] <= 7.0 and cap10["missing"] == 0, "agrees", "mostly agrees")
            + f": {over7} of {n_phases} runs take longer than 7 orbits (the end game, see the pitch + length "
            "row); the time is set by the initial roll (the Fig. 5 case, 0.2 rad, takes longer)",
        },
        {
            "id": "symmetry",
            "quantity": "runs 180 deg of roll phase apart (k, k + 4 in the 1/16-orbit sweep)",
            "note": "identical",
            "measured": f"largest difference in theta {sym_mirror['theta_rad']:.1e} rad, in L "
            f"{sym_mirror['length_m']:.1e} m, largest phi_k + phi_k+4 {sym_mirror['phi_rad']:.1e} rad over "
            f"{sym_mirror['pairs']} pairs; runs 180 deg of orbit apart (k, k + 8, same initial state): largest "
            f"difference in L {sym_same['length_m']:.1e} m",
            "value": max(sym_mirror["theta_rad"], sym_mirror["phi_rad"]),
            "reason": _agree(
                max(sym_mirror["theta_rad"], sym_mirror["phi_rad"]) < 1e-6 and sym_mirror["length_m"] < 1e-3,
                "agrees: mirror images in roll, identical in pitch and length",
                "disagrees: an event fell on the other side of a sample in one of a pair",
            ),
        },
        {
            "id": "pitch_stroke",
            "quantity": "one pitch stroke from a 0.05-rad pitch-only libration: residual amplitude",
            "note": "reduced to well within the desired minimum (0.01 rad)",
            "measured": f"over 8 pitch phases, median / max: retraction "
            f"{_fmt(pitch_note['retract']['median_residual_amplitude'], 4)} / "
            f"{_fmt(pitch_note['retract']['max_residual_amplitude'], 4)} rad, deployment "
            f"{_fmt(pitch_note['deploy']['median_residual_amplitude'], 4)} / "
            f"{_fmt(pitch_note['deploy']['max_residual_amplitude'], 4)} rad with Eq. 13 (0.222), deployment "
            f"{_fmt(pitch_alt['deploy']['median_residual_amplitude'], 4)} / "
            f"{_fmt(pitch_alt['deploy']['max_residual_amplitude'], 4)} rad with 0.444; pitch energy removed "
            f">= {100 * (1 - pitch_note['max_energy_ratio']):.1f} % in every run",
            "value": pitch_note["max_energy_ratio"],
            "reason": "Eq. 13's 0.222 (theta_dot/omega)^1.5 is what a first-order analysis gives for a retraction "
            "that starts fast; a deployment from rest needs twice that (0.444); the maxima are the runs that "
            "start at the pitch zero crossing, already past theta_start",
        },
        {
            "id": "length_1100",
            "quantity": "length 1,100 -> 1,000 m (no libration): time to capture",
            "note": "length control in less than one orbit (with pitch)",
            "measured": f"{_fmt(len_time, 3)} orbits",
            "value": len_time,
            "reason": _agree(len_time < 1.0, "agrees", "slower than one orbit")
            + f": two steps half a pitch period ({math.pi / math.sqrt(3.0) / (2.0 * math.pi):.2f} orbit) apart",
        },
    ]
    intervals: dict[str, Any] = {
        "default": {
            "control_interval_s": h0,
            "fig4_roll_time_orbits": roll_t4,
            "fig5_roll_time_orbits": roll_t5,
            "fig5_capture_orbits": cap5,
            "min_tension": float(np.nanmin(main.min_tension[: 1 + n_phases])),
            "tension_violations": tension_viol["default_interval"],
            "roll_event_sources": main.event_sources,
        },
        "note_thresholds_only_default_interval": {
            "fig4_roll_time_orbits": _orbits(literal.roll_time[0], base),
            "fig5_capture_orbits": _stats(literal.capture_time[1:] / orbit),
            "terminations": {r or "none": literal.reason.count(r) for r in sorted(set(literal.reason))},
            "roll_event_sources": literal.event_sources,
            "min_tension": float(np.nanmin(literal.min_tension)),
        },
    }
    if fine_run is not None:
        intervals["1s"] = {
            "control_interval_s": 1.0,
            "fig4_roll_time_orbits": _orbits(fine_run.roll_time[0], fine_params),
            "fig5_roll_time_orbits": _stats(fine_run.roll_time[1:] / orbit),
            "fig5_capture_orbits": _stats(fine_run.capture_time[1:] / orbit),
            "min_tension": float(np.nanmin(fine_run.min_tension)),
            "tension_violations": tension_viol["fine_interval"],
            "fig5_final_length_error_m": _stats(np.abs(fine_run.final["length_error"][1:])),
            "roll_event_sources": fine_run.event_sources,
        }
    intervals["default"]["fig5_final_length_error_m"] = _stats(np.abs(sweep5.final["length_error"]))

    # --- figures ------------------------------------------------------------------------------------
    fig4_runs = [(main, i4, f"{h0:g} s control", "-")]
    fig5_runs = [(main, 1, f"{h0:g} s control", "-")]
    if fine_run is not None:
        fig4_runs.append((fine_run, 0, "1 s control", "--"))
        fig5_runs.append((fine_run, 1, "1 s control", "--"))
    _plot_case(out / "fig4.png", fig4_runs, "Fig. 4 case: capture for initial pitch = 0 (roll 0.2 rad, 1,000 m)")
    _plot_case(
        out / "fig5.png", fig5_runs, "Fig. 5 case: typical capture (roll 0.2 rad, pitch 0.1 rad, 1,100 m, 600 nmi)"
    )
    _plot_sweep(
        out / "phase_sweep.png",
        sweep5,
        f"Fig. 5 case, initial roll phase advanced 1/16 orbit per run ({n_phases} runs); dotted: capture",
    )

    result: dict[str, Any] = {
        "table": rows,
        "intervals": intervals,
        "cases": {
            "fig4": dict(zip(("roll_rad", "pitch_rad", "length_m"), FIG4_CASE, strict=True)),
            "fig5": dict(zip(("roll_rad", "pitch_rad", "length_m"), FIG5_CASE, strict=True)),
            "ten_percent": dict(zip(("roll_rad", "pitch_rad", "length_m"), TEN_PERCENT_CASE, strict=True)),
            "phase_sweep": {"runs": n_phases, "roll_phase_step_rad": 2 * omega * orbit / 16},
        },
        "details": {
            "zeta": {**zeta, "instantaneous": zeta_instant, "note": NOTE_ZETA},
            "deploy_100m": deploy,
            "retract_100m": retract,
            "cosh_100m_s": cosh_time,
            "roll_stroke_950_1050_s": roll_stroke,
            "eq9_100m_s": eq9_time,
            "pitch_stroke_eq13": pitch_note,
            "pitch_stroke_deploy_0444": pitch_alt,
            "min_tension_all_runs": min_tension,
            "min_tension_over_omega2L": min_tension / omega2l,
            "tension_violations": tension_viol,
            "symmetry_mirror_k_k4": sym_mirror,
            "symmetry_same_k_k8": sym_same,
            "fig5_sweep": {
                "roll_time_orbits": (sweep5.roll_time / orbit).tolist(),
                "capture_time_orbits": (sweep5.capture_time / orbit).tolist(),
                "min_tension": sweep5.min_tension.tolist(),
                "reason": sweep5.reason,
            },
            "ten_percent_sweep": {
                "capture_time_orbits": (sweep10.capture_time / orbit).tolist(),
                "reason": sweep10.reason,
            },
        },
        "config": {
            "law": YoYoPolicy(base, params=law).describe(),
            "horizon_orbits": base.horizon_orbits,
            "orbit_period_s": orbit,
            "capture_bounds": [phi_m, base.capture_pitch_amplitude, base.capture_length_error],
        },
    }
    result["wall_s"] = time.perf_counter() - t_start
    (out / "results.json").write_text(json.dumps(result, indent=2, default=_json_default) + "\n")
    (out / "results.md").write_text(_markdown(result))
    return result


def _json_default(obj: Any) -> Any:
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _sources(counts: dict[str, dict[str, int]]) -> str:
    parts = []
    for key, label in (("all", "while roll > phi_m"), ("large", f"while roll > {LARGE_ROLL:g} rad")):
        total = sum(counts[key].values())
        if total:
            shares = ", ".join(f"{100 * v / total:.0f} % {k}" for k, v in counts[key].items())
            parts.append(f"{total} {label} ({shares})")
    return "; ".join(parts) if parts else "none"


def _markdown(result: dict[str, Any]) -> str:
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
        f"- {d['control_interval_s']:g} s: Fig. 4 roll 0.2 -> 0.01 rad in {_fmt(d['fig4_roll_time_orbits'])} orbits; "
        f"Fig. 5 sweep captured in {_fmt(d['fig5_capture_orbits']['min'])}-{_fmt(d['fig5_capture_orbits']['max'])} "
        f"orbits, final |length error| <= {_fmt(d['fig5_final_length_error_m']['max'], 3)} m, "
        f"min tension {d['min_tension']:.3g} N/kg, {d['tension_violations']} tension violations. Roll events "
        f"detected: {_sources(d['roll_event_sources'])}."
    )
    if "1s" in iv:
        f = iv["1s"]
        lines.append(
            f"- 1 s: Fig. 4 roll in {_fmt(f['fig4_roll_time_orbits'])} orbits; Fig. 5 sweep captured in "
            f"{_fmt(f['fig5_capture_orbits']['min'])}-{_fmt(f['fig5_capture_orbits']['max'])} orbits, final |length "
            f"error| <= {_fmt(f['fig5_final_length_error_m']['max'], 3)} m, min tension {f['min_tension']:.3g} N/kg, "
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
