"""Agents on the elastic tether: config overrides, models on another tether model, the hybrid's finish."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from agents.evaluation import evaluate_policy
from agents.learning.config import TrainConfig, env_params
from agents.learning.hybrid import HandoverObjective, YoYoFinisher, finish_with_yoyo, handover_due
from agents.learning.policies import load_policy
from baselines import YoYoPolicy, new_memory
from tether_env import RewardConfig, TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface

ELASTIC = TetherParams(tether_model="elastic")


def test_config_env_overrides_take_the_tether_model() -> None:
    config = TrainConfig.from_dict({"env": {"tether_model": "elastic", "reel_jerk_limit": "4e-4"}})
    params = config.params()
    assert params.is_elastic and params.reel_jerk_limit == 4e-4
    with pytest.raises(ValueError, match="tether_model must be one of"):
        TrainConfig.from_dict({"env": {"tether_model": "springy"}})
    with pytest.raises(ValueError, match=r"env\.tether_model must be a string"):
        env_params({"tether_model": 1.0})


def test_shipped_model_runs_on_the_elastic_tether_with_a_note() -> None:
    policy = load_policy("ppo", ELASTIC)
    assert policy.notes == ["tether_model='rigid' (this env: 'elastic')"]


def test_a_model_record_without_the_tether_fields_was_trained_rigid(tmp_path: Path, smoke_model: Path) -> None:
    model = tmp_path / "m"
    shutil.copytree(smoke_model, model)
    meta = json.loads((model / "model.json").read_text())
    for name in ("tether_model", "axial_stiffness", "axial_damping_ratio", "reel_jerk_limit"):
        meta["env_params"].pop(name)
    (model / "model.json").write_text(json.dumps(meta))
    assert load_policy(model, TetherParams(horizon_orbits=0.5)).notes == []
    notes = load_policy(model, TetherParams(horizon_orbits=0.5, tether_model="elastic", reel_jerk_limit=1e-3)).notes
    assert notes == ["tether_model='rigid' (this env: 'elastic')", "reel_jerk_limit=0.0 (this env: 0.001)"]


class ScriptedHybrid:
    """A stand-in agent (the limited yo-yo law with 900/1,100 m strokes, capped) finished by the law."""

    def __init__(self, params: TetherParams) -> None:
        self.interface = AgentInterface(params)
        self.agent = YoYoPolicy(params, lower_length=900.0, upper_length=1100.0)
        self.finisher = YoYoFinisher(self.interface)

    def predict(
        self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        action, _ = self.agent.predict(obs, episode_start=episode_start)
        cap = self.interface.deployment_cap(obs).reshape(-1, 1)
        command = np.minimum(np.asarray(action, dtype=np.float64).reshape(-1, 1), cap)
        return self.finisher.combine(obs, command, episode_start).astype(np.float32), state


@pytest.mark.parametrize("jerk", [0.0, 4.45e-4], ids=["steps", "slew"])
def test_simulated_finish_equals_the_hybrid_stepped_in_the_elastic_env(jerk: float) -> None:
    params = TetherParams(tether_model="elastic", reel_jerk_limit=jerk)
    n, seed = 4, 321
    dt_orbits = params.control_interval / params.orbit_period
    result = evaluate_policy(ScriptedHybrid(params), n_episodes=n, seed=seed, params=params)
    env = TetherLibrationVectorEnv(num_envs=n, params=params)
    obs, _ = env.reset(seed=seed)
    hybrid = ScriptedHybrid(params)
    start = np.ones(n, dtype=np.bool_)
    hand_step = np.where(handover_due(obs, params), 0, -1)
    hand_state, hand_obs, hand_reel = np.column_stack(env.state), obs.copy(), env.reel_accel
    hand_fmem, hand_imem = new_memory(n)  # a hand-over at the start: a law that saw nothing yet
    running = np.ones(n, dtype=np.bool_)
    for k in range(1, env.max_episode_steps + 1):
        action, _ = hybrid.predict(obs, episode_start=start)
        start[:] = False
        fmem, imem = hybrid.finisher.law.reel_memory()  # what the law knows of the reel after this step
        obs, _, terminated, truncated, _ = env.step(action)
        new = running & (hand_step < 0) & ~terminated & handover_due(obs, params)
        hand_step[new] = k
        hand_state[new] = np.column_stack(env.state)[new]
        hand_obs[new] = obs[new]
        hand_reel[new] = env.reel_accel[new]
        hand_fmem[new], hand_imem[new] = fmem[new], imem[new]
        running &= ~(terminated | truncated)
        if not (running & (hand_step < 0)).any():
            break
    assert np.all(hand_step >= 0) and hand_state.shape == (n, 8)
    steps_left = env.max_episode_steps - hand_step
    last_outside, terminated_at = finish_with_yoyo(
        hand_state, hand_obs, steps_left, hybrid.interface, hand_reel, (hand_fmem, hand_imem)
    )
    captures = [e.capture_time_orbits for e in result.episodes]
    assert sum(c is not None for c in captures) >= n - 1
    assert result.summary()["tension_violations"] == 0
    for i, capture in enumerate(captures):
        if capture is None:
            continue
        assert terminated_at[i] == 0
        assert capture == pytest.approx((hand_step[i] + last_outside[i] + 1) * dt_orbits, abs=1e-12)


# A start just above the hand-over barrier (benchmark episode 523, where the step-limited agent handed
# over after six steps of a retraction built up 2.1e-4 m/s^2 a step), and commands like the agent's.
NEAR_BARRIER = {"theta": 0.005463, "theta_dot": -9.2556e-05, "phi": -0.0097799, "phi_dot": 4.174e-06,
                "length": 1056.3796, "length_dot": 0.0}  # fmt: skip
AGENT_COMMANDS = [-0.0021, -0.0042, -0.0063, -0.0081, -0.0081, -0.0081]
INITIAL = {"initial_state": {k: np.array([v]) for k, v in NEAR_BARRIER.items()}}


def test_the_hybrid_hands_the_law_the_moving_reel() -> None:
    """The law takes over an accelerating reel: the acting hybrid stays taut, the simulated finish from
    the reel memory it followed agrees with it, and a law that forgot the reel goes slack (the one slack
    episode of the step-limited ppo_elastic before the law followed the reel)."""
    interface = AgentInterface(ELASTIC)
    finisher = YoYoFinisher(interface)
    env = TetherLibrationVectorEnv(1, params=ELASTIC)
    obs, _ = env.reset(options=INITIAL)
    start, k, memory = np.ones(1, dtype=np.bool_), 0, finisher.law.reel_memory()
    while not handover_due(obs, ELASTIC)[0]:
        command = finisher.combine(obs, np.array([[AGENT_COMMANDS[k]]]), start)
        start[:] = False
        memory = finisher.law.reel_memory()
        obs, *_ = env.step(command)
        k += 1
    assert k == len(AGENT_COMMANDS)
    hand_state, hand_obs, hand_reel = np.column_stack(env.state), obs.copy(), env.reel_accel.copy()
    lowest, outside = np.inf, 0
    for step in range(1, 201):
        obs, _, terminated, _, info = env.step(finisher.combine(obs, np.zeros((1, 1)), start))
        lowest = min(lowest, float(info["tension"][0]))
        outside = outside if info["captured"][0] else step
        assert not terminated[0]
    assert lowest > 0.0
    left = np.array([200])
    last_outside, terminated_at = finish_with_yoyo(hand_state, hand_obs, left, interface, hand_reel, memory)
    assert terminated_at[0] == 0 and last_outside[0] == outside
    _, forgot = finish_with_yoyo(hand_state, hand_obs, left, interface, hand_reel)
    assert forgot[0] == 1  # slack in the law's first step


def test_the_objective_follows_the_reel_into_the_simulated_finish() -> None:
    interface = AgentInterface(ELASTIC)
    venv = TetherLibrationVectorEnv(1, params=ELASTIC, autoreset_mode=AutoresetMode.SAME_STEP)
    capture_time = RewardConfig(objective="capture_time", termination_penalty=12.0)
    objective = HandoverObjective(venv, interface, gamma=0.999, objective=capture_time)
    objective.reset(options=INITIAL)
    handovers = []
    for command in AGENT_COMMANDS:
        _, _, _, _, info = objective.step(np.array([[command]]))
        handovers.append(bool(info["handover"][0]))
    assert handovers == [False] * 5 + [True]
    # The finish from there captured without a termination: a tail of the capture time, no penalty.
    horizon = ELASTIC.max_episode_steps * ELASTIC.control_interval / ELASTIC.orbit_period
    assert -horizon < info["tail_reward"][0] < 0.0
