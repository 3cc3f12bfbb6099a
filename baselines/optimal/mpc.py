"""The minimum-time solution as a policy: re-solved from the current state every ``replan_every_s``."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.optimal.options import OptimalParams
from baselines.optimal.solver import OptimalSolution, solve_min_time
from baselines.policy import Acted, Observations, SB3Policy, Starts
from tether_env import TetherParams, observation_to_state
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude


class MPCPolicy(SB3Policy):
    """Model-predictive control with the minimum-time capture problem, for one env.

    ``predict(obs, state=None, episode_start=None, deterministic=True)`` (SB3's
    interface, a single observation (6,) or a batch of one (1, 6)) re-solves
    from the observed state every ``replan_every_s`` seconds of episode time
    (and at an episode start), and acts from the latest plan in between; after
    the plan's last action, or when no solve succeeded, it holds (action 0).
    Each re-solve starts from what is left of the current plan (its capture
    time is then the search's first guess); once the plan is done and the
    observed state is inside the capture bounds it holds without solving.
    The observation is float32, so the state it solves from is rounded to
    about 1e-7 of each scale; the replanning corrects that.  ``decision_times_s``
    records the wall-clock cost of every re-solve.
    """

    def __init__(
        self,
        params: TetherParams | None = None,
        options: OptimalParams | None = None,
        replan_every_s: float = 1800.0,
    ) -> None:
        self.params = params if params is not None else TetherParams()
        self.options = options if options is not None else OptimalParams()
        if not replan_every_s >= self.params.control_interval:
            raise ValueError(f"replan_every_s must be at least one control interval, got {replan_every_s!r}")
        self.replan_steps = round(replan_every_s / self.params.control_interval)
        self.plan = np.zeros(0)
        self.step = 0
        self.plan_start = 0
        self.solved_at = 0
        self.decision_times_s: list[float] = []
        self.solutions: list[OptimalSolution] = []

    observation_dtype = np.float64

    def act(self, observation: Observations, state: Any, episode_start: Starts, deterministic: bool) -> Acted:
        if observation.shape[0] != 1:
            raise ValueError(
                f"MPCPolicy acts on one env: observation must have shape (6,) or (1, 6), got {observation.shape}"
            )
        obs = observation.reshape(6)
        if episode_start is not None and bool(episode_start[0]):
            self.step = 0
            self.plan = np.zeros(0)
            self.plan_start = 0
            self.solved_at = 0
        due = self.step - self.solved_at >= self.replan_steps
        if self.step == 0 or (due and not self._holding(obs)):
            self._replan(obs)
        offset = self.step - self.plan_start
        action = float(self.plan[offset]) if offset < self.plan.size else 0.0
        self.step += 1
        return np.array([action], dtype=np.float32), state

    def _holding(self, obs: npt.NDArray[np.float64]) -> bool:
        """The plan is done and the observed state is captured: nothing to solve."""
        if self.step - self.plan_start < self.plan.size:
            return False
        p = self.params
        s = observation_to_state(obs, p)
        return bool(
            roll_amplitude(s.phi, s.phi_dot, p.orbit_rate) <= p.capture_roll_amplitude
            and pitch_amplitude(s.theta, s.theta_dot, p.orbit_rate) <= p.capture_pitch_amplitude
            and abs(s.length - p.nominal_length) <= p.capture_length_error
        )

    def _replan(self, obs: npt.NDArray[np.float64]) -> None:
        physical = np.asarray(observation_to_state(obs, self.params), dtype=np.float64)
        offset = self.step - self.plan_start
        remaining = self.plan[offset:] if offset < self.plan.size else None
        started = time.perf_counter()
        self.solved_at = self.step
        solution = solve_min_time(physical, self.params, warm_start_actions=remaining, options=self.options)
        self.decision_times_s.append(time.perf_counter() - started)
        self.solutions.append(solution)
        if solution.success:
            self.plan = solution.actions
            self.plan_start = self.step
        elif self.step - self.plan_start >= self.plan.size:
            self.plan = np.zeros(0)
            self.plan_start = self.step
