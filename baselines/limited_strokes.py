"""Length strokes planned under the stretch limits of an elastic tether (issue 12's fix of the yo-yo law).

On an elastic tether a rise of the reel acceleration u by du, from axial rest, swings the
tension down to ``G - (1 + rho) du`` (G = F l - u the quasi-static tension, F the bracket of
Eq. 3, rho the first trough's share of a step, 0.86 at zeta = 0.05), and leaves the axial mode
ringing at amplitude ``du``, which decays as exp(-sigma t), sigma = zeta sqrt(k/l) (a factor
0.53 per 10-s interval at 1 km).  A fall of u raises the tension and only rings.  This is the
1-D stretch model of :mod:`tether_env.stretch_limits`; here it is turned into a rule for the law's
zero-order-held commands (one constant reel acceleration per control interval):

* **The governor** (:func:`accel_ceiling`).  With ``ring`` a bound on the amplitude of the
  ringing left by earlier changes (the sum of their steps, each decayed since), a rise from
  ``u_prev`` to ``u`` keeps the tension above ``floor`` when
  ``F l - u_prev - (1 + rho)(u - u_prev) - ring >= floor``: u is capped at
  ``(rho u_prev + F l - ring - floor) / (1 + rho)``.  From axial rest at the static tension
  (u_prev = 0, ring = 0, floor = 0) this is the acceleration-step limit 3 omega^2 l / (1 + rho) =
  1.61 omega^2 l of ``stretch_safe_limits``; after it, the ring limits the next rises, which is the
  ramp (jerk) limit of a zero-order hold.  The floor is ``tension_margin`` of 3 omega^2 l.
* **Planned strokes** (:func:`limited_stroke_step`).  A stroke accelerates toward its target at a
  level (the law's deployment acceleration (f omega)^2 l when deploying; the braking level
  ``brake_coeff`` omega^2 l when retracting), governed, for as long as the reel can still stop
  at the target; then it slows at the constant level that, with every rise governed and the last
  interval the fraction that brings the rate to zero, puts the reel at rest on the target
  (found by bisection on the simulated remainder, re-planned every interval).  The slowing level
  of a deployment (a braking acceleration) is capped at the largest one whose release to zero at
  rest at the static tension keeps the floor, (3 omega^2 l - floor) / rho.  A retraction's slowing is a rise through
  zero to a positive acceleration: the plan simulates it under the governor, so the stroke begins
  to slow early enough.

Every rule works from the reel's own length and rate (what the encoder measures) and the
observed libration; the applied accelerations are recovered from the rate history, so the
governor holds whoever set them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from baselines.law_params import ReelLimitParams, StrokeParams
from tether_env.jit import njit

#: Stroke phases: accelerating toward the target, slowing to rest on it.
PHASE_TOWARD, PHASE_SLOWING = 0, 1
MAX_PLAN_INTERVALS = 400
"""A slowing plan that has not stopped the reel after this many intervals counts as never stopping."""
REST_SPEED = 1e-5
"""A slowing stroke has ended below this rate toward the target (m/s)."""
RESTART_DISTANCE = 0.25
"""A slowing stroke found at rest this far short of its target accelerates again (m)."""
_BISECTIONS = 48


@njit
def ring_decay(reel_length: float, interval: float, rp: ReelLimitParams) -> float:
    """Factor by which the axial ringing decays over one interval, exp(-zeta sqrt(k/l) h) (-)."""
    return math.exp(-rp.damping_ratio * math.sqrt(rp.axial_stiffness / reel_length) * interval)


@njit
def tension_floor(reel_length: float, rp: ReelLimitParams) -> float:
    """The tension the governor keeps above: ``tension_margin`` of 3 omega^2 l (N/kg)."""
    return rp.tension_margin * 3.0 * rp.orbit_rate * rp.orbit_rate * reel_length


@njit
def accel_ceiling(u_prev: float, ring: float, static_tension: float, floor: float, rp: ReelLimitParams) -> float:
    """Highest reel acceleration for the next interval that keeps the tension above ``floor`` (m/s^2).

    ``static_tension`` is F l (Eq. 3 at rest), ``u_prev`` the acceleration of the last interval,
    ``ring`` the ringing bound now.  A rise du costs (1 + rho) du of the quasi-static tension
    F l - u_prev, less the ring; lower accelerations are always allowed.
    """
    rho = rp.step_trough_ratio
    return (rho * u_prev + static_tension - ring - floor) / (1.0 + rho)


@njit
def next_ring(ring: float, u_prev: float, u: float, decay: float, rp: ReelLimitParams) -> float:
    """The ringing bound one interval on, after the change from ``u_prev`` to ``u`` at its start (m/s^2)."""
    return (ring + rp.envelope * abs(u - u_prev)) * decay


class StrokeState(NamedTuple):
    """A stroke seen along its direction ``s`` (+1 deploying, -1 retracting), with the governor's memory."""

    distance: float
    """Distance left to the target, s (target - l) (m)."""
    speed: float
    """Rate toward the target, s l_dot (m/s)."""
    reel_length: float
    """l (m)."""
    accel: float
    """The reel acceleration of the last interval, u (m/s^2, signed as l_ddot)."""
    ring: float
    """The ringing bound (m/s^2)."""


@njit
def _advance(st: StrokeState, u: float, s: float, sp: StrokeParams, rp: ReelLimitParams) -> StrokeState:
    """One interval at the constant reel acceleration ``u`` (the ring updated for the change to it)."""
    h = sp.interval
    a = s * u
    moved = st.speed * h + 0.5 * a * h * h
    ring = next_ring(st.ring, st.accel, u, ring_decay(st.reel_length, h, rp), rp)
    return StrokeState(st.distance - moved, st.speed + a * h, st.reel_length + s * moved, u, ring)


