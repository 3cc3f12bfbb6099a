"""Minimum-time capture: a search over the capture node of the capture NLP.

For a capture node ``c`` the NLP (:mod:`baselines.optimal.problem`) returns
the best capture margin ``s(c)`` reachable there (``s <= 0``: the capture
bounds can be met at node ``c`` and held).  ``s`` falls as ``c`` grows, so the
minimum time is the smallest ``c`` with ``s(c) <= 0``.  ``log(1 - margin + s)``
falls about linearly in ``c``, so the search takes secant steps on it (a
default slope from a single solve, a quarter-bracket safeguard inside a
bracket) until the bracket is one decision interval wide; every solve is
warm-started from its neighbours (the first from a policy's trajectory, by
default the yo-yo law's).  A point with ``s <= 0`` and its constraints met is a
proof of feasibility whatever IPOPT's status; a converged ``s > 0`` is taken as
infeasible (a local solver cannot prove more, so the result is a local
optimum: ``agents.app.optimal.run`` re-solves from any policy that captures
earlier, and the README's "The limit" section says what that found).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.optimal.model import StateScale, env_action, shares_of_action
from baselines.optimal.options import OptimalParams
from baselines.optimal.problem import CaptureProblem, SolveResult, max_capture_node
from baselines.optimal.rollout import check_state, rollout
from baselines.optimal.tracking import tracked_actions
from baselines.yoyo import YoYoPolicy
from tether_env import TetherParams
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude
from tether_env.physics.rigid_integrator import integrate

#: First guess of the capture time: this many orbits per e-fold of the larger libration over its bound, plus
#: the offset (fitted by eye to the first benchmark states: a guess only, the search corrects it).
FIRST_GUESS_ORBITS_PER_EFOLD = 0.42
FIRST_GUESS_OFFSET_ORBITS = 0.04
#: Default fall of log(capture measure) per orbit of capture time, for a step from one solve: 3-8 per orbit
#: on average from a first solve to the minimum time on benchmark states (steepest near it); a guess only.
LOG_MEASURE_SLOPE_PER_ORBIT = 4.0

_PROBLEMS: dict[tuple[TetherParams, OptimalParams, int], CaptureProblem] = {}


def capture_problem(params: TetherParams, options: OptimalParams, capture_node: int) -> CaptureProblem:
    """The NLP with capture node ``capture_node``, built (and compiled) once per size and process."""
    key = (params, options, capture_node)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = CaptureProblem(params, options, capture_node)
    return _PROBLEMS[key]


@dataclass
class OptimalSolution:
    """The minimum-time capture found for one initial state."""

    status: str
    """``"optimal"`` (search closed to one decision interval), ``"search_incomplete"`` (time or
    solve budget ran out with a feasible capture found), ``"not_captured_in_horizon"``,
    ``"infeasible"`` (IPOPT finds the limits themselves cannot be kept from this state),
    ``"time_limit"`` (no feasible capture found before the time limit) or ``"solver_failed"``."""
    success: bool
    """A feasible capture was found (the actions below reach it in the solver's model)."""
    actions: npt.NDArray[np.float64]
    """Normalized env action for each 10-s control step, to be followed by 0: the plan tracked in the env
    (:mod:`baselines.optimal.tracking`), up to the capture step and one step that nulls the length rate."""
    capture_step: int | None
    """Env control steps to the capture node the solver predicts (None without success)."""
    capture_time_orbits: float | None
    """The same in orbits."""
    node_states: npt.NDArray[np.float64]
    """Predicted physical state at every decision node up to the capture node, shape (n + 1, 6)."""
    decision_steps: int
    """Env control steps per decision interval (node ``k`` is ``k * decision_steps`` steps in)."""
    solve_time_s: float
    """Wall-clock time of the whole search, the warm-start rollout included (s)."""
    solve_cpu_s: float
    """CPU time of this process over the same search (s): on a shared machine, the part that is ours."""
    iterations: int
    """IPOPT iterations over all solves."""
    solves: list[dict[str, Any]] = field(default_factory=list)
    """One record per solve: capture node, slack, IPOPT status, iterations, time."""
    plan_actions: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """The solver's own actions up to the capture step, untracked (open-loop unstable: see tracking)."""
    build_time_s: float = 0.0
    """Time spent building (and compiling) the NLP in this call; 0 when it was reused."""
    max_complementarity: float = 0.0
    """Largest product deploy * brake share of the solution (0 for a pure env action)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no arrays but the actions)."""
        return {
            "status": self.status,
            "success": self.success,
            "capture_step": self.capture_step,
            "capture_time_orbits": self.capture_time_orbits,
            "decision_steps": self.decision_steps,
            "solve_time_s": self.solve_time_s,
            "solve_cpu_s": self.solve_cpu_s,
            "iterations": self.iterations,
            "build_time_s": self.build_time_s,
            "max_complementarity": self.max_complementarity,
            "solves": self.solves,
        }


def solve_min_time(
    initial_state: npt.ArrayLike,
    params: TetherParams | None = None,
    warm_start_actions: npt.ArrayLike | None = None,
    options: OptimalParams | None = None,
) -> OptimalSolution:
    """Minimum-time capture from ``initial_state`` (six physical fields) under the env's model and limits.

    ``warm_start_actions``: normalized env actions per 10-s step to start the
    search from (e.g. the hybrid PPO's on this state); by default the yo-yo
    law's actions from the same state.  Raises ValueError for bad input and
    ImportError (naming the ``optimal`` extra) without CasADi.
    """
    params = params if params is not None else TetherParams()
    options = options if options is not None else OptimalParams()
    if not isinstance(params, TetherParams) or not isinstance(options, OptimalParams):
        raise ValueError("params must be a TetherParams and options an OptimalParams")
    state0 = check_state(initial_state)
    started = time.perf_counter()
    cpu_started = time.process_time()
    if state0[5] == 0.0 and rollout(state0, params, actions=np.zeros(0)).capture_step == 0:
        return _already_captured(state0, options, started, cpu_started)
    guess = policy_guess(state0, params, options, warm_start_actions)
    search = _Search(state0, params, options, cpu_started)
    best = search.run(guess)
    return _solution(state0, params, options, search, best, (started, cpu_started))


def _already_captured(
    state0: npt.NDArray[np.float64], options: OptimalParams, started: float, cpu_started: float
) -> OptimalSolution:
    """A start at rest inside the capture bounds that zero control keeps there: captured at step 0."""
    return OptimalSolution(
        status="optimal", success=True, actions=np.zeros(0), capture_step=0, capture_time_orbits=0.0,
        node_states=state0.reshape(1, 6), decision_steps=options.decision_steps,
        solve_time_s=time.perf_counter() - started, solve_cpu_s=time.process_time() - cpu_started, iterations=0,
    )  # fmt: skip


@dataclass
class Guess:
    """A trajectory to warm-start from: physical node states and control shares up to a node."""

    states: npt.NDArray[np.float64]
    """Physical state at nodes 0..j, shape (j + 1, 6)."""
    shares: npt.NDArray[np.float64]
    """(deploy, brake) shares of intervals 0..j-1, shape (2, j)."""
    capture_node: int | None = None
    """The node from which this trajectory is captured (None: it is not)."""

    def extended(self, n_intervals: int, params: TetherParams, steps: int) -> Guess:
        """The first ``n_intervals`` intervals, held (action 0) past this guess's last node."""
        j = self.shares.shape[1]
        if n_intervals <= j:
            return Guess(self.states[: n_intervals + 1], self.shares[:, :n_intervals])
        states = np.empty((n_intervals + 1, 6))
        states[: j + 1] = self.states
        # The hold starts at rest in length, as the capture condition asks (a guess needs no continuity).
        state = self.states[-1].copy().reshape(1, 6)
        state[0, 4] = min(max(state[0, 4], params.min_length + 1.0), params.max_length - 1.0)
        state[0, 5] = 0.0
        duration = steps * params.control_interval
        for k in range(j, n_intervals):
            integrate(state, 0.0, 0.0, params.orbit_rate, duration, params.physics_substep, stop_on_slack=False)
            states[k + 1] = state[0]
        shares = np.zeros((2, n_intervals))
        shares[:, :j] = self.shares
        return Guess(states, shares)


def policy_guess(
    state0: npt.NDArray[np.float64], params: TetherParams, options: OptimalParams, actions: npt.ArrayLike | None
) -> Guess:
    """The trajectory in the env of ``actions`` (then 0), or by default of the yo-yo law, at the decision nodes."""
    k = options.decision_steps
    if actions is None:
        run = rollout(state0, params, policy=YoYoPolicy(params))
    else:
        run = rollout(state0, params, actions=np.asarray(actions, dtype=np.float64).reshape(-1))
    n = run.actions.size // k
    deploy, brake = shares_of_action(run.actions[: n * k])
    shares = np.stack([deploy.reshape(n, k).mean(axis=1), brake.reshape(n, k).mean(axis=1)])
    node = None if run.capture_step is None else max(1, math.ceil(run.capture_step / k))
    return Guess(run.states[: n * k + 1 : k], shares, node)


class _Search:
    """Bracketing search for the smallest feasible capture node.

    ``lo`` is the largest node proven infeasible (a converged solve with a positive slack; 0: capture at the
    start is not asked), ``hi`` the smallest proven feasible.  A solve that stopped unconverged without a
    feasible point proves neither: its node stays open and its slack only steers the next guess.
    """

    def __init__(
        self, state0: npt.NDArray[np.float64], params: TetherParams, options: OptimalParams, cpu_t0: float
    ) -> None:
        self.state0 = state0
        self.params = params
        self.options = options
        self.t0 = cpu_t0
        self.top = max_capture_node(params, options)
        self.results: dict[int, SolveResult] = {}
        """The latest solve at each node."""
        self.history: list[SolveResult] = []
        """Every solve, in order."""
        self.status = ""
        self.build_time_s = 0.0

    def _time_left(self) -> float:
        """CPU seconds left to the search (CPU time: the same on a loaded machine as on an idle one)."""
        return self.options.max_total_time_s - (time.process_time() - self.t0)

    def _solve(self, node: int, guess: Guess) -> SolveResult:
        fresh = (self.params, self.options, node) not in _PROBLEMS
        problem = capture_problem(self.params, self.options, node)
        if fresh:
            self.build_time_s += problem.build_time_s
        start = guess.extended(problem.n_intervals, self.params, self.options.decision_steps)
        z0 = problem.scale.to_scaled(self.state0)
        res = problem.solve(z0, problem.scale.to_scaled(start.states).T, start.shares)
        self.results[node] = res
        self.history.append(res)
        return res

    def _start_infeasible(self, node: int) -> bool:
        """IPOPT finds the env's limits alone (no capture asked) infeasible from the start at this size."""
        problem = capture_problem(self.params, self.options, node)
        res = self.results[node]
        z0 = problem.scale.to_scaled(self.state0)
        check = problem.solve(z0, res.z, res.u, limits_only=True)
        self.history.append(check)
        return check.status == "Infeasible_Problem_Detected"

    def _guess_for(self, node: int, lo: int, hi: int | None, policy: Guess) -> Guess:
        """Warm start: the infeasible solve below ``node`` held on (it is feasible with its own slack there),
        else the feasible one above cut at ``node``, else the latest solve, else the policy's trajectory."""
        if lo in self.results:
            source = self.results[lo]
        elif hi is not None:
            source = self.results[hi]
        elif self.history:
            source = self.history[-1]
        else:
            return policy
        keep = min(source.capture_node, node)
        scale = StateScale.of(self.params)
        return Guess(scale.to_physical(source.z[:, : keep + 1].T), source.u[:, :keep])

    def run(self, policy: Guess) -> SolveResult | None:
        node = self._first_node(policy)
        lo, hi = 0, None
        unproven: set[int] = set()  # nodes taken as infeasible although their solve never converged
        while len(self.history) < self.options.max_searches:
            if self.history and self._time_left() < 0.0:
                self.status = "time_limit"
                break
            res = self._solve(node, self._guess_for(node, lo, hi, policy))
            if not (res.feasible or res.converged or res.status == "Infeasible_Problem_Detected"):
                # Stopped by its iteration or time limit: go on once from where it stopped.
                res = self._solve(node, self._own_point(res))
            if res.feasible:
                hi = node
            elif res.status == "Infeasible_Problem_Detected":
                # The slack absorbs any capture shortfall, so either the start itself is infeasible (a stop or
                # the tension cannot be kept from it) or this node is too early for the rest (nulling a fast
                # retraction at the deployment limit takes minutes): the limits alone tell which.
                if self._start_infeasible(node):
                    self.status = "infeasible"
                    return None
                lo = node
            else:
                lo = node
                if not res.converged:
                    unproven.add(node)
                if hi is None and node >= self.top:
                    self.status = "not_captured_in_horizon" if res.converged else _failure(res)
                    return None
            if hi is not None and hi - lo <= 1:
                self.status = "search_incomplete" if lo in unproven else "optimal"
                break
            node = self._next(lo, hi, res)
        if hi is None:
            self.status = self.status or "time_limit"
            return None
        if self.status != "optimal":
            self.status = "search_incomplete"
        return self.results[hi]

    def _own_point(self, res: SolveResult) -> Guess:
        """The point where a solve stopped, as a warm start of the same size."""
        scale = StateScale.of(self.params)
        return Guess(scale.to_physical(res.z.T), res.u)

    def _first_node(self, policy: Guess) -> int:
        """A first capture node: the decay time of the larger libration at about half an orbit per e-fold."""
        p = self.params
        amp = max(
            float(roll_amplitude(self.state0[2], self.state0[3], p.orbit_rate)) / p.capture_roll_amplitude,
            float(pitch_amplitude(self.state0[0], self.state0[1], p.orbit_rate)) / p.capture_pitch_amplitude,
            1.0,
        )
        orbits = FIRST_GUESS_ORBITS_PER_EFOLD * math.log(amp) + FIRST_GUESS_OFFSET_ORBITS
        node = math.ceil(orbits * p.orbit_period / (self.options.decision_steps * p.control_interval))
        if policy.capture_node is not None:
            node = min(node, policy.capture_node)
        return int(min(self.top, max(1, node)))

    def _next(self, lo: int, hi: int | None, last: SolveResult) -> int:
        """The next capture node inside (lo, hi): the root of the log capture measure, by secant.

        ``log(measure)`` of the optimal slack falls about linearly with the capture node (the libration
        decays about exponentially), so a secant through ``lo`` and ``hi`` (kept a quarter of the bracket
        off its ends), or a step from one solve with the slope of a second on the same side (or
        :data:`LOG_MEASURE_SLOPE_PER_ORBIT`), predicts the smallest feasible node; the node at or above
        the prediction is tried next.
        """
        upper = self.top if hi is None else hi - 1
        if hi is not None and lo in self.results:
            f_lo, f_hi = self._log_measure(self.results[lo]), self._log_measure(self.results[hi])
            usable = self.results[lo].converged and f_lo > f_hi  # an infeasible solve has no meaningful slack
            root = lo + (hi - lo) * f_lo / (f_lo - f_hi) if usable else 0.5 * (lo + hi)
            # A quarter of the bracket off its ends: the slack is unbounded above and floored below, so a
            # secant through a far point can creep (regula falsi's stall).
            root = min(max(root, lo + 0.25 * (hi - lo)), hi - 0.25 * (hi - lo))
        else:
            anchor = self.results[hi] if hi is not None else self.results.get(lo, last)
            if anchor.converged or anchor.feasible:
                root = anchor.capture_node - self._log_measure(anchor) / self._slope(anchor)
            elif anchor.status == "Infeasible_Problem_Detected":  # its slack means nothing: double the time
                root = 2.0 * anchor.capture_node
            else:  # stopped unconverged twice, taken as infeasible: its slack only says how far to step up
                root = anchor.capture_node - max(self._log_measure(anchor), 0.0) / self._slope(anchor)
        return int(min(upper, max(lo + 1, math.ceil(root - 1e-9))))

    def _log_measure(self, res: SolveResult) -> float:
        return capture_problem(self.params, self.options, res.capture_node).log_measure(res.slack)

    def _slope(self, anchor: SolveResult) -> float:
        """d log(measure) / d node near ``anchor``: a secant through the nearest converged solve on the same
        side, else (or where that is flatter than a quarter of it) the default; always negative."""
        nodes_per_orbit = self.params.orbit_period / (self.options.decision_steps * self.params.control_interval)
        default = -LOG_MEASURE_SLOPE_PER_ORBIT / nodes_per_orbit
        node = anchor.capture_node
        same_side = [c for c, r in self.results.items() if c != node and r.converged and r.feasible == anchor.feasible]
        if not same_side:
            return default
        other = min(same_side, key=lambda c: abs(c - node))
        slope = (self._log_measure(anchor) - self._log_measure(self.results[other])) / (node - other)
        return slope if slope < 0.25 * default else default


def _failure(res: SolveResult) -> str:
    if "WallTime" in res.status or "CpuTime" in res.status:
        return "time_limit"
    return "solver_failed"


def _solution(
    state0: npt.NDArray[np.float64],
    params: TetherParams,
    options: OptimalParams,
    search: _Search,
    best: SolveResult | None,
    clocks: tuple[float, float],
) -> OptimalSolution:
    k = options.decision_steps
    started, cpu_started = clocks
    interval_s = k * params.control_interval
    records = [
        {
            "capture_node": c,
            "capture_time_orbits": c * interval_s / params.orbit_period,
            "slack": r.slack,
            "ipopt_status": r.status,
            "iterations": r.iterations,
            "solve_time_s": r.solve_time_s,
            "constraint_violation": r.constraint_violation,
        }
        for c, r in ((r.capture_node, r) for r in search.history)
    ]
    iterations = sum(r.iterations for r in search.history)
    if best is None:
        return OptimalSolution(
            status=search.status, success=False, actions=np.zeros(0), capture_step=None, capture_time_orbits=None,
            node_states=np.zeros((0, 6)), decision_steps=k, solve_time_s=time.perf_counter() - started,
            solve_cpu_s=time.process_time() - cpu_started, iterations=iterations,
            solves=records, build_time_s=search.build_time_s,
        )  # fmt: skip
    c = best.capture_node
    states = StateScale.of(params).to_physical(best.z[:, : c + 1].T)
    deploy, brake = best.u[0, :c], best.u[1, :c]
    plan = np.repeat(env_action(deploy, brake, states[:c, 4], params), k)
    actions = tracked_actions(state0, params, best.z, best.u, k, options.substeps, c)
    step = c * k
    elapsed = time.perf_counter() - started
    return OptimalSolution(
        status=search.status,
        success=True,
        actions=actions,
        plan_actions=plan,
        capture_step=step,
        capture_time_orbits=step * params.control_interval / params.orbit_period,
        node_states=states,
        decision_steps=k,
        solve_time_s=elapsed,
        solve_cpu_s=time.process_time() - cpu_started,
        iterations=iterations,
        solves=records,
        build_time_s=search.build_time_s,
        max_complementarity=float(np.max(deploy * brake)) if c else 0.0,
    )
