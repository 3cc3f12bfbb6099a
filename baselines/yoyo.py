"""The note's yo-yo libration-damping law as a scripted policy.

This is the whole "Control Logic" of the note ("Libration Damping of a
Tethered Satellite by Yo-Yo Control with Angle Measurement"), read as
described in ``NOTES.md``:

* **Roll pump-down.**  While the roll metric ``E_phi = phi_dot^2 + 4 omega^2
  phi^2`` (Eq. 12a) exceeds the barrier ``E_b = 4 omega^2 phi_m^2`` (Eq. 12b),
  the tether is deployed toward the upper limit (1,050 m) as it passes the
  local vertical and retracted toward the lower limit (950 m) at the maximum
  roll angle.  Pitch and length control are bypassed.
* **One-stroke pitch control.**  Once ``E_phi < E_b``, a pitch libration is
  removed by one length change started just before the pitch angle crosses
  zero, at ``theta_start = 0.222 (theta_dot / omega)^(3/2)`` (Eq. 13), of the
  size that conserves the pitch angular momentum (Eq. 6; Eq. 7 is its
  linearization ``2 omega dL = L theta_dot``).  A retraction that would raise
  the roll rate (``L^2 phi_dot`` conserved) past the desired maximum
  ``2 omega phi_m`` is not started; pitch control is then delayed half a pitch
  cycle, where the same libration calls for a deployment instead.
* **Final length control** in two equal steps half a pitch period apart: the
  first is commanded here, the second is done by the pitch control, which is
  bypassed while ``theta * theta_dot > 0`` (the pitch motion the first step
  creates).  Length control is locked out while pitch control acts, and a
  length retraction is inhibited while it would raise the roll rate past the
  desired maximum.
* **Tension-safe profiles.**  A deployment starts from rest at the commanded
  acceleration ``Lddot = (1.5 omega)^2 L`` (the reading of the missing Eq. 8:
  the normalized action ``(1.5 omega)^2 / (c omega^2)``, 1.0 for c = 2.25),
  i.e. the exact profile ``L = L0 cosh(1.5 omega t)``,
  ``Ldot = 1.5 omega sqrt(L^2 - L0^2)`` (not the series of Eq. 9), and is
  nulled fast at the end by the reel brake.  A retraction is its time
  reverse: the retraction rate is brought up fast (at up to the brake limit,
  it cannot jump) onto the curve ``Ldot = -1.5 omega sqrt(L^2 - L_f^2)`` and
  then slowed by the bounded acceleration ``(1.5 omega)^2 L`` so that it
  arrives at ``L_f`` at rest (the exact form of Eqs. 10-11).

Sampling.  The note's event thresholds (``|phi| < 0.001 rad``,
``|phi_dot| < 0.001 omega``) assume near-continuous sampling.  At roll
amplitude A they hold for ``+-0.001 / (2 omega A)`` s around the vertical and
``+-0.001 / (4 omega A)`` s around the extreme: +-2.6 s and +-1.3 s at 0.2 rad,
so with the environment's 10-s control interval (``phi`` moves about 0.004 rad
per step near the vertical) they are stepped over in most samples at large
amplitude, and a missed event breaks the deploy/retract alternation (measured
by ``tether-rl reproduce``: with the thresholds alone at 10 s, 12 of 17 runs
of the note's cases end slack).  With ``robust_events=True`` (default) an event is also taken
(a) at the sample nearest to it, when the linear prediction puts the zero of
``phi`` (or of ``phi_dot``, with ``phi_ddot`` from Eq. 5) less than half an
interval ahead, and (b) late, when ``phi`` (or ``phi_dot``) has changed sign
since the previous sample without an event.  Events alternate (vertical,
extreme, vertical, ...), so one crossing never fires twice.  At a 1-s
interval the note's thresholds themselves catch nearly every event.  The
pitch start is handled the same way: the stroke starts at the sample nearest
to ``|theta| = theta_start``.

Stroke timing under the zero-order hold.  The action is held for the whole
control interval ``h``, so the end of a deployment is planned: the brake phase
is ``m`` whole intervals of constant deceleration ``D = v / (m h) <= B``, and
the interval before it (the "approach") uses the one constant acceleration
that puts the state exactly on that landing, ``d = v m h / 2``.  A
deployment therefore ends at its target with ``Ldot = 0`` (to round-off) at
any control interval.  The retraction's ramp lands on the cosh curve at an
interval boundary in the same way, and its last interval uses the fraction
of ``(1.5 omega)^2 L`` that brings ``Ldot`` to zero.

Between manoeuvres any residual length rate is nulled (brake, or a fraction of
the commanded acceleration); a stroke found at rest well short of its target
(an action that was not applied) starts over.

The policy sees only the observation (converted with
:func:`tether_env.observation_to_state`) and the environment's
:class:`~tether_env.TetherParams`; it acts only through the normalized action.
Its mode is kept per episode, for one env or for every sub-env of a vector env
(arrays of shape ``(N,)``); the law itself is a numba kernel over the batch.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from tether_env import TetherParams, observation_to_state

try:  # numba is a dependency of the package; the fallback keeps the law usable without it.
    import numba

    _njit: Any = numba.njit(cache=True, fastmath=False, nogil=True)
except ImportError:  # pragma: no cover - exercised only without numba

    def _njit(func: Any) -> Any:
        return func


# ---------------------------------------------------------------------------
# Parameters of the law
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class YoYoParams:
    """Parameters of the yo-yo law, with the note's defaults.

    The environment supplies the rest (orbit rate, deployment limit
    coefficient c, brake limit, control interval, nominal length, length stops).
    """

    lower_length: float = 950.0
    """Roll yo-yo lower length limit, the target of the retraction at maximum roll angle (m)."""
    upper_length: float = 1050.0
    """Roll yo-yo upper length limit, the target of the deployment at the local vertical (m)."""
    roll_angle_threshold: float = 0.001
    """Deployment is invoked when |phi| falls below this (rad); "passing the local vertical"."""
    roll_rate_threshold: float = 0.001
    """Retraction is invoked when |phi_dot| falls below this multiple of the orbit rate (-);
    "maximum roll angle"."""
    residual_angle: float = 0.01
    """phi_m, the maximum desired residual roll angle (rad): sets the barrier E_b = 4 omega^2 phi_m^2
    (Eq. 12b) and the maximum desired roll rate 2 omega phi_m of the retraction inhibits."""
    deploy_rate_factor: float = 1.5
    """f in the commanded deployment acceleration Lddot = (f omega)^2 L (-); 1.5 is the reading of the
    missing Eq. 8 ("the coefficient 2.25").  Must not exceed sqrt(c) of the environment."""
    pitch_start_coeff: float = 0.222
    """Coefficient of Eq. 13, theta_start = coeff * (|theta_dot| / omega)^(3/2) (rad), for pitch
    retractions."""
    pitch_start_coeff_deploy: float = 0.222
    """Coefficient of Eq. 13 for pitch deployments (rad).  The note gives one coefficient (0.222);
    a first-order analysis of the cosh deployment profile gives 0.444 (see the module docs)."""
    exact_momentum: bool = True
    """True: size strokes by the exact angular momentum of Eq. 6, L_f^2 omega = L^2 (omega + theta_dot),
    and take the first length step to sqrt((L^2 + L_nom^2) / 2), the half step in L^2 after which the
    pitch stroke lands on L_nom exactly.  False: Eq. 7, dL = L theta_dot / (2 omega), and the
    arithmetic half step (L + L_nom) / 2."""
    pitch_tolerance: float = 0.002
    """Pitch equivalent amplitude below which pitch control is not called for and the final length
    control may start (rad).  Not in the note ("acceptably small"); 1/5 of phi_m."""
    length_tolerance: float = 1.0
    """Length error below which no further length control is started (m).  Not in the note; half the
    environment's default 2-m capture band."""
    min_stroke: float = 0.25
    """Strokes shorter than this are not started (m)."""
    robust_events: bool = True
    """Also take roll events at the sample nearest to them, or late after a missed sign change, and
    start the pitch stroke at the sample nearest to theta_start (see the module docs).  False: the
    note's thresholds only."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"YoYoParams.{f.name} must be a finite number, got {value!r}")
        if not 0 < self.lower_length < self.upper_length:
            raise ValueError(
                f"YoYoParams needs 0 < lower_length < upper_length, got {self.lower_length}, {self.upper_length}"
            )
        for name in (
            "roll_angle_threshold",
            "roll_rate_threshold",
            "residual_angle",
            "deploy_rate_factor",
            "pitch_tolerance",
            "length_tolerance",
            "min_stroke",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"YoYoParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("pitch_start_coeff", "pitch_start_coeff_deploy"):
            if getattr(self, name) < 0:
                raise ValueError(f"YoYoParams.{name} must be >= 0, got {getattr(self, name)}")


# ---------------------------------------------------------------------------
# Per-env memory layout and codes
# ---------------------------------------------------------------------------

#: Stroke kinds (what a length manoeuvre is for), as reported by :attr:`YoYoPolicy.stroke_kind`.
STROKE_NONE, STROKE_ROLL, STROKE_PITCH, STROKE_LENGTH = 0, 1, 2, 3
STROKE_NAMES = {STROKE_NONE: "", STROKE_ROLL: "roll", STROKE_PITCH: "pitch", STROKE_LENGTH: "length"}

# Stroke phases: deployment ACCEL -> TERMINAL; retraction RAMP -> CURVE.
_PH_ACCEL, _PH_TERMINAL = 0, 1
_PH_RAMP, _PH_CURVE = 0, 1

# Which roll event is expected next.
_EXPECT_ANY, _EXPECT_VERTICAL, _EXPECT_EXTREME = 0, 1, 2

# Float memory columns.
_F_PREV_PHI, _F_PREV_PHID, _F_TARGET = 0, 1, 2
_NF = 3
# Integer memory columns.
_I_HAS_PREV, _I_STROKE, _I_DIR, _I_PHASE, _I_EXPECT, _I_LSTAGE, _I_PHOLD, _I_EVENT, _I_EVSRC = range(9)
_NI = 9

#: Roll event codes reported by :attr:`YoYoPolicy.last_roll_event` (0 none, 1 vertical, 2 extreme).
EVENT_NONE, EVENT_VERTICAL, EVENT_EXTREME = 0, 1, 2
#: How a roll event was detected (:attr:`YoYoPolicy.last_event_source`): the note's threshold, the
#: prediction to the nearest sample, or late after a sign change.
SOURCE_NONE, SOURCE_THRESHOLD, SOURCE_PREDICTED, SOURCE_LATE = 0, 1, 2, 3

_MAX_BRAKE_STEPS = 256
_RESTROKE = 0.25  # m: a stroke found at rest this far short of its target starts over
_V_EPS = 1e-6  # m/s: a stroke in its final phase has ended below this length rate


# ---------------------------------------------------------------------------
# The kernels
# ---------------------------------------------------------------------------


@_njit
def _landing_accel(u: float, d: float, h: float, m: int) -> float:
    """Constant acceleration over one interval after which ``m`` intervals of constant
    deceleration stop exactly at distance ``d`` (speed ``u`` toward the target)."""
    return (d - u * h * (1.0 + 0.5 * m)) / (h * h * 0.5 * (1.0 + m))


@_njit
def _can_land(u: float, d: float, h: float, brake: float) -> bool:
    """False if from (u, d) no approach interval (acceleration >= -brake) followed by a
    feasible constant-deceleration brake of whole intervals can stop at the target."""
    m0 = max(1, int(u / (h * brake)) - 1)
    for m in range(m0, m0 + _MAX_BRAKE_STEPS):
        acc = _landing_accel(u, d, h, m)
        if acc < -brake:
            return False
        u2 = u + acc * h
        if u2 < 0.0:
            return False
        if u2 <= m * h * brake:
            return True
    return True


@_njit
def _deploy_step(
    length: float,
    length_dot: float,
    target: float,
    phase: int,
    h: float,
    gain: float,
    brake: float,
    a_dep: float,
    k: float,
) -> tuple[float, int, bool]:
    """One interval of a deployment toward ``target`` > length: (action, phase, finished)."""
    u = length_dot
    d = target - length
    k2 = k * k
    if phase == _PH_TERMINAL and u <= _V_EPS and d > _RESTROKE:
        phase = _PH_ACCEL  # at rest well short of the target (an action was not applied): start over
    if phase == _PH_ACCEL:
        # Would one more interval at the commanded acceleration still leave a landing?
        ch = math.cosh(k * h)
        sh = math.sinh(k * h)
        l1 = length * ch + u / k * sh
        u1 = length * k * sh + u * ch
        if d > 0.0 and _can_land(u1, target - l1, h, brake):
            return a_dep, _PH_ACCEL, False
        # Approach now: the landing with the fewest brake intervals.
        l_mid = length + 0.5 * max(u, 0.0) * h
        acc_dep = k2 * l_mid
        m0 = max(1, int(u / (h * brake)) - 1)
        for m in range(m0, m0 + _MAX_BRAKE_STEPS):
            acc = _landing_accel(u, d, h, m)
            u2 = u + acc * h
            if acc < -brake or u2 < 0.0:
                break
            if acc > acc_dep or u2 > m * h * brake:
                continue
            if acc >= 0.0:
                return acc / (gain * l_mid), _PH_TERMINAL, False
            return acc / brake, _PH_TERMINAL, False
        phase = _PH_TERMINAL  # too late for an exact landing: brake as well as possible
    # Terminal brake: m whole intervals of constant deceleration, re-planned each interval.
    if u <= _V_EPS:
        return 0.0, _PH_TERMINAL, True
    m_float = 2.0 * d / (u * h)
    m = int(m_float + 0.5)
    if m <= 1:
        acc = -u / h
    else:
        acc = _landing_accel(u, d, h, m - 1)
        if acc > 0.0:
            acc = 0.0
    if acc < -brake:
        acc = -brake
    return acc / brake, _PH_TERMINAL, False


@_njit
def _retract_step(
    length: float,
    length_dot: float,
    target: float,
    phase: int,
    h: float,
    gain: float,
    brake: float,
    a_dep: float,
    k: float,
) -> tuple[float, int, bool]:
    """One interval of a retraction toward ``target`` < length: (action, phase, finished)."""
    u = -length_dot  # speed toward the target
    k2 = k * k
    if phase == _PH_CURVE and u <= _V_EPS and length - target > _RESTROKE:
        phase = _PH_RAMP  # at rest well short of the target (an action was not applied): start over
    if phase == _PH_RAMP:
        if target < length and u * u < k2 * (length * length - target * target):
            # Below the curve u = k sqrt(L^2 - L_f^2): land on it at the end of this interval with the
            # constant acceleration x toward the target, f(x) = (u + x h)^2 - k^2 ((L - u h - x h^2/2)^2
            # - L_f^2) = 0.  x > brake: ramp at the brake limit and try again next interval; x < 0 (the
            # curve is reached by coasting): the needed slowing is a fraction of (f omega)^2 L.
            p = length - u * h
            qa = h * h * (1.0 - 0.25 * k2 * h * h)
            qb = 2.0 * u * h + k2 * p * h * h
            qc = u * u - k2 * (p * p - target * target)
            if qa * brake * brake + qb * brake + qc < 0.0:
                return -1.0, _PH_RAMP, False
            x = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
            if x >= 0.0:
                return -x / brake, _PH_CURVE, False
            l_mid = length - 0.5 * u * h
            return min(a_dep, -x / (gain * l_mid)), _PH_CURVE, False
        phase = _PH_CURVE
    # On the curve: slowed by the commanded acceleration, the last interval by the fraction of it
    # that brings the rate to zero.
    if u <= _V_EPS:
        return 0.0, _PH_CURVE, True
    l_mid = length - 0.5 * u * h
    if u <= k2 * l_mid * h:
        return min(a_dep, u / (h * gain * l_mid)), _PH_CURVE, False
    return a_dep, _PH_CURVE, False


@_njit
def _roll_rate_inhibits(phi_dot: float, length: float, target: float, max_roll_rate: float) -> bool:
    """True if retracting from ``length`` to ``target`` would raise |phi_dot| (L^2 phi_dot
    conserved) above ``max_roll_rate``."""
    if target >= length:
        return False
    ratio = length / target
    return abs(phi_dot) * ratio * ratio > max_roll_rate


@_njit
def _yoyo_batch(
    theta_a: npt.NDArray[np.float64],
    theta_dot_a: npt.NDArray[np.float64],
    phi_a: npt.NDArray[np.float64],
    phi_dot_a: npt.NDArray[np.float64],
    length_a: npt.NDArray[np.float64],
    length_dot_a: npt.NDArray[np.float64],
    fmem: npt.NDArray[np.float64],
    imem: npt.NDArray[np.int64],
    out: npt.NDArray[np.float32],
    omega: float,
    gain: float,
    brake: float,
    h: float,
    nominal_length: float,
    safe_min: float,
    safe_max: float,
    lower_length: float,
    upper_length: float,
    phi_thr: float,
    phid_thr: float,
    residual_angle: float,
    k: float,
    a_dep: float,
    coeff_retract: float,
    coeff_deploy: float,
    exact_momentum: bool,
    pitch_tol: float,
    length_tol: float,
    min_stroke: float,
    robust: bool,
) -> None:
    w2 = omega * omega
    e_barrier = 4.0 * w2 * residual_angle * residual_angle
    max_roll_rate = 2.0 * omega * residual_angle
    sqrt3w = math.sqrt(3.0) * omega
    for i in range(theta_a.shape[0]):
        theta = theta_a[i]
        theta_dot = theta_dot_a[i]
        phi = phi_a[i]
        phi_dot = phi_dot_a[i]
        length = length_a[i]
        length_dot = length_dot_a[i]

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
            if imem[i, _I_HAS_PREV] != 0:
                if src_v == 0 and phi * fmem[i, _F_PREV_PHI] < 0.0:
                    src_v = 3
                if src_e == 0 and phi_dot * fmem[i, _F_PREV_PHID] < 0.0:
                    src_e = 3
        vertical = src_v != 0
        extreme = src_e != 0
        expect = imem[i, _I_EXPECT]
        fire_vertical = vertical and expect != _EXPECT_EXTREME
        fire_extreme = extreme and expect != _EXPECT_VERTICAL
        if fire_vertical and fire_extreme:  # only before the first event: take the nearer one
            if phi_dot * phi_dot >= 4.0 * w2 * phi * phi:
                fire_extreme = False
            else:
                fire_vertical = False
        event = 0
        source = 0
        if fire_vertical:
            imem[i, _I_EXPECT] = _EXPECT_EXTREME
            event = 1
            source = src_v
        elif fire_extreme:
            imem[i, _I_EXPECT] = _EXPECT_VERTICAL
            event = 2
            source = src_e
        imem[i, _I_EVENT] = event
        imem[i, _I_EVSRC] = source
        fmem[i, _F_PREV_PHI] = phi
        fmem[i, _F_PREV_PHID] = phi_dot
        imem[i, _I_HAS_PREV] = 1

        # --- a stroke in progress runs to its end -------------------------------------------
        action = 0.0
        kind = imem[i, _I_STROKE]
        if kind != STROKE_NONE:
            target = fmem[i, _F_TARGET]
            if imem[i, _I_DIR] > 0:
                action, phase, done = _deploy_step(
                    length, length_dot, target, imem[i, _I_PHASE], h, gain, brake, a_dep, k
                )
            else:
                action, phase, done = _retract_step(
                    length, length_dot, target, imem[i, _I_PHASE], h, gain, brake, a_dep, k
                )
            imem[i, _I_PHASE] = phase
            if not done:
                out[i] = action
                continue
            imem[i, _I_STROKE] = STROKE_NONE
            if kind == STROKE_PITCH:
                imem[i, _I_LSTAGE] = 0  # the pitch stroke was the second length step, if any
            action = 0.0

        # --- choose a new manoeuvre -----------------------------------------------------------
        new_target = length
        new_kind = STROKE_NONE
        e_roll = phi_dot * phi_dot + 4.0 * w2 * phi * phi
        if e_roll > e_barrier:
            # Roll pump-down; pitch and length control bypassed.
            imem[i, _I_LSTAGE] = 0
            imem[i, _I_PHOLD] = 0
            if event == 1 and length < upper_length - min_stroke:
                new_target = upper_length
                new_kind = STROKE_ROLL
            elif event == 2 and length > lower_length + min_stroke:
                new_target = lower_length
                new_kind = STROKE_ROLL
        else:
            pitch_amp = math.sqrt(theta_dot * theta_dot + 3.0 * w2 * theta * theta) / sqrt3w
            lstage = imem[i, _I_LSTAGE]
            # Pitch control.  Bypassed while theta * theta_dot > 0 (moving away from zero, as right
            # after a length step), which also ends a half-cycle hold.
            if imem[i, _I_PHOLD] != 0 and theta * theta_dot > 0.0:
                imem[i, _I_PHOLD] = 0
            if (lstage != 0 or pitch_amp > pitch_tol) and imem[i, _I_PHOLD] == 0 and theta * theta_dot < 0.0:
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
                        imem[i, _I_LSTAGE] = 0
                    elif _roll_rate_inhibits(phi_dot, length, target, max_roll_rate):
                        imem[i, _I_PHOLD] = 1  # delay half a pitch cycle: it becomes a deployment
                    else:
                        new_target = target
                        new_kind = STROKE_PITCH
            # Final length control, first of the two steps (the pitch control does the second).
            if (
                new_kind == STROKE_NONE
                and imem[i, _I_LSTAGE] == 0
                and pitch_amp <= pitch_tol
                and abs(length - nominal_length) > length_tol
            ):
                if exact_momentum:
                    target = math.sqrt(0.5 * (length * length + nominal_length * nominal_length))
                else:
                    target = 0.5 * (length + nominal_length)
                target = min(max(target, safe_min), safe_max)
                if abs(target - length) >= min_stroke and not _roll_rate_inhibits(
                    phi_dot, length, target, max_roll_rate
                ):
                    new_target = target
                    new_kind = STROKE_LENGTH
                    imem[i, _I_LSTAGE] = 1

        if new_kind == STROKE_NONE and abs(length_dot) > _V_EPS:
            # Between manoeuvres, null any residual length rate (brake, or the tension-safe pull).
            if length_dot > 0.0:
                action = -min(1.0, length_dot / (h * brake))
            else:
                action = min(a_dep, -length_dot / (h * gain * length))
        if new_kind != STROKE_NONE:
            imem[i, _I_STROKE] = new_kind
            fmem[i, _F_TARGET] = new_target
            if new_target > length:
                imem[i, _I_DIR] = 1
                imem[i, _I_PHASE] = _PH_ACCEL
                action, phase, done = _deploy_step(length, length_dot, new_target, _PH_ACCEL, h, gain, brake, a_dep, k)
            else:
                imem[i, _I_DIR] = -1
                imem[i, _I_PHASE] = _PH_RAMP
                action, phase, done = _retract_step(length, length_dot, new_target, _PH_RAMP, h, gain, brake, a_dep, k)
            imem[i, _I_PHASE] = phase
            if done:
                imem[i, _I_STROKE] = STROKE_NONE
        out[i] = action


@_njit
def _stroke_batch(
    length_a: npt.NDArray[np.float64],
    length_dot_a: npt.NDArray[np.float64],
    target_a: npt.NDArray[np.float64],
    imem: npt.NDArray[np.int64],
    out: npt.NDArray[np.float32],
    h: float,
    gain: float,
    brake: float,
    a_dep: float,
    k: float,
) -> None:
    """A single length stroke per env toward ``target_a`` (imem: started, phase, done)."""
    for i in range(length_a.shape[0]):
        if imem[i, 2] != 0:
            out[i] = 0.0
            continue
        length = length_a[i]
        target = target_a[i]
        if imem[i, 0] == 0:
            imem[i, 0] = 1 if target > length else -1
            imem[i, 1] = 0
        if imem[i, 0] > 0:
            action, phase, done = _deploy_step(length, length_dot_a[i], target, imem[i, 1], h, gain, brake, a_dep, k)
        else:
            action, phase, done = _retract_step(length, length_dot_a[i], target, imem[i, 1], h, gain, brake, a_dep, k)
        imem[i, 1] = phase
        if done:
            imem[i, 2] = 1
        out[i] = action


# ---------------------------------------------------------------------------
# Python front ends
# ---------------------------------------------------------------------------


def env_params(env: Any) -> TetherParams:
    """The :class:`~tether_env.TetherParams` of a single env (``gym.make`` wrappers included),
    a vector env (wrapped or not), an SB3 VecEnv adapter exposing ``params``, or params themselves."""
    if isinstance(env, TetherParams):
        return env
    seen = set()
    candidate = env
    while candidate is not None and id(candidate) not in seen:
        seen.add(id(candidate))
        params = getattr(candidate, "params", None)
        if isinstance(params, TetherParams):
            return params
        unwrapped = getattr(candidate, "unwrapped", None)
        if unwrapped is not None and unwrapped is not candidate:
            params = getattr(unwrapped, "params", None)
            if isinstance(params, TetherParams):
                return params
        candidate = getattr(candidate, "env", None) or getattr(candidate, "venv", None)
    get_attr = getattr(env, "get_attr", None)
    if callable(get_attr):
        try:
            values = get_attr("params")
        except Exception:  # an adapter without the attribute
            values = None
        if values and isinstance(values[0], TetherParams):
            return values[0]
    raise ValueError(
        f"cannot find TetherParams on {type(env).__name__}: pass a TetherLibration-v0 env, its vector env, "
        "or a TetherParams"
    )


def _batch_obs(obs: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], bool]:
    arr = np.asarray(obs, dtype=np.float32)
    if arr.ndim == 1 and arr.shape == (6,):
        return arr.reshape(1, 6), True
    if arr.ndim == 2 and arr.shape[1] == 6:
        return arr, False
    raise ValueError(f"observation must have shape (6,) or (N, 6), got {arr.shape}")


class _BatchedPolicy:
    """Shared plumbing: params lookup, batch shape, SB3 ``predict``."""

    def __init__(self, env: Any) -> None:
        self.env_params = env_params(env)
        self.num_envs = 0
        self._out = np.zeros(0, dtype=np.float32)

    def _ensure(self, n: int) -> None:
        if n != self.num_envs:
            self.num_envs = n
            self._out = np.zeros(n, dtype=np.float32)
            self._allocate(n)

    def _allocate(self, n: int) -> None:
        pass

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        """Forget the mode of every env (``mask=None``) or of those where ``mask`` is True."""

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        raise NotImplementedError

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """SB3-style prediction: ``(6,)`` -> actions ``(1,)``; ``(N, 6)`` -> ``(N, 1)``.

        ``episode_start`` (bool, shape ``(N,)``) resets the mode of those envs before acting.
        ``state`` is passed through (the policy keeps its own memory); ``deterministic`` is ignored.
        """
        obs, single = _batch_obs(observation)
        n = obs.shape[0]
        self._ensure(n)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=np.bool_).reshape(-1)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must have {n} entries, got shape {np.shape(episode_start)}")
            if starts.any():
                self.reset(starts)
        self._act(obs)
        actions = self._out.reshape(n, 1).copy()
        return (actions[0] if single else actions), state

    __call__ = predict


class YoYoPolicy(_BatchedPolicy):
    """The note's yo-yo law (see the module docstring) for a single env or a vector env.

    ``YoYoPolicy(env, **law_params)`` or ``YoYoPolicy(env, params=YoYoParams(...))``;
    ``env`` is a ``TetherLibration-v0`` env (wrapped or not), its vector env, or a
    :class:`~tether_env.TetherParams`.  Keyword arguments override fields of
    :class:`YoYoParams`.
    """

    def __init__(self, env: Any, params: YoYoParams | None = None, **law_params: Any) -> None:
        super().__init__(env)
        base = params if params is not None else YoYoParams()
        unknown = set(law_params) - {f.name for f in fields(YoYoParams)}
        if unknown:
            raise ValueError(f"unknown yo-yo parameters {sorted(unknown)}; see YoYoParams")
        self.params = replace(base, **law_params) if law_params else base
        p, e = self.params, self.env_params
        omega = e.orbit_rate
        commanded_gain = (p.deploy_rate_factor * omega) ** 2
        a_dep = commanded_gain / e.deploy_accel_gain  # fraction of the deployment limit c omega^2 L
        if a_dep > 1.0 + 1e-12:
            raise ValueError(
                f"deploy_rate_factor {p.deploy_rate_factor} asks for (f omega)^2 L = {a_dep:.3f} x the "
                f"environment's deployment limit c omega^2 L (c = {e.deploy_accel_coeff})"
            )
        margin = 1.0
        if not (e.min_length + margin < p.lower_length and p.upper_length < e.max_length - margin):
            raise ValueError(
                f"roll yo-yo limits [{p.lower_length}, {p.upper_length}] m must lie inside the length stops "
                f"({e.min_length}, {e.max_length}) m"
            )
        self.deploy_action = float(min(a_dep, 1.0))
        """The normalized action of the commanded deployment acceleration (f omega)^2 L."""
        self._consts = (
            omega,
            e.deploy_accel_gain,
            e.brake_accel_limit,
            e.control_interval,
            e.nominal_length,
            e.min_length + 0.01 * (e.max_length - e.min_length),
            e.max_length - 0.01 * (e.max_length - e.min_length),
            p.lower_length,
            p.upper_length,
            p.roll_angle_threshold,
            p.roll_rate_threshold * omega,
            p.residual_angle,
            math.sqrt(self.deploy_action * e.deploy_accel_gain),
            self.deploy_action,
            p.pitch_start_coeff,
            p.pitch_start_coeff_deploy,
            bool(p.exact_momentum),
            p.pitch_tolerance,
            p.length_tolerance,
            p.min_stroke,
            bool(p.robust_events),
        )
        self._fmem = np.zeros((0, _NF))
        self._imem = np.zeros((0, _NI), dtype=np.int64)

    def _allocate(self, n: int) -> None:
        self._fmem = np.zeros((n, _NF))
        self._imem = np.zeros((n, _NI), dtype=np.int64)

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        if mask is None:
            self._fmem[:] = 0.0
            self._imem[:] = 0
            return
        m = np.asarray(mask, dtype=np.bool_).reshape(-1)
        if m.shape != (self.num_envs,):
            raise ValueError(f"mask must have {self.num_envs} entries, got shape {np.shape(mask)}")
        self._fmem[m] = 0.0
        self._imem[m] = 0

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        s = observation_to_state(obs, self.env_params)
        _yoyo_batch(
            np.ascontiguousarray(s.theta),
            np.ascontiguousarray(s.theta_dot),
            np.ascontiguousarray(s.phi),
            np.ascontiguousarray(s.phi_dot),
            np.ascontiguousarray(s.length),
            np.ascontiguousarray(s.length_dot),
            self._fmem,
            self._imem,
            self._out,
            *self._consts,
        )

    # -- read-only views of the mode, for plots and analysis ---------------------------------

    @property
    def stroke_kind(self) -> npt.NDArray[np.int64]:
        """Per env: the manoeuvre in progress (STROKE_NONE, _ROLL, _PITCH, _LENGTH)."""
        return self._imem[:, _I_STROKE].copy()

    @property
    def stroke_target(self) -> npt.NDArray[np.float64]:
        """Per env: target length of the manoeuvre in progress (m; meaningless without one)."""
        return self._fmem[:, _F_TARGET].copy()

    @property
    def last_roll_event(self) -> npt.NDArray[np.int64]:
        """Per env: the roll event taken at the last call (EVENT_NONE, _VERTICAL, _EXTREME)."""
        return self._imem[:, _I_EVENT].copy()

    @property
    def last_event_source(self) -> npt.NDArray[np.int64]:
        """Per env: how the last call's roll event was detected (SOURCE_THRESHOLD, _PREDICTED, _LATE)."""
        return self._imem[:, _I_EVSRC].copy()

    @property
    def length_stage(self) -> npt.NDArray[np.int64]:
        """Per env: 1 between the first length step and the pitch stroke that completes it."""
        return self._imem[:, _I_LSTAGE].copy()

    def describe(self) -> dict[str, Any]:
        """The law's parameters and the environment constants it uses (for records)."""
        e = self.env_params
        return {
            **asdict(self.params),
            "deploy_action": self.deploy_action,
            "orbit_rate": e.orbit_rate,
            "control_interval": e.control_interval,
            "brake_accel_limit": e.brake_accel_limit,
            "deploy_accel_coeff": e.deploy_accel_coeff,
        }


