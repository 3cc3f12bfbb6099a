"""Reel-command limits that keep an elastic tether taut, from the 1-D stretch model.

The 1-D stretch model.  With no libration the end mass's radial equation is
Lddot = 3 omega^2 L - T, with T = K x + C xdot while taut (K = k/l,
C = 2 zeta sqrt(K), x = L - l), and the reel imposes l_ddot = u(t).  So

    xddot + C xdot + K x = G(t),   G = 3 omega^2 L - u

(the omega^2 x term, 2e-6 of K at 1 km, is dropped).  G is the quasi-static
tension, the rigid model's Eq. (3) tension.  Differentiating T = K x + C xdot
twice and using the equation, the dynamic part D = T - G obeys

    Dddot + C Ddot + K D = -Gddot = uddot

(d^2/dt^2 of 3 omega^2 L is omega^2 times smaller than the reel's terms).  D is
a damped oscillator (rate w = sqrt(K), ratio zeta, damped rate
wd = w sqrt(1 - zeta^2), decay sigma = zeta w) driven by the reel's jerk
changes, with impulse response h(t) = exp(-sigma t) sin(wd t) / wd.

* A step of +da in u at axial rest (uddot = da delta'): D jumps to da with
  Ddot = -C da, then D = da exp(-sigma t) (cos wd t - (sigma/wd) sin wd t).
  Its first trough, at wd t = pi - 2 asin(zeta), is -da rho with
  rho = exp(-zeta (pi - 2 asin zeta) / sqrt(1 - zeta^2)) (1 at zeta = 0, 0.859 at
  0.05).  The tension's low point is G_before - da (1 + rho): a step needs
  da <= (G_before - floor) / (1 + rho).  From the static tension 3 omega^2 L
  this is the acceleration limit ``max_accel_step`` = 1.61 omega^2 L at
  zeta = 0.05: below the note's deployment command 2.25 omega^2 L, and at
  1 km 1.5e-3 m/s^2, 65 times below the reel brake's 0.1 m/s^2.  A step down
  (braking) raises the tension first (its low point is G_before), but leaves
  D ringing at amplitude |da|, and releasing the brake is a step up.
* A ramp of u at jerk j over tau seconds (uddot = j delta(t) - j delta(t - tau)):
  D = (j / wd) exp(-sigma t) sin(wd t) during it, and after it the envelope is
  (j / wd) exp(-sigma (t - tau)) |exp(-sigma tau) - exp(-i wd tau)|, at most
  (j / wd)(1 + exp(-sigma tau)) < 2 j / wd.  So a ramp that ends at a
  quasi-static tension G_end stays taut when 2 j / wd <= G_end - floor: the
  slew limit ``max_jerk`` = wd (G_end - floor) / 2.  The default G_end is
  (3 - c) omega^2 L, the quasi-static tension the deployment limit c omega^2 L
  leaves with no libration; libration lowers it further (the rigid model's own
  margin), so a law should keep its quasi-static margin above 2 j / wd.

Between commands the ringing decays as exp(-sigma t) (sigma = 0.063/s at 1 km:
a factor 0.53 per 10-s control step), and the swings of successive steps or
ramps add: the limits hold from axial rest, and a law should leave time (a few
1/sigma) between large changes or keep the sum of the swings inside its
margin.

Every function takes the tether (``axial_stiffness``, ``axial_damping_ratio``), the orbit rate and the
reel's limits from :class:`~tether_env.TetherParams`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tether_env.params import TetherParams


def step_trough_ratio(damping_ratio: float) -> float:
    """rho: the first tension trough after a step of the reel acceleration, as a fraction of the step.

    rho = exp(-zeta (pi - 2 asin zeta) / sqrt(1 - zeta^2)) (-).
    """
    if not 0 <= damping_ratio < 1:
        raise ValueError(f"damping_ratio must be in [0, 1), got {damping_ratio}")
    return math.exp(-damping_ratio * (math.pi - 2.0 * math.asin(damping_ratio)) / math.sqrt(1.0 - damping_ratio**2))


def step_tension_low(tension_before: float, accel_step: float, damping_ratio: float) -> float:
    """Lowest tension after a step ``accel_step`` of the reel acceleration from axial rest (N/kg).

    G_before - da (1 + rho) for a step up (da > 0); G_before for a step down (the tension rises first).
    """
    if accel_step <= 0:
        return tension_before
    return tension_before - accel_step * (1.0 + step_trough_ratio(damping_ratio))


def ramp_swing(jerk: float, ramp_time: float, params: TetherParams, reel_length: float) -> float:
    """Envelope of the tension's ringing just after a ramp of the reel acceleration (N/kg).

    (j / wd) |exp(-sigma tau) - exp(-i wd tau)| for a ramp at jerk ``jerk`` lasting ``ramp_time``
    from axial rest on the tether of ``params``; at most 2 j / wd.
    """
    _check_params(params)
    rate = math.sqrt(params.axial_stiffness / reel_length)
    zeta = params.axial_damping_ratio
    wd = rate * math.sqrt(1.0 - zeta**2)
    decay = math.exp(-zeta * rate * ramp_time)
    return abs(jerk) / wd * math.sqrt(decay * decay - 2.0 * decay * math.cos(wd * ramp_time) + 1.0)


class StretchLimits(NamedTuple):
    """Reel-command limits at one tether length that keep the elastic tether taut."""

    max_accel_step: float
    """Largest instantaneous rise of the reel acceleration from axial rest at the static tension (m/s^2)."""
    max_jerk: float
    """Largest reel jerk whose ramps, ending at ``quasi_static_floor``, keep the tension >= the floor (m/s^3)."""
    static_tension: float
    """3 omega^2 L: the tension at rest with no libration (N/kg)."""
    quasi_static_floor: float
    """The lowest quasi-static tension the commands are assumed to reach, (3 - c) omega^2 L by default (N/kg)."""
    damped_axial_rate: float
    """wd = sqrt(k / l) sqrt(1 - zeta^2) (rad/s)."""
    decay_rate: float
    """sigma = zeta sqrt(k / l): the ringing decays as exp(-sigma t) (1/s)."""


def stretch_safe_limits(params: TetherParams, length: float, tension_floor: float = 0.0) -> StretchLimits:
    """The acceleration-step and jerk limits at tether length ``length`` (see the module docstring).

    ``max_accel_step = (3 omega^2 L - floor) / (1 + rho)`` and
    ``max_jerk = wd ((3 - c) omega^2 L - floor) / 2`` on the tether, orbit and deployment limit c of
    ``params``; ``tension_floor`` (N/kg) is the margin to keep above zero.  Both shrink with L (as L
    and sqrt(L)): evaluate them at the shortest length a manoeuvre reaches.
    """
    _check_params(params)
    if not length > 0:
        raise ValueError(f"length must be > 0, got {length}")
    orbit_rate = params.orbit_rate
    deploy_accel_coeff = params.deploy_accel_coeff
    static = 3.0 * orbit_rate**2 * length
    floor_qs = (3.0 - deploy_accel_coeff) * orbit_rate**2 * length
    if not 0 <= tension_floor < floor_qs:
        raise ValueError(f"tension_floor must be in [0, (3 - c) omega^2 L = {floor_qs:.3g}) N/kg, got {tension_floor}")
    zeta = params.axial_damping_ratio
    rate = math.sqrt(params.axial_stiffness / length)
    wd = rate * math.sqrt(1.0 - zeta**2)
    return StretchLimits(
        max_accel_step=(static - tension_floor) / (1.0 + step_trough_ratio(zeta)),
        max_jerk=wd * (floor_qs - tension_floor) / 2.0,
        static_tension=static,
        quasi_static_floor=floor_qs,
        damped_axial_rate=wd,
        decay_rate=zeta * rate,
    )


def interface_step_limit(params: TetherParams, length: float, cap_share: float = 0.75) -> float:
    """The step limit of the agent interface's reel commands (m/s^2; ``AgentInterface.accel_step_limit``).

    A command may step every control interval dt (``params.control_interval``); each step of da rings
    the axial mode with a first trough of ``rho da`` that decays as exp(-sigma t).  Steps every control
    interval in the same sense stack their troughs, at worst in phase, to ``rho da / (1 - exp(-sigma dt))``.
    The deployment cap leaves ``(1 - cap_share) 3 omega^2 L`` of tension at rest; the largest step whose
    stacked ringing stays inside it is ``da = (1 - cap_share) 3 omega^2 L / (1 + rho / (1 - exp(-sigma dt)))``.
    It shrinks with L: evaluate it at the shortest length the agent reaches.
    """
    _check_params(params)
    if not length > 0:
        raise ValueError(f"length must be > 0, got {length}")
    if not 0 < cap_share < 1:
        raise ValueError(f"cap_share must be in (0, 1), got {cap_share}")
    zeta = params.axial_damping_ratio
    sigma = zeta * math.sqrt(params.axial_stiffness / length)
    stacked = step_trough_ratio(zeta) / (1.0 - math.exp(-sigma * params.control_interval))
    return (1.0 - cap_share) * 3.0 * params.orbit_rate**2 * length / (1.0 + stacked)


def _check_params(params: TetherParams) -> None:
    if not isinstance(params, TetherParams):
        raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
