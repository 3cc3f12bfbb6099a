"""The benchmark's cost per decision: each policy timed alone in one env, on the benchmark's first episodes.

The measurement itself is :mod:`agents.decision_cost`; this module says what a decision of each kind of
policy does (recorded with its times) and times the MPC (:class:`baselines.optimal.MPCPolicy`), which the
benchmark does not run, on a few decisions of episode 0.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from agents.decision_cost import DecisionCost, cost_of, decision_times, estimator_part, measure_decision_cost
from agents.learning.policies import BaselinePolicy, LearnedPolicy
from agents.sensing import Sensing
from tether_env import Scenario, TetherParams

MPC_WARMUP_DECISIONS = 1
"""The MPC's untimed first decision: it builds the CasADi problems of the first capture-node sizes."""


def torch_threads() -> int | None:
    """Torch's thread count, where torch is loaded (the networks' forward pass runs on it)."""
    torch = sys.modules.get("torch")
    return int(torch.get_num_threads()) if torch is not None else None


def timed_parts(policy: Any) -> list[str]:
    """What one timed decision of ``policy`` does, in words (the estimator is added by the measurement)."""
    if isinstance(policy, LearnedPolicy):
        parts = [
            "predict on one observation: the interface's features, the network's deterministic action (torch, "
            f"{torch_threads()} thread(s), no grad) and the target-length command"
        ]
        if policy.interface.accel_step_limit > 0.0:
            parts.append("the interface's step limit (its memory carried in predict's state)")
        if policy.finisher is not None:
            parts.append("the yo-yo finisher: the hand-over check and the capped law's action, at every decision")
        return parts
    if isinstance(policy, BaselinePolicy):
        return [f"predict on one observation: the {policy.name} law, with what it keeps between decisions"]
    return ["predict on one observation"]


def policy_costs(
    loaded: dict[str, Any],
    *,
    episodes: int,
    seed: int,
    scenario: Scenario,
    params: TetherParams,
    sensing: Sensing,
    done: Callable[[str, DecisionCost], None],
) -> None:
    """Time every decision of the first ``episodes`` benchmark episodes of each policy; ``done(label, cost)``
    after each (so that a Ctrl-C keeps the finished ones)."""
    for label, policy in loaded.items():
        cost = measure_decision_cost(
            policy, seed=seed, scenario=scenario, params=params, sensing=sensing, episodes=episodes,
            includes=timed_parts(policy),
        )  # fmt: skip
        done(label, cost)


def mpc_cost(
    decisions: int, *, seed: int, scenario: Scenario, params: TetherParams, sensing: Sensing
) -> dict[str, Any]:
    """The first ``decisions`` decisions of episode 0 by the MPC re-solving at every decision, after one
    untimed decision; their statistics (:meth:`DecisionCost.to_dict`), each time (s), the solves' count and
    statuses."""
    from baselines.optimal import MPCPolicy, OptimalParams

    policy = MPCPolicy(params, OptimalParams(), replan_every_s=params.control_interval)
    includes = [
        "a whole minimum-time search (baselines.optimal.solve_min_time, CasADi and IPOPT) from the observed state "
        "at every decision (replan_every_s = one control interval), warm-started from the rest of its last plan; "
        "the first timed decision starts cold from episode 0's reset",
    ]
    if sensing.measured:
        includes.append(estimator_part(sensing))
    times = decision_times(
        policy, seed=seed, scenario=scenario, params=params, sensing=sensing, episodes=1, decisions=decisions,
        warmup=MPC_WARMUP_DECISIONS,
    )  # fmt: skip
    cost = cost_of(times, MPC_WARMUP_DECISIONS, 1, includes)
    solved = policy.solutions[MPC_WARMUP_DECISIONS:]
    return {
        **cost.to_dict(),
        "decision_times_s": [round(t, 3) for t in times],
        "replan_every_s": params.control_interval,
        "solves": len(solved),
        "solve_statuses": [s.status for s in solved],
    }
