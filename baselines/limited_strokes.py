"""Length strokes planned under the stretch limits of an elastic tether (the yo-yo law's fix for it).

On an elastic tether a rise of the reel acceleration u by du, from axial rest, swings the
tension down to ``G - (1 + rho) du`` (G = F l - u the quasi-static tension, F the bracket of
Eq. 3, rho the first trough's share of a step, 0.86 at zeta = 0.05), and leaves the axial mode
ringing at amplitude ``du``, which decays as exp(-sigma t), sigma = zeta sqrt(k/l) (a factor
0.53 per 10-s interval at 1 km).  A fall of u raises the tension and only rings.  This is the
1-D stretch model of :mod:`baselines.stretch_limits`; here it is turned into a rule for the law's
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


@njit
def ring_decay(reel_length: float, interval: float, rp: ReelLimitParams) -> float:
    """Factor by which the axial ringing decays over one interval, exp(-zeta sqrt(k/l) h) (-)."""
    return math.exp(-rp.spring.damping_ratio * math.sqrt(rp.spring.axial_stiffness / reel_length) * interval)


@njit
def tension_floor(reel_length: float, rp: ReelLimitParams) -> float:
    """The tension the governor keeps above: ``tension_margin`` of 3 omega^2 l (N/kg)."""
    return rp.tension_margin * 3.0 * rp.orbit_rate * rp.orbit_rate * reel_length


@njit
def ramp_swing_bound(reel_length: float, rp: ReelLimitParams) -> float:
    """The largest ringing a ramp of the reel acceleration at the reel's slew limit leaves, 2 j / wd
    (inf with no slew limit: a change is then a step, and rings by its own size) (m/s^2)."""
    if not math.isfinite(rp.reel_jerk):
        return math.inf
    wd = math.sqrt(rp.spring.axial_stiffness / reel_length) / rp.envelope
    return rp.envelope * 2.0 * rp.reel_jerk / wd


@njit
def accel_ceiling(u_prev: float, ring: float, bracket: float, reel_length: float, rp: ReelLimitParams) -> float:
    """Highest reel acceleration for the next interval that keeps the tension above the floor (m/s^2).

    ``bracket`` is F (Eq. 3's bracket: the static tension is F l), ``u_prev`` the reel acceleration now,
    ``ring`` the ringing bound now.  A rise du costs du of the quasi-static tension F l - u_prev and a
    swing of rho du (a step) or at most 2 j / wd (a ramp at the reel's slew limit j), less the ring;
    lower accelerations are always allowed.
    """
    margin = bracket * reel_length - u_prev - ring - tension_floor(reel_length, rp)
    rise = max(margin / (1.0 + rp.step_trough_ratio), margin - ramp_swing_bound(reel_length, rp))
    return u_prev + rise


@njit
def next_ring(ring: float, u_prev: float, u: float, decay: float, reel_length: float, rp: ReelLimitParams) -> float:
    """The ringing bound one interval on, after the reel acceleration changed from ``u_prev`` to ``u`` in it
    (a step rings by its size, a ramp at the slew limit by at most 2 j / wd) (m/s^2)."""
    change = min(abs(u - u_prev), ramp_swing_bound(reel_length, rp))
    return (ring + rp.envelope * change) * decay


@njit
def reel_interval(a0: float, command: float, interval: float, jerk: float) -> tuple[float, float, float]:
    """The reel over one interval whose acceleration moves from ``a0`` toward ``command`` at the slew
    limit ``jerk`` (inf: at once): (acceleration at the end, rate change, position change less l_dot h)."""
    h = interval
    delta = command - a0
    if not math.isfinite(jerk) or delta == 0.0:
        return command, command * h, 0.5 * command * h * h
    tau = abs(delta) / jerk
    if tau <= h:
        return command, command * h - 0.5 * delta * tau, 0.5 * command * h * h - delta * tau * (0.5 * h - tau / 6.0)
    ramp = math.copysign(jerk, delta)
    return a0 + ramp * h, a0 * h + 0.5 * ramp * h * h, 0.5 * a0 * h * h + ramp * h * h * h / 6.0


@njit
def command_for_mean(a0: float, mean: float, interval: float, jerk: float) -> float:
    """The command whose interval, starting at the reel acceleration ``a0``, averages ``mean`` (the nearest
    one can get under the slew limit); with no limit, ``mean`` itself.  Also the reel acceleration at the
    end of an interval that averaged ``mean`` from ``a0`` (m/s^2)."""
    if not math.isfinite(jerk):
        return mean
    jh = jerk * interval
    gap = mean - a0
    if abs(gap) >= 0.5 * jh:
        return a0 + math.copysign(jh, gap)
    return a0 + math.copysign(jh * (1.0 - math.sqrt(1.0 - 2.0 * abs(gap) / jh)), gap)


class StrokeState(NamedTuple):
    """A stroke seen along its direction ``s`` (+1 deploying, -1 retracting), with the governor's memory."""

    distance: float
    """Distance left to the target, s (target - l) (m)."""
    speed: float
    """Rate toward the target, s l_dot (m/s)."""
    reel_length: float
    """l (m)."""
    accel: float
    """The reel acceleration now (m/s^2, signed as l_ddot): the last interval's, or with a slew limit where
    it ended."""
    ring: float
    """The ringing bound (m/s^2)."""


@njit
def _advance(st: StrokeState, u: float, s: float, sp: StrokeParams, rp: ReelLimitParams) -> StrokeState:
    """One interval under the command ``u`` (held; reached at once, or at the slew limit), the ring updated."""
    h = sp.interval
    a_end, dv, dx = reel_interval(st.accel, u, h, rp.reel_jerk)
    moved = st.speed * h + s * dx
    ring = next_ring(st.ring, st.accel, a_end, ring_decay(st.reel_length, h, rp), st.reel_length, rp)
    return StrokeState(st.distance - moved, st.speed + s * dv, st.reel_length + s * moved, a_end, ring)


@njit
def _governed(u_des: float, st: StrokeState, bracket: float, rp: ReelLimitParams) -> float:
    return min(u_des, accel_ceiling(st.accel, st.ring, bracket, st.reel_length, rp))


@njit
def _slowing_accel(
    st: StrokeState, s: float, level: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> tuple[float, bool]:
    """The governed acceleration of one slowing interval at ``level`` (per metre of reel: the slowing is
    level * l, so that it follows l as the law's commands do), and whether it is the last."""
    a_des = -level * st.reel_length
    last = st.speed + a_des * sp.interval <= 0.0
    if last:
        # The command whose interval averages the rate down to zero.
        return _governed(command_for_mean(st.accel, -s * st.speed / sp.interval, sp.interval, rp.reel_jerk), st,
                         bracket, rp), True  # fmt: skip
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
    at_cap = slowing_remainder(st, s, cap, bracket, sp, rp)
    if at_cap <= 0.0:
        return cap
    lo = 0.5 * st.speed * st.speed / (2.0 * max(st.distance, 1e-9) * st.reel_length)
    at_lo = slowing_remainder(st, s, lo, bracket, sp, rp)
    while lo > 1e-12 * cap and at_lo >= 0.0:
        lo *= 0.25
        at_lo = slowing_remainder(st, s, lo, bracket, sp, rp)
    return _solve(SOLVE_SLOWING, lo, cap, at_lo, at_cap, st, s, cap, bracket, sp, rp)


SOLVE_SLOWING, SOLVE_APPROACH = 0, 1
_SOLVER_ITERATIONS = 60
LANDING_TOLERANCE = 1e-6
"""The planned rest point is found to this distance from the target (m)."""


@njit
def _remainder_of(
    kind: int, x: float, st: StrokeState, s: float, cap: float, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> float:
    if kind == SOLVE_SLOWING:
        return slowing_remainder(st, s, x, bracket, sp, rp)
    return _toward_remainder(st, s, x, cap, bracket, sp, rp)


@njit
def _solve(
    kind: int, a: float, b: float, fa: float, fb: float, st: StrokeState, s: float, cap: float, bracket: float,
    sp: StrokeParams, rp: ReelLimitParams,
) -> float:  # fmt: skip
    """The level x in [a, b] at which the planned remainder is zero (Illinois false position; f(a), f(b) of
    opposite signs); where it stops short of the tolerance, the end whose remainder is >= 0 (no overshoot)."""
    side = 0
    for _ in range(_SOLVER_ITERATIONS):
        if math.isfinite(fa) and math.isfinite(fb) and fa != fb:
            x = (a * fb - b * fa) / (fb - fa)
        else:
            x = 0.5 * (a + b)
        fx = _remainder_of(kind, x, st, s, cap, bracket, sp, rp)
        if abs(fx) <= LANDING_TOLERANCE:
            return x
        if (fx >= 0.0) == (fa >= 0.0):
            a, fa = x, fx
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
    return a if fa >= 0.0 else b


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
def _levels(s: float, sp: StrokeParams, rp: ReelLimitParams) -> tuple[float, float]:
    """(toward-target level, slowing cap) of a stroke in direction s, per metre of reel (1/s^2)."""
    w2 = rp.orbit_rate * rp.orbit_rate
    deploy_level = sp.deploy_rate * sp.deploy_rate
    brake_level = rp.brake_coeff * w2
    if s > 0.0:
        # At most the braking level whose release to zero, at rest at the static tension 3 omega^2 l, keeps
        # the floor (a constant, so that the plan holds as the libration changes; the governor guards the rest).
        return deploy_level, min(brake_level, (1.0 - rp.tension_margin) * 3.0 * w2 / rp.step_trough_ratio)
    return brake_level, deploy_level


@njit
def limited_stop(
    reel_length: float, reel_rate: float, accel: float, ring: float, bracket: float, sp: StrokeParams,
    rp: ReelLimitParams,
) -> float:  # fmt: skip
    """The reel acceleration of one interval that brings the reel to rest as a stroke's slowing at its cap
    would (governed): the limited law's way of nulling a residual rate (m/s^2)."""
    s = 1.0 if reel_rate > 0.0 else -1.0
    _, cap = _levels(s, sp, rp)
    u, _ = _slowing_accel(StrokeState(0.0, abs(reel_rate), reel_length, accel, ring), s, cap, bracket, sp, rp)
    return u


@njit
def limited_stroke_step(
    st: StrokeState, s: float, phase: int, bracket: float, sp: StrokeParams, rp: ReelLimitParams
) -> tuple[float, int, bool]:
    """One interval of a stroke under the limits: (reel acceleration, phase, finished).

    ``bracket`` is F (Eq. 3's bracket, 1/s^2) from the observed libration.  See the module docstring.
    """
    # Levels per metre of reel (1/s^2): each acceleration is the level times l.
    toward, slowing_cap = _levels(s, sp, rp)
    if phase == PHASE_SLOWING and st.speed <= REST_SPEED:
        if st.distance <= RESTART_DISTANCE:
            return 0.0, PHASE_SLOWING, True
        phase = PHASE_TOWARD  # at rest well short of the target: accelerate again
    if phase == PHASE_TOWARD:
        at_full = _toward_remainder(st, s, toward, slowing_cap, bracket, sp, rp)
        if at_full >= 0.0:
            return _governed(s * toward * st.reel_length, st, bracket, rp), PHASE_TOWARD, False
        coasting = _toward_remainder(st, s, 0.0, slowing_cap, bracket, sp, rp)
        if coasting >= 0.0:
            # The approach: the one acceleration toward the target after which slowing at the cap lands on it.
            x = _solve(SOLVE_APPROACH, 0.0, toward, coasting, at_full, st, s, slowing_cap, bracket, sp, rp)
            return _governed(s * x * st.reel_length, st, bracket, rp), PHASE_SLOWING, False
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
