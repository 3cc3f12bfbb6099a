"""Tension-safe length strokes under the zero-order hold: the profiles of the yo-yo law.

A deployment starts from rest at the commanded acceleration ``Lddot = (f omega)^2 L``
(f = 1.5: the exact profile ``L = L0 cosh(f omega t)``) and is nulled at the end by
the reel brake; a retraction is its time reverse: the rate is brought up fast (at up
to the brake limit) onto the curve ``Ldot = -f omega sqrt(L^2 - L_f^2)`` and then
slowed by ``(f omega)^2 L`` so that it arrives at ``L_f`` at rest.  The action is
held for the whole control interval h, so the end of a deployment is planned: the
brake phase is m whole intervals of constant deceleration ``D = v / (m h) <= B``,
and the interval before it (the "approach") uses the one constant acceleration that
puts the state exactly on that landing.  A stroke therefore ends at its target with
``Ldot = 0`` (to round-off) at any control interval.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from baselines.law_params import StrokeParams
from tether_env.jit import njit

#: Deployment phases: the commanded acceleration, then the planned brake.
PHASE_ACCEL, PHASE_TERMINAL = 0, 1
#: Retraction phases: the ramp onto the curve, then the curve.
PHASE_RAMP, PHASE_CURVE = 0, 1

_MAX_BRAKE_STEPS = 256
RESTROKE = 0.25
"""A stroke found at rest this far short of its target starts over (m)."""
REST_RATE = 1e-6
"""A stroke in its final phase has ended below this length rate (m/s)."""


@njit
def _landing_accel(u: float, d: float, h: float, m: int) -> float:
    """Constant acceleration over one interval after which ``m`` intervals of constant
    deceleration stop exactly at distance ``d`` (speed ``u`` toward the target)."""
    return (d - u * h * (1.0 + 0.5 * m)) / (h * h * 0.5 * (1.0 + m))


@njit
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


@njit
def deploy_step(
    length: float, length_dot: float, target: float, phase: int, sp: StrokeParams
) -> tuple[float, int, bool]:
    """One interval of a deployment toward ``target`` > length: (action, phase, finished)."""
    h, gain, brake, a_dep, k = sp
    u = length_dot
    d = target - length
    k2 = k * k
    if phase == PHASE_TERMINAL and u <= REST_RATE and d > RESTROKE:
        phase = PHASE_ACCEL  # at rest well short of the target (an action was not applied): start over
    if phase == PHASE_ACCEL:
        # Would one more interval at the commanded acceleration still leave a landing?
        ch = math.cosh(k * h)
        sh = math.sinh(k * h)
        l1 = length * ch + u / k * sh
        u1 = length * k * sh + u * ch
        if d > 0.0 and _can_land(u1, target - l1, h, brake):
            return a_dep, PHASE_ACCEL, False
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
                return acc / (gain * l_mid), PHASE_TERMINAL, False
            return acc / brake, PHASE_TERMINAL, False
        phase = PHASE_TERMINAL  # too late for an exact landing: brake as well as possible
    # Terminal brake: m whole intervals of constant deceleration, re-planned each interval.
    if u <= REST_RATE:
        return 0.0, PHASE_TERMINAL, True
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
    return acc / brake, PHASE_TERMINAL, False


@njit
def retract_step(
    length: float, length_dot: float, target: float, phase: int, sp: StrokeParams
) -> tuple[float, int, bool]:
    """One interval of a retraction toward ``target`` < length: (action, phase, finished)."""
    h, gain, brake, a_dep, k = sp
    u = -length_dot  # speed toward the target
    k2 = k * k
    if phase == PHASE_CURVE and u <= REST_RATE and length - target > RESTROKE:
        phase = PHASE_RAMP  # at rest well short of the target (an action was not applied): start over
    if phase == PHASE_RAMP:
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
                return -1.0, PHASE_RAMP, False
            x = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
            if x >= 0.0:
                return -x / brake, PHASE_CURVE, False
            l_mid = length - 0.5 * u * h
            return min(a_dep, -x / (gain * l_mid)), PHASE_CURVE, False
        phase = PHASE_CURVE
    # On the curve: slowed by the commanded acceleration, the last interval by the fraction of it
    # that brings the rate to zero.
    if u <= REST_RATE:
        return 0.0, PHASE_CURVE, True
    l_mid = length - 0.5 * u * h
    if u <= k2 * l_mid * h:
        return min(a_dep, u / (h * gain * l_mid)), PHASE_CURVE, False
    return a_dep, PHASE_CURVE, False


@njit
def stroke_batch(
    length_a: npt.NDArray[np.float64],
    length_dot_a: npt.NDArray[np.float64],
    target_a: npt.NDArray[np.float64],
    imem: npt.NDArray[np.int64],
    out: npt.NDArray[np.float32],
    sp: StrokeParams,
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
            action, phase, done = deploy_step(length, length_dot_a[i], target, imem[i, 1], sp)
        else:
            action, phase, done = retract_step(length, length_dot_a[i], target, imem[i, 1], sp)
        imem[i, 1] = phase
        if done:
            imem[i, 2] = 1
        out[i] = action
