"""The env's model as CasADi functions of one decision interval.

One decision interval is ``steps`` env control steps (10 s each) with one
control held, integrated exactly as the environment does: classical RK4 at
``physics_substep`` (1 s) substeps, the length acceleration re-evaluated at
every RK4 stage from the stage's length (so a deployment follows L through
the step).  The equations are the environment's own
(:func:`tether_env.physics.rigid.accelerations_from_trig` and
:func:`tether_env.physics.rigid.tension_from_trig`, plain arithmetic that CasADi's
symbols pass through), so the solver and the env cannot disagree on them.

Controls: two shares per interval, ``deploy`` and ``brake``, each in [0, 1],
``Lddot = deploy * c omega^2 L - brake * brake_accel_limit``.  The env's one
normalized action is their difference when at most one is nonzero (the solver
penalizes the product); :func:`env_action` maps a pair to the action with the
same length acceleration at the start of the interval.

States enter and leave these functions scaled like the env's observation
(``theta / 0.2``, ``theta_dot / (sqrt(3) omega 0.2)``, ``phi / 0.2``,
``phi_dot / (2 omega 0.2)``, ``(L - L_nom) / 100 m``, ``Ldot / (1 m/s)``), so
every component is of order one for IPOPT.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from tether_env import TetherParams
from tether_env.physics.rigid import accelerations_from_trig, tension_from_trig
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE

CASADI_MISSING = (
    "the optimal-control reference needs CasADi (with its bundled IPOPT): "
    "pip install 'tether-rl[optimal]' (or pip install 'casadi>=3.6')"
)


def import_casadi() -> Any:
    """Import casadi, or raise one ImportError that names the ``optimal`` extra."""
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(CASADI_MISSING) from exc
    return casadi


class StateScale(NamedTuple):
    """Physical state = offset + scale * scaled state, per component."""

    scale: npt.NDArray[np.float64]
    offset: npt.NDArray[np.float64]

    @classmethod
    def of(cls, params: TetherParams) -> StateScale:
        omega = params.orbit_rate
        scale = np.array(
            [
                OBS_ANGLE_SCALE,
                math.sqrt(3.0) * omega * OBS_ANGLE_SCALE,
                OBS_ANGLE_SCALE,
                2.0 * omega * OBS_ANGLE_SCALE,
                OBS_LENGTH_SCALE,
                OBS_LENGTH_RATE_SCALE,
            ]
        )
        offset = np.array([0.0, 0.0, 0.0, 0.0, params.nominal_length, 0.0])
        return cls(scale, offset)

    def to_scaled(self, state: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return (np.asarray(state, dtype=np.float64) - self.offset) / self.scale

    def to_physical(self, scaled: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return np.asarray(scaled, dtype=np.float64) * self.scale + self.offset


def tension_unit(params: TetherParams) -> float:
    """omega^2 L_nom (N/kg): the scale of the tension constraints (the static tension is 3 of these)."""
    return params.orbit_rate**2 * params.nominal_length


def _rk4_substep(
    ca: Any, x: list[Any], deploy: Any, brake: Any, consts: tuple[float, float, float, float]
) -> list[Any]:
    """One RK4 substep of Eqs. (1)-(2) with Lddot = deploy * g * L - brake * B, as the env's kernel."""
    omega, gain, brake_limit, dt = consts

    def rates(s: list[Any]) -> list[Any]:
        theta_ddot, phi_ddot = accelerations_from_trig(
            ca.sin(s[0]), ca.cos(s[0]), ca.sin(s[2]), ca.cos(s[2]), s[1], s[3], s[4], s[5], omega
        )
        return [s[1], theta_ddot, s[3], phi_ddot, s[5], deploy * gain * s[4] - brake * brake_limit]

    k1 = rates(x)
    k2 = rates([xi + 0.5 * dt * ki for xi, ki in zip(x, k1, strict=True)])
    k3 = rates([xi + 0.5 * dt * ki for xi, ki in zip(x, k2, strict=True)])
    k4 = rates([xi + dt * ki for xi, ki in zip(x, k3, strict=True)])
    return [xi + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)]


def interval_function(
    params: TetherParams, steps: int, substeps: int | None = None, tension_share: float = 0.0
) -> Any:
    """CasADi ``Function('interval', [z0, u], [z1, path])`` over ``steps`` env control steps.

    ``substeps``: RK4 substeps per control step (default: the env's own,
    ``params.substeps_per_step``, 1-s substeps).  ``tension_share``: the
    tension outputs are reduced by this share of the static tension
    ``3 omega^2 L`` at each point's length, so that a lower bound on them keeps
    that share free.
    ``z0``, ``z1``: scaled states (6); ``u``: (deploy, brake) shares (2).
    ``path``: ``2 n + 1`` values for the ``n = steps * substeps`` substeps:
    the tension per unit mass in units of omega^2 L_nom (less ``tension_share``
    of the static tension) at the start and at every substep end (where the env checks it, with this interval's length
    acceleration), then the scaled length at every substep end (where the env
    checks the stops).
    """
    ca = import_casadi()
    substeps = params.substeps_per_step if substeps is None else substeps
    if steps < 1 or substeps < 1:
        raise ValueError(f"an interval needs at least one control step and one substep, got {steps}, {substeps}")
    scale = StateScale.of(params)
    n_sub = steps * substeps
    dt = params.control_interval / substeps
    omega = params.orbit_rate
    consts = (omega, params.deploy_accel_gain, params.brake_accel_limit, dt)
    unit = tension_unit(params)
    z0 = ca.SX.sym("z0", 6)
    u = ca.SX.sym("u", 2)
    x = [z0[i] * float(scale.scale[i]) + float(scale.offset[i]) for i in range(6)]

    def tension(s: list[Any]) -> Any:
        accel = u[0] * params.deploy_accel_gain * s[4] - u[1] * params.brake_accel_limit
        tension = tension_from_trig(ca.cos(s[0]), ca.cos(s[2]), s[1], s[3], s[4], accel, omega)
        return (tension - tension_share * 3.0 * omega**2 * s[4]) / unit

    tensions = [tension(x)]
    lengths = []
    for _ in range(n_sub):
        x = _rk4_substep(ca, x, u[0], u[1], consts)
        tensions.append(tension(x))
        lengths.append((x[4] - float(scale.offset[4])) / float(scale.scale[4]))
    z1 = ca.vertcat(*[(x[i] - float(scale.offset[i])) / float(scale.scale[i]) for i in range(6)])
    return ca.Function("interval", [z0, u], [z1, ca.vertcat(*tensions, *lengths)], ["z0", "u"], ["z1", "path"])


def env_action(deploy: npt.ArrayLike, brake: npt.ArrayLike, length: npt.ArrayLike, params: TetherParams) -> Any:
    """The env's normalized action with the same Lddot as (deploy, brake) at length ``length`` (m).

    Exact when one of the two shares is zero (the solver drives their product to zero).
    """
    d = np.asarray(deploy, dtype=np.float64)
    b = np.asarray(brake, dtype=np.float64)
    deploy_accel = params.deploy_accel_gain * np.asarray(length, dtype=np.float64)
    net = d * deploy_accel - b * params.brake_accel_limit
    action = np.where(net >= 0.0, net / deploy_accel, net / params.brake_accel_limit)
    return np.clip(action, -1.0, 1.0)


def shares_of_action(action: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(deploy, brake) shares of normalized env actions: the positive and the negative part."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.maximum(a, 0.0), np.maximum(-a, 0.0)
