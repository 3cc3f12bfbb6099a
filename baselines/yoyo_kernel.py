"""The yo-yo law as one numba kernel over a batch (see :mod:`baselines.yoyo` for the law itself).

The law's memory per env is two rows, ``fmem`` (FLOAT_MEMORY floats) and ``imem``
(INT_MEMORY integers); zeroed rows are a fresh law.  :func:`yoyo_batch` is public so
that other kernels (the hybrid's simulated finish) can run the law inside their own
compiled loops.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from baselines.law_params import LawParams
from baselines.limited_strokes import (
    StrokeState,
    accel_action,
    accel_ceiling,
    action_accel,
    limited_stop,
    limited_stroke_step,
    next_ring,
    reel_interval,
    ring_decay,
)
from baselines.strokes import PHASE_ACCEL, PHASE_RAMP, REST_RATE, deploy_step, retract_step
from tether_env.jit import njit
from tether_env.physics.rigid import tension_from_trig

#: Stroke kinds (what a length manoeuvre is for), as reported by :attr:`YoYoPolicy.stroke_kind`.
STROKE_NONE, STROKE_ROLL, STROKE_PITCH, STROKE_LENGTH = 0, 1, 2, 3
STROKE_NAMES = {STROKE_NONE: "", STROKE_ROLL: "roll", STROKE_PITCH: "pitch", STROKE_LENGTH: "length"}

# Which roll event is expected next.
EXPECT_ANY, EXPECT_VERTICAL, EXPECT_EXTREME = 0, 1, 2

# Float memory columns: the last roll angle and rate, the stroke target; the stretch limits' memory:
# the last reel rate, the reel acceleration now, the ringing bound, the law's last command (m/s^2).
F_PREV_PHI, F_PREV_PHID, F_TARGET, F_PREV_RATE, F_ACCEL, F_RING, F_COMMAND = range(7)
FLOAT_MEMORY = 7
"""Float memory columns per env (previous roll angle and rate, stroke target, the stretch limits' memory)."""
# Integer memory columns: event bookkeeping, stroke, phases, stages; whether the stretch limits' memory
# holds a reel rate (apart from I_HAS_PREV, the roll events', so that a law taking over keeps it).
I_HAS_PREV, I_STROKE, I_DIR, I_PHASE, I_EXPECT, I_LSTAGE, I_PHOLD, I_EVENT, I_EVSRC, I_HAS_RATE = range(10)
INT_MEMORY = 10
"""Integer memory columns per env (event bookkeeping, stroke, phases, stages, the reel memory's flag)."""
#: The stretch limits' memory (the reel), which a law taking over a moving reel keeps.
REEL_FLOAT_COLUMNS = (F_PREV_RATE, F_ACCEL, F_RING, F_COMMAND)
REEL_INT_COLUMNS = (I_HAS_RATE,)

#: Roll event codes reported by :attr:`YoYoPolicy.last_roll_event` (0 none, 1 vertical, 2 extreme).
EVENT_NONE, EVENT_VERTICAL, EVENT_EXTREME = 0, 1, 2
#: How a roll event was detected (:attr:`YoYoPolicy.last_event_source`): the note's threshold, the
#: prediction to the nearest sample, or late after a sign change.
SOURCE_NONE, SOURCE_THRESHOLD, SOURCE_PREDICTED, SOURCE_LATE = 0, 1, 2, 3


@njit
def roll_rate_inhibits(phi_dot: float, length: float, target: float, max_roll_rate: float) -> bool:
    """True if retracting from ``length`` to ``target`` would raise |phi_dot| (L^2 phi_dot
    conserved) above ``max_roll_rate``."""
    if target >= length:
        return False
    ratio = length / target
    return abs(phi_dot) * ratio * ratio > max_roll_rate


@njit
def _stroke_step(
    i: int, length: float, length_dot: float, bracket: float, fmem: npt.NDArray[np.float64],
    imem: npt.NDArray[np.int64], p: LawParams,
) -> tuple[float, int, bool]:  # fmt: skip
    """One interval of row i's stroke (target, direction and phase in its memory): (action, phase, done)."""
    target = fmem[i, F_TARGET]
    sp = p.stroke
    if p.reel.enabled:
        s = 1.0 if imem[i, I_DIR] > 0 else -1.0
        st = StrokeState(s * (target - length), s * length_dot, length, fmem[i, F_ACCEL], fmem[i, F_RING])
        u, phase, done = limited_stroke_step(st, s, imem[i, I_PHASE], bracket, sp, p.reel)
        return accel_action(u, length, length_dot, sp), phase, done
    if imem[i, I_DIR] > 0:
        return deploy_step(length, length_dot, target, imem[i, I_PHASE], sp)
    return retract_step(length, length_dot, target, imem[i, I_PHASE], sp)


@njit
def _observe_reel(
    i: int, length: float, length_dot: float, fmem: npt.NDArray[np.float64], imem: npt.NDArray[np.int64], p: LawParams
) -> None:
    """The stretch limits' memory: the reel acceleration of the last interval, from the rates, and the ring."""
    if imem[i, I_HAS_RATE] != 0:
        h = p.stroke.interval
        if math.isfinite(p.reel.reel_jerk):
            # Under the reel's slew limit: where the ramp toward the law's last command got to.
            now, _, _ = reel_interval(fmem[i, F_ACCEL], fmem[i, F_COMMAND], h, p.reel.reel_jerk)
        else:
            # The interval's mean, from the rates: whoever set it (the hybrid caps the law's commands).
            now = (length_dot - fmem[i, F_PREV_RATE]) / h
        decay = ring_decay(length, h, p.reel)
        fmem[i, F_RING] = next_ring(fmem[i, F_RING], fmem[i, F_ACCEL], now, decay, length, p.reel)
        fmem[i, F_ACCEL] = now
    fmem[i, F_PREV_RATE] = length_dot
    imem[i, I_HAS_RATE] = 1


@njit
def _governed_action(
    action: float, length: float, length_dot: float, bracket: float, fmem: npt.NDArray[np.float64], i: int,
    p: LawParams,
) -> float:  # fmt: skip
    """``action``, lowered where its reel acceleration would rise past the governor's ceiling."""
    sp = p.stroke
    ceiling = accel_ceiling(fmem[i, F_ACCEL], fmem[i, F_RING], bracket, length, p.reel)
    if action_accel(action, length, length_dot, sp) > ceiling:
        return accel_action(ceiling, length, length_dot, sp)
    return action


@njit
def yoyo_batch(
    state: npt.NDArray[np.float64],
    fmem: npt.NDArray[np.float64],
    imem: npt.NDArray[np.int64],
    out: npt.NDArray[np.float32],
    p: LawParams,
) -> None:
    """One decision of the law for every row of ``state`` (N, 6; SI, as the law sees it), writing the
    normalized actions into ``out`` and updating the per-env memory ``fmem`` (N, FLOAT_MEMORY) and
    ``imem`` (N, INT_MEMORY)."""
    omega = p.orbit_rate
    sp = p.stroke
    h, gain, brake, a_dep = sp.interval, sp.deploy_gain, sp.brake, sp.deploy_action
    nominal_length, safe_min, safe_max = p.nominal_length, p.safe_min, p.safe_max
    lower_length, upper_length = p.lower_length, p.upper_length
    phi_thr, phid_thr, residual_angle = p.roll_angle_threshold, p.roll_rate_threshold, p.residual_angle
    coeff_retract, coeff_deploy, exact_momentum = p.pitch_start_coeff, p.pitch_start_coeff_deploy, p.exact_momentum
    pitch_tol, length_tol, min_stroke, robust = p.pitch_tolerance, p.length_tolerance, p.min_stroke, p.robust_events
    w2 = omega * omega
    e_barrier = 4.0 * w2 * residual_angle * residual_angle
    max_roll_rate = 2.0 * omega * residual_angle
    sqrt3w = math.sqrt(3.0) * omega
    for i in range(state.shape[0]):
        theta = state[i, 0]
        theta_dot = state[i, 1]
        phi = state[i, 2]
        phi_dot = state[i, 3]
        length = state[i, 4]
        length_dot = state[i, 5]
        bracket = 0.0
        if p.reel.enabled:
            # Eq. (3)'s bracket F: the static tension is F l.
            bracket = tension_from_trig(math.cos(theta), math.cos(phi), theta_dot, phi_dot, 1.0, 0.0, omega)
            _observe_reel(i, length, length_dot, fmem, imem, p)

        # --- roll events (always tracked, so they keep alternating) -------------------------
        # Source of each detection: 1 the note's threshold, 2 predicted within half an interval,
        # 3 late (sign change since the previous sample).
        src_v = 1 if abs(phi) < phi_thr else 0
        src_e = 1 if abs(phi_dot) < phid_thr else 0
        if robust:
            if src_v == 0 and phi * phi_dot < 0.0 and abs(phi) <= 0.5 * h * abs(phi_dot):
                src_v = 2
            phi_ddot = -4.0 * w2 * phi - 2.0 * length_dot * phi_dot / length
            if src_e == 0 and phi_dot * phi_ddot < 0.0 and abs(phi_dot) <= 0.5 * h * abs(phi_ddot):
                src_e = 2
            if imem[i, I_HAS_PREV] != 0:
                if src_v == 0 and phi * fmem[i, F_PREV_PHI] < 0.0:
                    src_v = 3
                if src_e == 0 and phi_dot * fmem[i, F_PREV_PHID] < 0.0:
                    src_e = 3
        vertical = src_v != 0
        extreme = src_e != 0
        expect = imem[i, I_EXPECT]
        fire_vertical = vertical and expect != EXPECT_EXTREME
        fire_extreme = extreme and expect != EXPECT_VERTICAL
        if fire_vertical and fire_extreme:  # only before the first event: take the nearer one
            if phi_dot * phi_dot >= 4.0 * w2 * phi * phi:
                fire_extreme = False
            else:
                fire_vertical = False
        event = 0
        source = 0
        if fire_vertical:
            imem[i, I_EXPECT] = EXPECT_EXTREME
            event = 1
            source = src_v
        elif fire_extreme:
            imem[i, I_EXPECT] = EXPECT_VERTICAL
            event = 2
            source = src_e
        imem[i, I_EVENT] = event
        imem[i, I_EVSRC] = source
        fmem[i, F_PREV_PHI] = phi
        fmem[i, F_PREV_PHID] = phi_dot
        imem[i, I_HAS_PREV] = 1

        # --- a stroke in progress runs to its end -------------------------------------------
        action = 0.0
        kind = imem[i, I_STROKE]
        if kind != STROKE_NONE:
            action, phase, done = _stroke_step(i, length, length_dot, bracket, fmem, imem, p)
            imem[i, I_PHASE] = phase
            if not done:
                if p.reel.enabled:
                    action = _governed_action(action, length, length_dot, bracket, fmem, i, p)
                    fmem[i, F_COMMAND] = action_accel(action, length, length_dot, sp)
                out[i] = action
                continue
            imem[i, I_STROKE] = STROKE_NONE
            if kind == STROKE_PITCH:
                imem[i, I_LSTAGE] = 0  # the pitch stroke was the second length step, if any
            action = 0.0

        # --- choose a new manoeuvre -----------------------------------------------------------
        new_target = length
        new_kind = STROKE_NONE
        e_roll = phi_dot * phi_dot + 4.0 * w2 * phi * phi
        if e_roll > e_barrier:
            # Roll pump-down; pitch and length control bypassed.
            imem[i, I_LSTAGE] = 0
            imem[i, I_PHOLD] = 0
            if event == 1 and length < upper_length - min_stroke:
                new_target = upper_length
                new_kind = STROKE_ROLL
            elif event == 2 and length > lower_length + min_stroke:
                new_target = lower_length
                new_kind = STROKE_ROLL
        else:
            pitch_amp = math.sqrt(theta_dot * theta_dot + 3.0 * w2 * theta * theta) / sqrt3w
            lstage = imem[i, I_LSTAGE]
            # Pitch control.  Bypassed while theta * theta_dot > 0 (moving away from zero, as right
            # after a length step), which also ends a half-cycle hold.
            if imem[i, I_PHOLD] != 0 and theta * theta_dot > 0.0:
                imem[i, I_PHOLD] = 0
            if (lstage != 0 or pitch_amp > pitch_tol) and imem[i, I_PHOLD] == 0 and theta * theta_dot < 0.0:
                # Pitch rate at the zero crossing (linear pitch energy), sign of theta_dot.
                rate0 = math.copysign(sqrt3w * pitch_amp, theta_dot)
                coeff = coeff_deploy if rate0 > 0.0 else coeff_retract
                theta_start = coeff * (abs(rate0) / omega) ** 1.5
                reach = abs(theta) - 0.5 * h * abs(theta_dot) if robust else abs(theta)
                if reach <= theta_start:
                    if exact_momentum:
                        target = length * math.sqrt(max(omega + rate0, 0.0) / omega)
                    else:
                        target = length * (1.0 + 0.5 * rate0 / omega)
                    target = min(max(target, safe_min), safe_max)
                    if abs(target - length) < min_stroke:
                        imem[i, I_LSTAGE] = 0
                    elif roll_rate_inhibits(phi_dot, length, target, max_roll_rate):
                        imem[i, I_PHOLD] = 1  # delay half a pitch cycle: it becomes a deployment
                    else:
                        new_target = target
                        new_kind = STROKE_PITCH
            # Final length control, first of the two steps (the pitch control does the second).
            if (
                new_kind == STROKE_NONE
                and imem[i, I_LSTAGE] == 0
                and pitch_amp <= pitch_tol
                and abs(length - nominal_length) > length_tol
            ):
                if exact_momentum:
                    target = math.sqrt(0.5 * (length * length + nominal_length * nominal_length))
                else:
                    target = 0.5 * (length + nominal_length)
                target = min(max(target, safe_min), safe_max)
                if abs(target - length) >= min_stroke and not roll_rate_inhibits(
                    phi_dot, length, target, max_roll_rate
                ):
                    new_target = target
                    new_kind = STROKE_LENGTH
                    imem[i, I_LSTAGE] = 1

        if new_kind == STROKE_NONE and abs(length_dot) > REST_RATE:
            # Between manoeuvres, null any residual length rate (brake, or the tension-safe pull).
            if p.reel.enabled:
                stop = limited_stop(length, length_dot, fmem[i, F_ACCEL], fmem[i, F_RING], bracket, sp, p.reel)
                action = accel_action(stop, length, length_dot, sp)
            elif length_dot > 0.0:
                action = -min(1.0, length_dot / (h * brake))
            else:
                action = min(a_dep, -length_dot / (h * gain * length))
        if new_kind != STROKE_NONE:
            imem[i, I_STROKE] = new_kind
            fmem[i, F_TARGET] = new_target
            if new_target > length:
                imem[i, I_DIR] = 1
                imem[i, I_PHASE] = PHASE_ACCEL
            else:
                imem[i, I_DIR] = -1
                imem[i, I_PHASE] = PHASE_RAMP
            action, phase, done = _stroke_step(i, length, length_dot, bracket, fmem, imem, p)
            imem[i, I_PHASE] = phase
            if done:
                imem[i, I_STROKE] = STROKE_NONE
        if p.reel.enabled:
            action = _governed_action(action, length, length_dot, bracket, fmem, i, p)
            fmem[i, F_COMMAND] = action_accel(action, length, length_dot, sp)
        out[i] = action


@njit
def record_commands(
    state: npt.NDArray[np.float64], actions: npt.NDArray[np.float64], fmem: npt.NDArray[np.float64], p: LawParams
) -> None:
    """Remember ``actions`` (normalized, per row of ``state``, N x 6 SI) as the commands applied after the
    law's last decision, in place of its own: its stretch limits then follow the reel actually driven
    (a capped command, another controller's).  Nothing to remember without the limits."""
    if not p.reel.enabled:
        return
    for i in range(state.shape[0]):
        fmem[i, F_COMMAND] = action_accel(actions[i], state[i, 4], state[i, 5], p.stroke)


def new_memory(n: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Fresh law memory (fmem, imem) for ``n`` envs."""
    return np.zeros((n, FLOAT_MEMORY)), np.zeros((n, INT_MEMORY), dtype=np.int64)


def reel_memory(
    fmem: npt.NDArray[np.float64], imem: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Copies of the memory rows with everything but the stretch limits' (the reel's) memory forgotten: a
    law that takes over from that point, with no stroke, event or stage of its own yet."""
    f, m = np.zeros_like(fmem), np.zeros_like(imem)
    cols, icols = list(REEL_FLOAT_COLUMNS), list(REEL_INT_COLUMNS)
    f[:, cols] = fmem[:, cols]
    m[:, icols] = imem[:, icols]
    return f, m