@njit
def _governed(u_des: float, st: StrokeState, bracket: float, rp: ReelLimitParams) -> float:
    ceiling = accel_ceiling(st.accel, st.ring, bracket * st.reel_length, tension_floor(st.reel_length, rp), rp)
    return min(u_des, ceiling)


@njit
def _slowing_accel(
    st: StrokeState, s: float, level: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> tuple[float, bool]:
    """The governed acceleration of one slowing interval at ``level`` (per metre of reel: the slowing is
    level * l, so that it follows l as the law's commands do), and whether it is the last."""
    a_des = -level * st.reel_length
    last = st.speed + a_des * sp.interval <= 0.0
    if last:
        a_des = -st.speed / sp.interval
    return _governed(s * a_des, st, bracket, rp), last


@njit
def slowing_remainder(
    st: StrokeState, s: float, level: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> float:
    """Distance left to the target when the reel comes to rest slowing at ``level`` l from ``st`` (m;
    negative: past it; -inf: not at rest within MAX_PLAN_INTERVALS)."""
    for _ in range(MAX_PLAN_INTERVALS):
        if st.speed <= 0.0:
            return st.distance
        u, last = _slowing_accel(st, s, level, bracket, sp, rp)
        st = _advance(st, u, s, sp, rp)
        if last and st.speed <= REST_SPEED:
            return st.distance
    return -math.inf


@njit
def _slowing_level(
    st: StrokeState, s: float, cap: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> float:
    """The slowing level in (0, cap] (1/s^2) that puts the reel at rest on the target (cap if none does)."""
    if slowing_remainder(st, s, cap, bracket, sp, rp) <= 0.0:
        return cap
    lo = 0.5 * st.speed * st.speed / (2.0 * max(st.distance, 1e-9) * st.reel_length)
    while lo > 1e-12 * cap and slowing_remainder(st, s, lo, bracket, sp, rp) >= 0.0:
        lo *= 0.25
    hi = cap
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if slowing_remainder(st, s, mid, bracket, sp, rp) >= 0.0:
            hi = mid
        else:
            lo = mid
    return hi


@njit
def _toward_remainder(
    st: StrokeState, s: float, accel: float, cap: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> float:
    """Distance left at rest after one interval at ``accel`` l toward the target (governed), then slowing
    at ``cap`` l."""
    ahead = _advance(st, _governed(s * accel * st.reel_length, st, bracket, rp), s, sp, rp)
    if ahead.distance <= 0.0:
        return ahead.distance
    return slowing_remainder(ahead, s, cap, bracket, sp, rp)


@njit
def limited_stroke_step(
    st: StrokeState, s: float, phase: int, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> tuple[float, int, bool]:
    """One interval of a stroke under the limits: (reel acceleration, phase, finished).

    ``bracket`` is F (Eq. 3's bracket, 1/s^2) from the observed libration.  See the module docstring.
    """
    # Levels per metre of reel (1/s^2): each acceleration is the level times l.
    w2 = rp.orbit_rate * rp.orbit_rate
    deploy_level = sp.deploy_rate * sp.deploy_rate
    brake_level = rp.brake_coeff * w2
    if s > 0.0:
        toward, slowing_cap = deploy_level, brake_level
        # At most the braking level whose release to zero, at rest at the static tension 3 omega^2 l, keeps
        # the floor (a constant, so that the plan holds as the libration changes; the governor guards the rest).
        slowing_cap = min(slowing_cap, (1.0 - rp.tension_margin) * 3.0 * w2 / rp.step_trough_ratio)
    else:
        toward, slowing_cap = brake_level, deploy_level
    if phase == PHASE_SLOWING and st.speed <= REST_SPEED:
        if st.distance <= RESTART_DISTANCE:
            return 0.0, PHASE_SLOWING, True
        phase = PHASE_TOWARD  # at rest well short of the target: accelerate again
    if phase == PHASE_TOWARD:
        if _toward_remainder(st, s, toward, slowing_cap, bracket, sp, rp) >= 0.0:
            return _governed(s * toward * st.reel_length, st, bracket, rp), PHASE_TOWARD, False
        if _toward_remainder(st, s, 0.0, slowing_cap, bracket, sp, rp) >= 0.0:
            # The approach: the one acceleration toward the target after which slowing at the cap lands on it.
            lo, hi = 0.0, toward
            for _ in range(_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if _toward_remainder(st, s, mid, slowing_cap, bracket, sp, rp) >= 0.0:
                    lo = mid
                else:
                    hi = mid
            return _governed(s * lo * st.reel_length, st, bracket, rp), PHASE_SLOWING, False
    level = _slowing_level(st, s, slowing_cap, bracket, sp, rp)
    u, _ = _slowing_accel(st, s, level, bracket, sp, rp)
    return u, PHASE_SLOWING, False


@njit
def accel_action(u: float, reel_length: float, reel_rate: float, sp: StrokeParams) -> float:
    """The normalized action whose reel acceleration averages ``u`` over the interval (clipped to [-1, 1])."""
    if u >= 0.0:
        mid = reel_length + 0.5 * reel_rate * sp.interval
        return min(1.0, u / (sp.deploy_gain * mid))
    return max(-1.0, u / sp.brake)


@njit
def action_accel(action: float, reel_length: float, reel_rate: float, sp: StrokeParams) -> float:
    """The reel acceleration a normalized action gives, averaged over the interval (m/s^2)."""
    a = min(1.0, max(-1.0, action))
    if a >= 0.0:
        return a * sp.deploy_gain * (reel_length + 0.5 * reel_rate * sp.interval)
    return a * sp.brake
