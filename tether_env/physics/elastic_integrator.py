"""Batched integrators of the elastic tether model (:mod:`tether_env.physics.elastic`).

The axial mode (period about 5 s at 1 km) is stiff next to the libration (about 3,500 s).  Two
integrators share one interface:

* ``"split"`` (the default, chosen by measurement: ``scripts/speed/elastic_accuracy_study.py``):
  Strang splitting A(h/2) B(h) A(h/2) of the vector field.  A is the axial spring with the slow
  variables frozen, x'' = -(k/l - F) x - 2 zeta sqrt(k/l) x' + (l F - l_ddot(t)) (F the bracket of
  Eq. 3), a linear oscillator solved exactly, with the forcing taken affine in time between tension
  nodes so that the slew limit's ramps are followed exactly.  B is Eqs. (1)-(2) by RK4 (as the rigid
  model) in L = l + x, Ldot = l_dot + x' with the stretch frozen at its value half-way through the
  substep in the fast clock (which keeps the coupling second order with a small constant), and the
  reel by its exact motion (:func:`tether_env.physics.elastic.reel_advance`: the reel is an input).
  The tension is checked at ``nodes_per_half`` points of each half A flow (a 2x2 product each).  The
  split holds while the tether is taut, so it stops at slack (``tension_floor`` must be finite).
* ``"rk4"`` (:mod:`tether_env.physics.elastic_rk4`): classical RK4 on all eight components with the
  exact max(0, .), the tension checked at the substep ends.  With a short substep it is the reference,
  and it integrates through slack (``tension_floor = -inf``).

The reel law over an interval is zero-order held: l_ddot = gain * l + offset, plus, with a slew limit
(``max_jerk`` finite), a lag that the reel closes at the jerk limit: the reel acceleration
``reel_accel`` carried in from the last interval approaches the command continuously at ``max_jerk``
(:func:`tether_env.physics.elastic.slew_lag`); ``max_jerk = inf`` is the instantaneous reel of the
rigid env.  ``reel_accel`` is updated to the reel acceleration at the end of the interval.

Events, checked at the nodes: 1 slack (the spring-damper force below ``tension_floor``, 0: the
tether's tension is 0), 2 the reel length l outside [min_length, max_length] (the stops are the
reel's: tether on the drum), 3 an angle beyond the limit.  The reported lowest tension is that of the
spring-damper force, negative when slack.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env.jit import njit
from tether_env.params import TetherParams
from tether_env.physics.elastic import (
    AxialSpring,
    axial_period,
    axial_spring,
    reel_advance,
    slew_lag,
    spring_damper_force,
)
from tether_env.physics.elastic_rk4 import Trig, angle_trig, integrate_rk4_batch
from tether_env.physics.rigid import FloatArray, accelerations_from_trig, tension_from_trig
from tether_env.physics.rigid_integrator import StepResult, check_batch_state, per_system, zero_step_result

METHODS = ("split", "rk4")

Slow = tuple[float, float, float, float, float, float]
Flow = tuple[float, float, float, float, float, float, float, float]


class ElasticIntegratorParams(NamedTuple):
    """What the elastic integrators need, as one struct that numba accepts."""

    orbit_rate: float
    """omega (rad/s)."""
    spring: AxialSpring
    """The tether's axial stiffness k = EA/m (m/s^2) and damping ratio zeta (-)."""
    n_substeps: int
    """Equal substeps per interval."""
    substep: float
    """Length of one substep (s)."""
    nodes_per_half: int
    """Tension checks in each half A flow of the split (ignored by RK4)."""
    max_jerk: float
    """Slew limit of the reel acceleration (m/s^3); inf: none."""
    min_length: float
    """Lower stop of the reel length (m)."""
    max_length: float
    """Upper stop of the reel length (m)."""
    angle_limit: float
    """Largest |theta| or |phi| (rad)."""
    tension_floor: float
    """Spring-damper force below which the tether counts as slack (N/kg); 0, or -inf (RK4) to integrate through."""


