"""Optimal-control reference: the minimum-time capture of one initial state on the env's own model.

``solve_min_time(initial_state, params, warm_start_actions=None, options=OptimalParams())``
returns an :class:`OptimalSolution` whose actions, replayed open-loop in the env
(:func:`replay`), reach the capture bounds at the reported time.  :class:`MPCPolicy`
re-solves it from the current state as a policy.  Needs CasADi (``pip install
'tether-rl[optimal]'``); importing this package does not, the solver raises an
ImportError naming the extra.
"""

from __future__ import annotations

from baselines.optimal.mpc import MPCPolicy
from baselines.optimal.options import OptimalParams
from baselines.optimal.rollout import Rollout, replay, rollout
from baselines.optimal.solver import OptimalSolution, solve_min_time

__all__ = ["MPCPolicy", "OptimalParams", "OptimalSolution", "Rollout", "replay", "rollout", "solve_min_time"]
