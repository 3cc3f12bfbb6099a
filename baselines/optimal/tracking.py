"""Env actions that keep the env on the solver's plan: a time-varying LQR, run offline in the env.

The time-optimal pump is open-loop unstable: it drives the libration with
the tether at its tension and deployment limits, and the conjugate of the
damped motion grows at the same rate, so an error of 1e-8 in the state (the
difference between the solver's RK4 at its substep and the env's at 1 s, or
IPOPT's tolerance) doubles about every ten minutes and the plain plan ends
slack or uncaptured when replayed (measured: README, "The limit").  Here the env
itself is stepped from the initial state, and at every decision node the
plan's action is corrected by ``-K_k (x_k - z_k)``, the gain of a discrete
Riccati recursion on the plan's linearization (CasADi Jacobians of the same
interval function).  The env is deterministic, so the actions recorded this
way reproduce the tracked trajectory exactly when replayed open-loop: they
are the solution's actions.  They are float32 numbers, the dtype of the env's
action space: rounding float64 actions to float32 at replay perturbs the
trajectory by about 1e-8, which the instability grows to a length drift of
metres after the capture (measured on flyable solutions: 5 of 8 left the 2-m
band), so the tracking itself runs on the rounded actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.optimal.model import StateScale, env_action, import_casadi, interval_function
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import STATE_FIELDS

#: LQR weights on the scaled state and the normalized action: a correction of one action unit costs as much
#: as a scaled-state error of 10 (the corrections it asks for are of order 1e-6).
STATE_WEIGHT = 1.0
ACTION_WEIGHT = 0.01
TERMINAL_WEIGHT = 100.0


def _linearization(
    params: TetherParams, steps: int, substeps: int, z: npt.NDArray[np.float64], u: npt.NDArray[np.float64]
) -> tuple[list[npt.NDArray[np.float64]], list[npt.NDArray[np.float64]]]:
    """A_k = dz_{k+1}/dz_k and the action column B_k along the plan (``u`` (2, n) shares)."""
    ca = import_casadi()
    interval = interval_function(params, steps, substeps)
    z_sym, u_sym = ca.SX.sym("z", 6), ca.SX.sym("u", 2)
    z1 = interval(z_sym, u_sym)[0]
    jac = ca.Function("interval_jacobian", [z_sym, u_sym], [ca.jacobian(z1, z_sym), ca.jacobian(z1, u_sym)])
    a_list, b_list = [], []
    for k in range(u.shape[1]):
        a_k, b_k = (np.asarray(m) for m in jac(z[:, k], u[:, k]))
        if u[0, k] > u[1, k]:
            column = b_k[:, 0]
        elif u[1, k] > 0.0:
            column = -b_k[:, 1]
        else:
            column = b_k[:, 0] if k + 1 < u.shape[1] else -b_k[:, 1]
        a_list.append(a_k)
        b_list.append(column.reshape(6, 1))
    return a_list, b_list


def lqr_gains(a_list: list[Any], b_list: list[Any]) -> list[npt.NDArray[np.float64]]:
    """Feedback gains K_k (1, 6) of the finite-horizon discrete LQR along (A_k, B_k)."""
    q = STATE_WEIGHT * np.eye(6)
    r = np.array([[ACTION_WEIGHT]])
    p = TERMINAL_WEIGHT * np.eye(6)
    gains: list[npt.NDArray[np.float64]] = [np.zeros((1, 6))] * len(a_list)
    for k in range(len(a_list) - 1, -1, -1):
        a, b = a_list[k], b_list[k]
        gain = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        gains[k] = gain
        p = q + a.T @ p @ (a - b @ gain)
        p = 0.5 * (p + p.T)
    return gains


def tracked_actions(
    initial_state: npt.NDArray[np.float64],
    params: TetherParams,
    z: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    steps: int,
    substeps: int,
    capture_node: int,
) -> npt.NDArray[np.float64]:
    """Env actions per control step for the plan ``z`` (6, n + 1) scaled, ``u`` (2, n), run in the env.

    One action per decision interval up to ``capture_node`` (held ``steps``
    env steps): the plan's action plus the LQR correction from the env's
    state at the node.  One more step follows, which nulls the small length
    rate left at the capture node (about 1e-5 m/s; held for the rest of an
    episode it would carry the length out of its 2-m band), so the result has
    ``capture_node * steps + 1`` actions; action 0 is meant to follow.
    """
    scale = StateScale.of(params)
    plan_states = scale.to_physical(z.T)
    plan_actions = env_action(u[0, :capture_node], u[1, :capture_node], plan_states[:capture_node, 4], params)
    a_list, b_list = _linearization(params, steps, substeps, z[:, : capture_node + 1], u[:, :capture_node])
    gains = lqr_gains(a_list, b_list)
    env = TetherLibrationEnv(params=params)
    env.reset(options={"initial_state": dict(zip(STATE_FIELDS, (float(v) for v in initial_state), strict=True))})
    actions = np.zeros(capture_node * steps + 1)
    for k in range(capture_node):
        error = scale.to_scaled(np.asarray(env.state, dtype=np.float64)) - z[:, k]
        # In float32, the dtype of the env's action space: the replay of these actions as float32 (or as
        # float64, the same numbers) is this very trajectory, which an open-loop rounding would leave.
        action = float(np.float32(np.clip(plan_actions[k] - (gains[k] @ error)[0], -1.0, 1.0)))
        actions[k * steps : (k + 1) * steps] = action
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(np.array([action]))
            if terminated or truncated:
                return actions[: (k + 1) * steps]
    actions[-1] = float(np.float32(null_rate_action(env.state.length, env.state.length_dot, params)))
    return actions


def null_rate_action(length: float, length_dot: float, params: TetherParams) -> float:
    """The normalized action that brings ``length_dot`` to zero in one control step (exact for a brake)."""
    dt = params.control_interval
    if length_dot > 0.0:
        return max(-1.0, -length_dot / (params.brake_accel_limit * dt))
    # A small deployment to null a retraction: Lddot = a g L, L all but constant over the step.
    return min(1.0, -length_dot / (params.deploy_accel_gain * length * dt))