def elastic_integrator_params(
    params: TetherParams,
    *,
    duration: float | None = None,
    max_substep: float | None = None,
    nodes_per_axial_period: float = 40.0,
    max_jerk: float = math.inf,
    stop_on_slack: bool = True,
) -> ElasticIntegratorParams:
    """:class:`ElasticIntegratorParams` of the tether, stops and angle limit of ``params`` (which has checked
    them), for intervals of ``duration`` s (default ``params.control_interval``) in substeps of at most
    ``max_substep`` s (default ``params.physics_substep``), with the reel's slew limit ``max_jerk`` (inf: none).
    The split's tension nodes are spaced at most 1/``nodes_per_axial_period`` of the axial period at
    ``params.min_length`` (the shortest, fastest tether)."""
    if not isinstance(params, TetherParams):
        raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
    duration = params.control_interval if duration is None else duration
    max_substep = params.physics_substep if max_substep is None else max_substep
    if not (duration > 0 and max_substep > 0 and nodes_per_axial_period > 0):
        raise ValueError("duration, max_substep and nodes_per_axial_period must be > 0")
    if not max_jerk > 0:
        raise ValueError(f"max_jerk must be > 0 m/s^3 (inf: no slew limit), got {max_jerk}")
    spring = axial_spring(params)
    n_substeps = max(1, math.ceil(duration / max_substep - 1e-9))
    substep = duration / n_substeps
    axial = axial_period(spring.axial_stiffness, spring.damping_ratio, params.min_length)
    node_spacing = axial / nodes_per_axial_period
    return ElasticIntegratorParams(
        orbit_rate=float(params.orbit_rate),
        spring=spring,
        n_substeps=n_substeps,
        substep=substep,
        nodes_per_half=max(1, math.ceil(0.5 * substep / node_spacing - 1e-9)),
        max_jerk=float(max_jerk),
        min_length=float(params.min_length),
        max_length=float(params.max_length),
        angle_limit=float(params.angle_limit),
        tension_floor=0.0 if stop_on_slack else -math.inf,
    )


# ---------------------------------------------------------------------------
# The split: exact axial spring (A) and RK4 libration and reel (B)
# ---------------------------------------------------------------------------


@njit
def _axial_flow(slow: Slow, trig: Trig, gain: float, offset: float, tau: float, p: ElasticIntegratorParams) -> Flow:
    """Coefficients and the exact tau-propagator of flow A at a substep boundary.

    A: xddot = -(K - F) x - C xdot + g(t), K = k/l, C = 2 zeta sqrt(K), F the bracket of Eq. (3),
    g = l F - l_ddot.  Returns (g without the slew lag, K - F, K, C, P11, P12, P21, P22) with
    (y, ydot)(t + tau) = P (y, ydot)(t) for y = x minus the particular solution.
    """
    bracket = tension_from_trig(trig[1], trig[3], slow[1], slow[3], 1.0, 0.0, p.orbit_rate)
    stiffness = p.spring.axial_stiffness / slow[4]
    sigma = p.spring.damping_ratio * math.sqrt(stiffness)
    w0_sq = stiffness - bracket
    wd = math.sqrt(w0_sq - sigma * sigma)
    decay = math.exp(-sigma * tau)
    cs = math.cos(wd * tau)
    sn = math.sin(wd * tau) / wd
    return (
        slow[4] * bracket - (gain * slow[4] + offset),
        w0_sq,
        stiffness,
        2.0 * sigma,
        decay * (cs + sigma * sn),
        decay * sn,
        -decay * w0_sq * sn,
        decay * (cs - sigma * sn),
    )


@njit
def _libration_rates(slow: Slow, trig: Trig, x: float, xd: float, omega: float) -> tuple[float, float]:
    """Flow B: Eqs. (1)-(2) in L = l + x, Ldot = l_dot + xdot (the stretch frozen)."""
    return accelerations_from_trig(
        trig[0], trig[1], trig[2], trig[3], slow[1], slow[3], slow[4] + x, slow[5] + xd, omega
    )


