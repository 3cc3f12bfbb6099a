"""The capture NLP: direct multiple shooting on the env's grid, built once per size.

Decision variables: the scaled state ``Z[:, k]`` at every decision node
``k = 0..N`` (node ``k`` is ``k * decision_steps`` env steps in), the two
control shares ``U[:, k]`` of every interval and one slack ``s``.  The
interval function (:func:`~baselines.optimal.model.interval_function`) is
built once and ``map``-ped over the ``N`` intervals: the NLP holds one call of
the mapped function, never a graph unrolled over the horizon.

Constraints, for a capture node ``c`` set per solve through the bounds alone
(so one compiled NLP serves every ``c`` and every initial state):

* continuity ``F(Z[:, k], U[:, k]) = Z[:, k + 1]``;
* tension >= ``tension_margin`` plus ``tension_share`` of the static tension at every RK4 node and the length inside the
  stops (less ``length_margin``) at every substep;
* ``Z[:, 0]`` is the initial state; the controls of intervals ``k >= c`` are
  zero (the env's action 0: the tether is held) and ``Ldot = 0`` at node ``c``,
  so the length stays where it is;
* at every node ``k >= c`` (the capture node and the hold window after it) the
  three capture measures ``A_roll^2 / bound^2``, ``A_pitch^2 / bound^2`` and
  ``(L - L_nom)^2 / bound^2`` are at most ``1 - terminal_margin + s``.

The objective is ``s`` plus the complementarity penalty, so a solve returns the
best capture margin reachable at node ``c``: ``s <= 0`` means the capture bounds
can be met at ``c`` and held.  :mod:`baselines.optimal.solver` searches ``c``.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.optimal.model import StateScale, import_casadi, interval_function
from baselines.optimal.options import OptimalParams
from tether_env import TetherParams
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_SCALE

LENGTH_ROW, RATE_ROW = 4, 5
#: Lowest value the slack may give the capture measures (a share of the squared bounds).  It only has
#: to be low enough that the optimal slack says how far a node is from the minimum time: the search
#: reads ``log(measure)``, which falls about linearly with the capture node.
MEASURE_FLOOR = 0.3


@dataclass
class SolveResult:
    """One IPOPT solve of the capture NLP at one capture node."""

    capture_node: int
    slack: float
    """The optimal ``s``: <= 0 when the capture bounds are met (with the margin) from ``capture_node`` on."""
    status: str
    """IPOPT's return status (e.g. ``Solve_Succeeded``, ``Maximum_WallTime_Exceeded``)."""
    converged: bool
    """IPOPT reports a (possibly acceptable) local solution."""
    iterations: int
    solve_time_s: float
    z: npt.NDArray[np.float64]
    """Scaled node states, shape (6, N + 1)."""
    u: npt.NDArray[np.float64]
    """Control shares (deploy, brake), shape (2, N)."""
    constraint_violation: float
    """Largest violation of the constraints at the returned point (scaled units)."""
    lam_x: npt.NDArray[np.float64]
    lam_g: npt.NDArray[np.float64]

    @property
    def feasible(self) -> bool:
        """The returned point meets the capture margin (``s <= 0``) and the constraints: a proof of
        feasibility, whether or not IPOPT converged from there."""
        return self.slack <= 1e-9 and self.constraint_violation <= 1e-6


def hold_nodes(params: TetherParams, options: OptimalParams) -> int:
    """Decision nodes of the hold window after the capture node."""
    interval_s = options.decision_steps * params.control_interval
    return max(1, math.ceil(options.hold_orbits * params.orbit_period / interval_s))


def max_capture_node(params: TetherParams, options: OptimalParams) -> int:
    """The latest capture node the search considers (``options.horizon_orbits``)."""
    interval_s = options.decision_steps * params.control_interval
    return max(1, math.ceil(options.horizon_orbits * params.orbit_period / interval_s))


#: CasADi's options that compile a function (and, through ``der_options``, every derivative CasADi builds
#: of it) to C with the system compiler.  The generated C and the shared objects go to the system's temporary
#: directory (CasADi's default is the current one, where a killed run would leave them).
JIT_OPTIONS: dict[str, Any] = {
    "jit": True,
    "compiler": "shell",
    "jit_options": {"flags": ["-O1"], "verbose": False, "directory": os.path.join(tempfile.gettempdir(), "")},
}
JIT_COMPILER = "gcc"
"""The compiler CasADi's ``shell`` compiler calls."""
_INTERVALS: dict[tuple[TetherParams, int, int, float, bool], Any] = {}