class LengthStrokePolicy(_BatchedPolicy):
    """One tension-safe length stroke per env to ``target`` (m), with the yo-yo law's profiles.

    Used to time the note's "100 m in about 250 s"; the stroke then holds still.
    """

    def __init__(self, env: Any, target: float | npt.ArrayLike, deploy_rate_factor: float = 1.5) -> None:
        super().__init__(env)
        e = self.env_params
        self.target = np.asarray(target, dtype=np.float64)
        self.deploy_action = float(min(1.0, (deploy_rate_factor * e.orbit_rate) ** 2 / e.deploy_accel_gain))
        self._consts = (
            e.control_interval,
            e.deploy_accel_gain,
            e.brake_accel_limit,
            self.deploy_action,
            math.sqrt(self.deploy_action * e.deploy_accel_gain),
        )
        self._imem = np.zeros((0, 3), dtype=np.int64)

    def _allocate(self, n: int) -> None:
        self._imem = np.zeros((n, 3), dtype=np.int64)

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        if mask is None:
            self._imem[:] = 0
        else:
            self._imem[np.asarray(mask, dtype=np.bool_).reshape(-1)] = 0

    @property
    def done(self) -> npt.NDArray[np.bool_]:
        """Per env: the stroke has ended."""
        return self._imem[:, 2] != 0

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        s = observation_to_state(obs, self.env_params)
        target = np.ascontiguousarray(np.broadcast_to(self.target, (obs.shape[0],)), dtype=np.float64)
        _stroke_batch(
            np.ascontiguousarray(s.length),
            np.ascontiguousarray(s.length_dot),
            target,
            self._imem,
            self._out,
            *self._consts,
        )


__all__ = [
    "EVENT_EXTREME",
    "EVENT_NONE",
    "EVENT_VERTICAL",
    "SOURCE_LATE",
    "SOURCE_NONE",
    "SOURCE_PREDICTED",
    "SOURCE_THRESHOLD",
    "STROKE_LENGTH",
    "STROKE_NAMES",
    "STROKE_NONE",
    "STROKE_PITCH",
    "STROKE_ROLL",
    "LengthStrokePolicy",
    "YoYoParams",
    "YoYoPolicy",
    "env_params",
]