@njit
def _slow_rk4(
    slow: Slow, trig: Trig, x: float, xd: float, gain: float, offset: float, lag0: float, t0: float,
    p: ElasticIntegratorParams,
) -> Slow:  # fmt: skip
    """Flow B over the substep from t0: the angles by RK4, the reel by its exact motion (an input)."""
    h = p.substep
    half = 0.5 * h
    omega = p.orbit_rate
    l_mid, ld_mid = reel_advance(slow[4], slow[5], t0, half, gain, offset, lag0, p.max_jerk)
    l_end, ld_end = reel_advance(slow[4], slow[5], t0, h, gain, offset, lag0, p.max_jerk)
    a1, b1 = _libration_rates(slow, trig, x, xd, omega)
    s2 = (slow[0] + half * slow[1], slow[1] + half * a1, slow[2] + half * slow[3], slow[3] + half * b1,
          l_mid, ld_mid)  # fmt: skip
    a2, b2 = _libration_rates(s2, angle_trig(s2[0], s2[2]), x, xd, omega)
    s3 = (slow[0] + half * s2[1], slow[1] + half * a2, slow[2] + half * s2[3], slow[3] + half * b2,
          l_mid, ld_mid)  # fmt: skip
    a3, b3 = _libration_rates(s3, angle_trig(s3[0], s3[2]), x, xd, omega)
    s4 = (slow[0] + h * s3[1], slow[1] + h * a3, slow[2] + h * s3[3], slow[3] + h * b3, l_end, ld_end)
    a4, b4 = _libration_rates(s4, angle_trig(s4[0], s4[2]), x, xd, omega)
    w = h / 6.0
    return (
        slow[0] + w * (slow[1] + 2.0 * s2[1] + 2.0 * s3[1] + s4[1]),
        slow[1] + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        slow[2] + w * (slow[3] + 2.0 * s2[3] + 2.0 * s3[3] + s4[3]),
        slow[3] + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        l_end,
        ld_end,
    )


@njit
def _half_axial_flow(
    x: float, xd: float, flow: Flow, t: float, lag0: float, tau: float, p: ElasticIntegratorParams, lowest: float
) -> tuple[float, float, float, float]:
    """Advance (x, xdot) from time t through ``p.nodes_per_half`` exact sub-steps of flow A.

    The forcing g(t) = (l F - gain l - offset) - lag(t) is taken affine between nodes, so the
    slew limit's ramps are followed exactly.  Returns (x, xdot, lowest spring-damper force at the
    nodes, time of the first node below ``p.tension_floor`` or inf); it stops at that node.
    """
    g_frozen, w0_sq, stiffness, damping, p11, p12, p21, p22 = flow
    g_next = g_frozen - slew_lag(lag0, p.max_jerk, t)
    for _ in range(p.nodes_per_half):
        g_now = g_next
        t += tau
        g_next = g_frozen - slew_lag(lag0, p.max_jerk, t)
        slope = (g_next - g_now) / tau
        xd_part = slope / w0_sq  # particular solution x_p = (g(s) - C xd_part) / w0^2, xd_p = xd_part
        y = x - (g_now - damping * xd_part) / w0_sq
        yd = xd - xd_part
        y, yd = p11 * y + p12 * yd, p21 * y + p22 * yd
        x = (g_next - damping * xd_part) / w0_sq + y
        xd = xd_part + yd
        force = stiffness * x + damping * xd
        if force < lowest:
            lowest = force
        if force < p.tension_floor:
            return x, xd, lowest, t
    return x, xd, lowest, math.inf


@njit
def _split_row(
    state: FloatArray, i: int, gain: float, offset: float, lag0: float, p: ElasticIntegratorParams
) -> tuple[int, float, float, float]:
    """Integrate row i of ``state`` in place by the split; (event, lowest force, elapsed, final lag)."""
    slow: Slow = (state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 6], state[i, 7])
    x = state[i, 4] - state[i, 6]
    xd = state[i, 5] - state[i, 7]
    h = p.substep
    tau = 0.5 * h / p.nodes_per_half
    trig = angle_trig(slow[0], slow[2])
    lowest = spring_damper_force(x, xd, slow[4], p.spring.axial_stiffness, p.spring.damping_ratio)
    t = 0.0
    slack_at = 0.0 if lowest < p.tension_floor else math.inf
    if slack_at == math.inf:
        flow = _axial_flow(slow, trig, gain, offset, tau, p)
        x, xd, lowest, slack_at = _half_axial_flow(x, xd, flow, 0.0, lag0, tau, p, lowest)
    code = 0 if slack_at == math.inf else 1
    k = 0
    while code == 0 and k < p.n_substeps:
        slow = _slow_rk4(slow, trig, x, xd, gain, offset, lag0, t, p)
        t += h
        k += 1
        trig = angle_trig(slow[0], slow[2])
        flow = _axial_flow(slow, trig, gain, offset, tau, p)
        x, xd, lowest, slack_at = _half_axial_flow(x, xd, flow, t - 0.5 * h, lag0, tau, p, lowest)  # end of k
        if slack_at < math.inf:
            code = 1
        elif slow[4] < p.min_length or slow[4] > p.max_length:
            code = 2
        elif abs(slow[0]) > p.angle_limit or abs(slow[2]) > p.angle_limit:
            code = 3
        elif k < p.n_substeps:
            x, xd, lowest, slack_at = _half_axial_flow(x, xd, flow, t, lag0, tau, p, lowest)  # start of k + 1
            code = 0 if slack_at == math.inf else 1
    for j in range(4):
        state[i, j] = slow[j]
    state[i, 4] = slow[4] + x
    state[i, 5] = slow[5] + xd
    state[i, 6] = slow[4]
    state[i, 7] = slow[5]
    elapsed = slack_at if code == 1 else t
    return code, lowest, elapsed, slew_lag(lag0, p.max_jerk, t)