def compiled_interval(params: TetherParams, options: OptimalParams) -> Any:
    """The interval function of ``options`` (with ``options.jit``, compiled to C with its derivatives), built
    once per process: the NLPs of all capture nodes map this one function, so the compiler runs once."""
    key = (params, options.decision_steps, options.substeps, options.tension_share, options.jit)
    if key not in _INTERVALS:
        interval = interval_function(params, options.decision_steps, options.substeps, options.tension_share)
        if options.jit:
            if shutil.which(JIT_COMPILER) is None:
                raise RuntimeError(
                    f"OptimalParams(jit=True) compiles the solver's model with {JIT_COMPILER}, which is not on PATH: "
                    "install it, or set jit=False (tether-rl optimal --no-jit), 5-8x slower"
                )
            ca = import_casadi()
            inputs = interval.sx_in()
            interval = ca.Function(
                interval.name(), inputs, interval.call(inputs), interval.name_in(), interval.name_out(),
                {**JIT_OPTIONS, "der_options": dict(JIT_OPTIONS)},
            )  # fmt: skip
        _INTERVALS[key] = interval
    return _INTERVALS[key]


class CaptureProblem:
    """The capture NLP with capture node ``capture_node`` (and the hold window after it).

    Built once per size (its interval function once per process: :func:`compiled_interval`); :meth:`solve`
    takes the initial state and a warm start.
    """

    def __init__(self, params: TetherParams, options: OptimalParams, capture_node: int) -> None:
        ca = import_casadi()
        self.params = params
        self.options = options
        self.scale = StateScale.of(params)
        self.steps = options.decision_steps
        self.interval_s = self.steps * params.control_interval
        if capture_node < 1:
            raise ValueError(f"capture_node must be >= 1, got {capture_node}")
        self.capture_node = capture_node
        self.hold_nodes = hold_nodes(params, options)
        self.n_intervals = capture_node + self.hold_nodes
        self.n_path = 2 * self.steps * options.substeps + 1
        started = time.perf_counter()
        self.solver = self._build(ca)
        self.build_time_s = time.perf_counter() - started

    def _build(self, ca: Any) -> Any:
        n = self.n_intervals
        interval = compiled_interval(self.params, self.options)
        mapped = interval.map(n, "thread", self.options.threads) if self.options.threads > 1 else interval.map(n)
        z = ca.MX.sym("Z", 6, n + 1)
        u = ca.MX.sym("U", 2, n)
        s = ca.MX.sym("s")
        z_end, path = mapped(z[:, :n], u)
        nodes = z[:, 1:]
        roll = (OBS_ANGLE_SCALE / self.params.capture_roll_amplitude) ** 2 * (nodes[2, :] ** 2 + nodes[3, :] ** 2)
        pitch = (OBS_ANGLE_SCALE / self.params.capture_pitch_amplitude) ** 2 * (nodes[0, :] ** 2 + nodes[1, :] ** 2)
        length = (OBS_LENGTH_SCALE / self.params.capture_length_error) ** 2 * nodes[LENGTH_ROW, :] ** 2
        measures = ca.vertcat(roll, pitch, length) - s
        g = ca.vertcat(ca.vec(z_end - nodes), ca.vec(path), ca.vec(measures))
        objective = s + self.options.complementarity_weight * ca.sum2(u[0, :] * u[1, :])
        x = ca.vertcat(ca.vec(z), ca.vec(u), s)
        self.n_x = x.shape[0]
        self.n_g = g.shape[0]
        ipopt = {
            "max_cpu_time": float(self.options.max_solve_time_s),
            "max_iter": int(self.options.max_iterations),
            "tol": float(self.options.tolerance),
            "constr_viol_tol": float(self.options.constraint_tolerance),
            "acceptable_tol": 1e-4,
            "acceptable_constr_viol_tol": float(self.options.constraint_tolerance),
            "acceptable_iter": 10,
            "mu_strategy": "adaptive",
            "print_level": 0,
            "sb": "yes",
        }
        opts: dict[str, Any] = {"ipopt": ipopt, "print_time": False, "error_on_fail": False}
        return ca.nlpsol("capture", "ipopt", {"x": x, "f": objective, "g": g}, opts)

    # -- layout -------------------------------------------------------------------------------

    def split(self, x: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
        """(Z (6, N + 1), U (2, N), s) of a flat decision vector (CasADi's column-major ``vec``)."""
        n = self.n_intervals
        nz = 6 * (n + 1)
        z = x[:nz].reshape(n + 1, 6).T
        u = x[nz : nz + 2 * n].reshape(n, 2).T
        return z, u, float(x[-1])

    def join(self, z: npt.NDArray[np.float64], u: npt.NDArray[np.float64], s: float) -> npt.NDArray[np.float64]:
        return np.concatenate([z.T.reshape(-1), u.T.reshape(-1), [s]])

    def bounds(self, z0: npt.NDArray[np.float64], limits_only: bool = False) -> dict[str, npt.NDArray[np.float64]]:
        """lbx, ubx, lbg, ubg for the initial scaled state ``z0``.

        ``limits_only``: without the capture (no hold, no rest at the capture node, no bounds on the
        measures): only the env's limits from ``z0`` over the horizon, to tell an infeasible start apart
        from a capture node that is too early.
        """
        n, p, o = self.n_intervals, self.params, self.options
        capture_node = self.capture_node
        z_lo = np.full((6, n + 1), -np.inf)
        z_hi = np.full((6, n + 1), np.inf)
        angle = p.angle_limit / OBS_ANGLE_SCALE
        z_lo[[0, 2], :], z_hi[[0, 2], :] = -angle, angle
        z_lo[LENGTH_ROW, :] = (p.min_length + o.length_margin - p.nominal_length) / OBS_LENGTH_SCALE
        z_hi[LENGTH_ROW, :] = (p.max_length - o.length_margin - p.nominal_length) / OBS_LENGTH_SCALE
        z_lo[:, 0] = z_hi[:, 0] = z0
        u_lo = np.zeros((2, n))
        u_hi = np.ones((2, n))
        if not limits_only:
            z_lo[RATE_ROW, capture_node] = z_hi[RATE_ROW, capture_node] = 0.0
            u_hi[:, capture_node:] = 0.0
        lbx = self.join(z_lo, u_lo, self.slack_floor)
        ubx = self.join(z_hi, u_hi, np.inf)
        # Tension rows then length rows of each interval's path output (column-major: interval by interval).
        n_sub = self.steps * o.substeps
        path_lo = np.empty((self.n_path, n))
        path_hi = np.empty((self.n_path, n))
        path_lo[: n_sub + 1], path_hi[: n_sub + 1] = o.tension_margin, np.inf
        path_lo[n_sub + 1 :] = z_lo[LENGTH_ROW, 1]
        path_hi[n_sub + 1 :] = z_hi[LENGTH_ROW, 1]
        meas_hi = np.full((3, n), np.inf)
        if not limits_only:
            meas_hi[:, capture_node - 1 :] = 1.0 - o.terminal_margin
        lbg = np.concatenate([np.zeros(6 * n), path_lo.T.reshape(-1), np.full(3 * n, -np.inf)])
        ubg = np.concatenate([np.zeros(6 * n), path_hi.T.reshape(-1), meas_hi.T.reshape(-1)])
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    # -- solving ------------------------------------------------------------------------------

    def solve(
        self,
        z0: npt.NDArray[np.float64],
        z_guess: npt.NDArray[np.float64],
        u_guess: npt.NDArray[np.float64],
        limits_only: bool = False,
    ) -> SolveResult:
        """Best capture margin at the capture node from ``z0`` (``limits_only``: see :meth:`bounds`).

        Warm-started from ``z_guess`` (6, N + 1) scaled states and ``u_guess`` (2, N) shares.
        """
        capture_node = self.capture_node
        if z_guess.shape != (6, self.n_intervals + 1) or u_guess.shape != (2, self.n_intervals):
            raise ValueError(f"warm start must have shapes (6, {self.n_intervals + 1}) and (2, {self.n_intervals})")
        b = self.bounds(z0, limits_only)
        u_start = np.clip(u_guess, 0.0, 1.0).copy()
        u_start[:, capture_node:] = 0.0
        z_start = z_guess.copy()
        z_start[:, 0] = z0
        x0 = self.join(z_start, u_start, 0.0)
        x0[-1] = self._slack_guess(z_start, capture_node)
        x0 = np.clip(x0, b["lbx"], b["ubx"])
        started = time.perf_counter()
        out = self.solver(x0=x0, **b)
        elapsed = time.perf_counter() - started
        stats = self.solver.stats()
        x = np.asarray(out["x"]).ravel()
        g = np.asarray(out["g"]).ravel()
        violation = float(max(np.max(np.maximum(b["lbg"] - g, 0.0)), np.max(np.maximum(g - b["ubg"], 0.0)), 0.0))
        z, u, s = self.split(x)
        status = str(stats.get("return_status", "unknown"))
        converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        return SolveResult(
            capture_node=capture_node,
            slack=s,
            status=status,
            converged=converged,
            iterations=int(stats.get("iter_count", 0)),
            solve_time_s=elapsed,
            z=z,
            u=u,
            constraint_violation=violation,
            lam_x=np.asarray(out["lam_x"]).ravel(),
            lam_g=np.asarray(out["lam_g"]).ravel(),
        )

    def _slack_guess(self, z: npt.NDArray[np.float64], capture_node: int) -> float:
        p = self.params
        nodes = z[:, capture_node:]
        roll = (OBS_ANGLE_SCALE / p.capture_roll_amplitude) ** 2 * (nodes[2] ** 2 + nodes[3] ** 2)
        pitch = (OBS_ANGLE_SCALE / p.capture_pitch_amplitude) ** 2 * (nodes[0] ** 2 + nodes[1] ** 2)
        length = (OBS_LENGTH_SCALE / p.capture_length_error) ** 2 * nodes[LENGTH_ROW] ** 2
        worst = float(np.max(np.concatenate([roll, pitch, length])))
        return max(self.slack_floor, worst - (1.0 - self.options.terminal_margin))

    @property
    def slack_floor(self) -> float:
        """The slack's lower bound: the capture measures may not be asked below ``MEASURE_FLOOR``."""
        return MEASURE_FLOOR - (1.0 - self.options.terminal_margin)

    def log_measure(self, slack: float) -> float:
        """``log`` of the worst capture measure over its bound (with the margin): <= 0 where feasible."""
        bound = 1.0 - self.options.terminal_margin
        return math.log(max(bound + slack, 1e-12) / bound)
