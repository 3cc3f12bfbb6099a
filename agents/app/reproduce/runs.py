"""Runs of the yo-yo law through the vector env, and the measurements taken on them."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.yoyo import STROKE_LENGTH, STROKE_PITCH, STROKE_ROLL, LengthStrokePolicy, YoYoParams, YoYoPolicy
from tether_env import CaptureTracker, TetherLibrationVectorEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS, linear_mode_state

FloatArray = npt.NDArray[np.float64]

#: The cases of the note, as (roll amplitude rad, pitch amplitude rad, length m); pitch starts at rest.
FIG4_CASE = (0.2, 0.0, 1000.0)
FIG5_CASE = (0.2, 0.1, 1100.0)
TEN_PERCENT_CASE = (0.1, 0.1, 1100.0)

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
    tracker = CaptureTracker(info["captured"])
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
        obs, _, terminated, truncated, info = env.step(action)
        tracker.update(step, info["captured"], terminated, truncated)
        tnow = step * h
        min_tension = np.where(alive, np.minimum(min_tension, info["tension"]), min_tension)
        newly = np.flatnonzero(terminated & alive)
        for i in newly:
            reason[i] = str(info["termination_reason"][i])
        ok = alive & ~terminated
        roll_time = np.where(np.isnan(roll_time) & ok & (info["roll_amplitude"] <= bound), tnow, roll_time)
        if step % record_every == 0:
            record(step // record_every, info, action.reshape(n).astype(np.float64), kind, alive)
        alive = ok
    wall = time.perf_counter() - t0
    capture_time = tracker.capture_steps() * h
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
    at_rest = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": start, "length_dot": 0.0}
    obs, _ = env.reset(options={"initial_state": at_rest})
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


def orbits(value: float, params: TetherParams) -> float:
    """A time in seconds as orbits."""
    return value / params.orbit_period


def spread(values: FloatArray) -> dict[str, float]:
    """min, median, max of the finite values, and how many were missing (NaN)."""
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
