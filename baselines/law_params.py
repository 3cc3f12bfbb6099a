"""Parameters of the yo-yo law: the user-facing :class:`YoYoParams` and the compiled :class:`LawParams`."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

from baselines.stretch_limits import step_trough_ratio
from tether_env import TetherParams
from tether_env.physics.elastic import AxialSpring, axial_spring
from tether_env.task.models import tether_model_of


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
    stretch_limits: bool | None = None
    """Plan every stroke and govern every command under the stretch limits of an elastic tether
    (:mod:`baselines.limited_strokes`: rises of the reel acceleration capped so that the tension's
    swing stays above a floor, given the ringing left by earlier changes).  None (default): on for
    an env with ``tether_model="elastic"``, off for the rigid one (the note's law, unchanged)."""
    stretch_tension_margin: float = 0.1
    """With stretch limits: the floor kept under the tension, as a share of 3 omega^2 l (-)."""
    stretch_brake_coeff: float = 10.0
    """With stretch limits: the largest braking reel acceleration of a stroke, in omega^2 l (-)
    (9.5e-3 m/s^2 at 1 km, a tenth of the rigid law's 0.1 m/s^2 brake)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or (f.name == "stretch_limits" and value is None):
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
        if not 0 <= self.stretch_tension_margin < 1:
            raise ValueError(f"YoYoParams.stretch_tension_margin must be in [0, 1), got {self.stretch_tension_margin}")
        if not self.stretch_brake_coeff > 0:
            raise ValueError(f"YoYoParams.stretch_brake_coeff must be > 0, got {self.stretch_brake_coeff}")


class StrokeParams(NamedTuple):
    """What one tension-safe length stroke needs (one struct for the numba kernels)."""

    interval: float
    """Control interval h: each action is held this long (s)."""
    deploy_gain: float
    """c omega^2 of the env: action +1 is Lddot = deploy_gain * L (1/s^2)."""
    brake: float
    """The env's brake limit: action -1 is Lddot = -brake (m/s^2)."""
    deploy_action: float
    """The normalized action of the commanded deployment (f omega)^2 L (-)."""
    deploy_rate: float
    """f omega: the commanded deployment is Lddot = deploy_rate^2 L (rad/s)."""


class ReelLimitParams(NamedTuple):
    """The stretch limits of the yo-yo law (one struct for the numba kernels)."""

    enabled: bool
    """Plan strokes and govern every command under the limits (False: the note's law, unchanged)."""
    step_trough_ratio: float
    """rho: the first tension trough after a step of the reel acceleration, as a share of the step (-)."""
    envelope: float
    """1 / sqrt(1 - zeta^2): the peak of a step's ringing per unit step (-)."""
    spring: AxialSpring
    """The tether the law assumes: its axial stiffness k = EA/m (m/s^2) and damping ratio zeta (-)."""
    tension_margin: float
    """The floor kept under the tension, as a share of the static tension 3 omega^2 l (-)."""
    brake_coeff: float
    """Largest braking (negative) reel acceleration of a planned stroke, in omega^2 l (-)."""
    orbit_rate: float
    """omega (rad/s)."""
    reel_jerk: float
    """The env's reel slew limit (m/s^3): the reel acceleration moves toward each command at this rate
    (inf: none, the commands are steps)."""


class LawParams(NamedTuple):
    """The yo-yo law's kernel parameters: the env's constants and :class:`YoYoParams`, resolved."""

    stroke: StrokeParams
    """Stroke profiles."""
    orbit_rate: float
    """omega (rad/s)."""
    nominal_length: float
    """L_nom (m)."""
    safe_min: float
    """Shortest stroke target: 1 % of the stop range above the lower stop (m)."""
    safe_max: float
    """Longest stroke target: 1 % of the stop range below the upper stop (m)."""
    lower_length: float
    upper_length: float
    roll_angle_threshold: float
    """(rad)"""
    roll_rate_threshold: float
    """In rad/s (YoYoParams gives it in units of omega)."""
    residual_angle: float
    pitch_start_coeff: float
    pitch_start_coeff_deploy: float
    exact_momentum: bool
    pitch_tolerance: float
    length_tolerance: float
    min_stroke: float
    robust_events: bool
    reel: ReelLimitParams
    """The stretch limits (``reel.enabled`` False: none)."""


def deploy_action(law: YoYoParams, env: TetherParams) -> float:
    """The normalized action of the law's commanded deployment (f omega)^2 L; ValueError if it
    exceeds the env's deployment limit."""
    commanded_gain = (law.deploy_rate_factor * env.orbit_rate) ** 2
    action = commanded_gain / env.deploy_accel_gain  # fraction of the deployment limit c omega^2 L
    if action > 1.0 + 1e-12:
        raise ValueError(
            f"deploy_rate_factor {law.deploy_rate_factor} asks for (f omega)^2 L = {action:.3f} x the "
            f"environment's deployment limit c omega^2 L (c = {env.deploy_accel_coeff})"
        )
    return float(min(action, 1.0))


def stroke_params(env: TetherParams, action: float) -> StrokeParams:
    """:class:`StrokeParams` of strokes commanded at the normalized deployment ``action``."""
    return StrokeParams(
        interval=env.control_interval,
        deploy_gain=env.deploy_accel_gain,
        brake=env.brake_accel_limit,
        deploy_action=action,
        deploy_rate=math.sqrt(action * env.deploy_accel_gain),
    )


def law_params(law: YoYoParams, env: TetherParams) -> LawParams:
    """Resolve :class:`YoYoParams` against the env's :class:`~tether_env.TetherParams` (ValueError if
    they do not fit: a deployment above the env's limit, yo-yo limits outside the stops)."""
    action = deploy_action(law, env)
    margin = 1.0
    if not (env.min_length + margin < law.lower_length and law.upper_length < env.max_length - margin):
        raise ValueError(
            f"roll yo-yo limits [{law.lower_length}, {law.upper_length}] m must lie inside the length stops "
            f"({env.min_length}, {env.max_length}) m"
        )
    span = env.max_length - env.min_length
    return LawParams(
        stroke=stroke_params(env, action),
        orbit_rate=env.orbit_rate,
        nominal_length=env.nominal_length,
        safe_min=env.min_length + 0.01 * span,
        safe_max=env.max_length - 0.01 * span,
        lower_length=law.lower_length,
        upper_length=law.upper_length,
        roll_angle_threshold=law.roll_angle_threshold,
        roll_rate_threshold=law.roll_rate_threshold * env.orbit_rate,
        residual_angle=law.residual_angle,
        pitch_start_coeff=law.pitch_start_coeff,
        pitch_start_coeff_deploy=law.pitch_start_coeff_deploy,
        exact_momentum=bool(law.exact_momentum),
        pitch_tolerance=law.pitch_tolerance,
        length_tolerance=law.length_tolerance,
        min_stroke=law.min_stroke,
        robust_events=bool(law.robust_events),
        reel=reel_limit_params(law, env),
    )


def reel_limit_params(law: YoYoParams, env: TetherParams) -> ReelLimitParams:
    """The law's stretch limits for an env (on by default for a tether model with a reel, i.e. one that
    stretches; the tether the law assumes is the env's ``axial_stiffness`` and ``axial_damping_ratio``)."""
    enabled = tether_model_of(env).has_reel if law.stretch_limits is None else bool(law.stretch_limits)
    spring = axial_spring(env)
    zeta = spring.damping_ratio
    return ReelLimitParams(
        enabled=enabled,
        step_trough_ratio=step_trough_ratio(zeta),
        envelope=1.0 / math.sqrt(1.0 - zeta * zeta),
        spring=spring,
        tension_margin=law.stretch_tension_margin,
        brake_coeff=law.stretch_brake_coeff,
        orbit_rate=env.orbit_rate,
        reel_jerk=env.reel_jerk_limit if env.reel_jerk_limit > 0 else math.inf,
    )