@njit
def integrate_split_batch(
    state: FloatArray,
    gain: FloatArray,
    offset: FloatArray,
    reel_accel: FloatArray,
    active: npt.NDArray[np.bool_],
    p: ElasticIntegratorParams,
    out: StepResult,
) -> None:
    """Advance the active rows of an (N, 8) ``state`` over one interval by the split (see the module docstring)."""
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        command = gain[i] * state[i, 6] + offset[i]
        lag0 = reel_accel[i] - command if math.isfinite(p.max_jerk) else 0.0
        code, lowest, elapsed, lag = _split_row(state, i, gain[i], offset[i], lag0, p)
        reel_accel[i] = gain[i] * state[i, 6] + offset[i] + lag
        out.min_tension[i] = lowest
        out.event[i] = code
        out.elapsed[i] = elapsed


# ---------------------------------------------------------------------------
# Python front ends
# ---------------------------------------------------------------------------


def integrate_elastic(
    state: FloatArray,
    reel_gain: npt.ArrayLike,
    reel_offset: npt.ArrayLike,
    p: ElasticIntegratorParams,
    reel_accel: FloatArray | None = None,
    active: npt.NDArray[np.bool_] | None = None,
    method: str = "split",
) -> StepResult:
    """Advance an (N, 8) C-contiguous float64 ``state`` in place over one interval of ``p``.

    The reel law is l_ddot = ``reel_gain`` * l + ``reel_offset`` (scalars or (N,)),
    slew-limited when ``p.max_jerk`` is finite, starting from ``reel_accel`` ((N,),
    updated in place to the reel acceleration at the end; None: start on the command).
    """
    if not isinstance(p, ElasticIntegratorParams):
        raise ValueError(f"p must be an ElasticIntegratorParams, got {type(p).__name__}")
    check_batch_state(state, 8)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "split" and not math.isfinite(p.tension_floor):
        raise ValueError("the split's exact spring solution holds only while taut: use method='rk4' through slack")
    n = state.shape[0]
    gain = per_system(reel_gain, n)
    offset = per_system(reel_offset, n)
    if reel_accel is None:
        reel_accel = gain * state[:, 6] + offset
    elif reel_accel.shape != (n,) or reel_accel.dtype != np.float64:
        raise ValueError(f"reel_accel must be a float64 array of shape ({n},), got {reel_accel.shape}")
    if active is None:
        active = np.ones(n, dtype=np.bool_)
    result = zero_step_result(n)
    kernel = integrate_split_batch if method == "split" else integrate_rk4_batch
    kernel(state, gain, offset, reel_accel, active, p, result)
    return result


def simulate_elastic(
    initial_state: npt.ArrayLike,
    p: ElasticIntegratorParams,
    n_intervals: int,
    reel_gain: float = 0.0,
    reel_offset: float = 0.0,
    method: str = "rk4",
) -> tuple[FloatArray, FloatArray]:
    """Trajectory of one system under a fixed reel law: states at the ``n_intervals + 1`` interval ends.

    Returns ``(states (n + 1, 8), lowest tension of each interval (n,))``; it stops
    early (the rest NaN) at an event.
    """
    state = np.array(initial_state, dtype=np.float64).reshape(1, 8)
    states = np.full((n_intervals + 1, 8), np.nan)
    lowest = np.full(n_intervals, np.nan)
    states[0] = state[0]
    reel_accel = np.array([reel_gain * state[0, 6] + reel_offset])
    for k in range(n_intervals):
        result = integrate_elastic(state, reel_gain, reel_offset, p, reel_accel, method=method)
        lowest[k] = result.min_tension[0]
        if result.event[0]:
            break
        states[k + 1] = state[0]
    return states, lowest
