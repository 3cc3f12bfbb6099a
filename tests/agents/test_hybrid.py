"""The "yoyo_finish" hybrid: hand-over detection, the simulated finish, the training adapter."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from agents.evaluation import evaluate_policy
from agents.learning.hybrid import HandoverObjective, YoYoFinisher, finish_with_yoyo, handover_due, handover_threshold
from agents.learning.sb3_adapter import SB3VecEnvAdapter
from baselines import YoYoPolicy
from tether_env import RewardConfig, TetherLibrationVectorEnv, TetherParams, observation_to_state
from tether_env.envs.interface import AgentInterface
from tether_env.physics.rigid import STATE_FIELDS, roll_amplitude

PARAMS = TetherParams()
INTERFACE = AgentInterface(PARAMS)
DT_ORBITS = PARAMS.control_interval / PARAMS.orbit_period
GAMMA = 0.999


def objective_env(n: int, roll_cost: float = 0.0, termination_penalty: float = 12.0) -> SB3VecEnvAdapter:
    """The hybrid's learning problem without the interface (the tests send env commands)."""
    venv = TetherLibrationVectorEnv(n, autoreset_mode=AutoresetMode.SAME_STEP)
    objective = RewardConfig(objective="capture_time", roll_cost=roll_cost, termination_penalty=termination_penalty)
    return SB3VecEnvAdapter(HandoverObjective(venv, INTERFACE, GAMMA, objective))


class ScriptedHybrid:
    """A stand-in agent (the yo-yo law with 900/1,100 m strokes, capped) finished by the law."""

    def __init__(self, params: TetherParams = PARAMS) -> None:
        self.params = params
        self.agent = YoYoPolicy(params, lower_length=900.0, upper_length=1100.0)
        self.finisher = YoYoFinisher(AgentInterface(params))

    def agent_command(self, obs: np.ndarray, episode_start: np.ndarray | None) -> np.ndarray:
        action, _ = self.agent.predict(obs, episode_start=episode_start)
        cap = INTERFACE.deployment_cap(obs).reshape(-1, 1)
        return np.minimum(np.asarray(action, dtype=np.float64).reshape(-1, 1), cap)

    def predict(
        self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        command = self.agent_command(obs, episode_start)
        return self.finisher.combine(obs, command, episode_start).astype(np.float32), state


def test_handover_due_is_the_roll_barrier() -> None:
    rng = np.random.default_rng(0)
    obs = rng.normal(scale=0.06, size=(2000, 6)).astype(np.float32)
    state = observation_to_state(obs, PARAMS)
    amplitude = roll_amplitude(state.phi, state.phi_dot, PARAMS.orbit_rate)
    due = handover_due(obs, PARAMS)
    assert handover_threshold() == 0.01
    assert due.any() and not due.all()
    clear = np.abs(amplitude - 0.01) > 1e-9
    assert np.array_equal(due[clear], amplitude[clear] <= 0.01)
    # The law itself no longer pumps roll there: from rest at 1,000 m it commands nothing.
    obs_rest = obs[due].copy()
    obs_rest[:, 4:] = 0.0
    obs_rest[:, :2] = 0.0
    action, _ = YoYoPolicy(PARAMS).predict(obs_rest)
    assert np.all(np.asarray(action) == 0.0)


def test_simulated_finish_equals_the_hybrid_stepped_in_the_env() -> None:
    n, seed = 16, 321
    result = evaluate_policy(ScriptedHybrid(), n_episodes=n, seed=seed)
    # Step the same hybrid, record each hand-over, then simulate the finish from there.
    env = TetherLibrationVectorEnv(num_envs=n)
    obs, _ = env.reset(seed=seed)
    hybrid = ScriptedHybrid()
    start = np.ones(n, dtype=np.bool_)
    hand_step = np.where(handover_due(obs, PARAMS), 0, -1)
    hand_state = np.column_stack(env.state)
    hand_obs = obs.copy()
    running = np.ones(n, dtype=np.bool_)
    for k in range(1, env.max_episode_steps + 1):
        action, _ = hybrid.predict(obs, episode_start=start)
        start[:] = False
        obs, _, terminated, truncated, _ = env.step(action)
        new = running & (hand_step < 0) & ~terminated & handover_due(obs, PARAMS)
        hand_step[new] = k
        hand_state[new] = np.column_stack(env.state)[new]
        hand_obs[new] = obs[new]
        running &= ~(terminated | truncated)
        if not (running & (hand_step < 0)).any():
            break
    assert np.all(hand_step >= 0)
    last_outside, terminated_at = finish_with_yoyo(hand_state, hand_obs, env.max_episode_steps - hand_step, INTERFACE)
    captures = [e.capture_time_orbits for e in result.episodes]
    assert sum(c is not None for c in captures) >= n - 1
    for i, capture in enumerate(captures):
        if capture is None:
            continue
        assert terminated_at[i] == 0
        assert capture == pytest.approx((hand_step[i] + last_outside[i] + 1) * DT_ORBITS, abs=1e-12)


def test_simulated_finish_reports_a_termination() -> None:
    # Running out at 5 m/s, 9 m short of the upper stop: the brake (0.1 m/s^2) cannot stop it.
    state = np.array([[0.0, 0.0, 0.0, 0.0, 1491.0, 5.0], [0.0, 0.0, 0.0, 0.0, 1000.0, 0.0]])
    env = TetherLibrationVectorEnv(num_envs=2)
    obs, _ = env.reset(options={"initial_state": dict(zip(STATE_FIELDS, state.T, strict=True))})
    last_outside, terminated_at = finish_with_yoyo(np.column_stack(env.state), obs, np.array([100, 100]), INTERFACE)
    assert terminated_at[0] >= 1 and last_outside[0] == terminated_at[0]
    # At rest on the nominal length the bounds hold from the start.
    assert terminated_at[1] == 0 and last_outside[1] == 0
    # Zero steps left: nothing runs.
    lo, ta = finish_with_yoyo(np.column_stack(env.state), obs, np.array([0, 0]), INTERFACE)
    assert list(lo) == [0, 0] and list(ta) == [0, 0]


def test_objective_ends_the_agent_episode_at_the_handover() -> None:
    n, seed = 8, 77
    adapter = objective_env(n)
    assert adapter.observation_space.shape == (6,)
    adapter.seed(seed)
    obs = adapter.reset()
    assert not handover_due(obs, PARAMS).any()
    reference = evaluate_policy(ScriptedHybrid(), n_episodes=n, seed=seed)
    hybrid = ScriptedHybrid()
    start = np.ones(n, dtype=np.bool_)
    first_objective: dict[int, float] = {}
    discounted_return = np.zeros(n)
    for k in range(PARAMS.max_episode_steps):
        command = hybrid.agent_command(obs, start)
        start[:] = False
        obs, reward, dones, infos = adapter.step(command)
        discounted_return += np.where([i in first_objective for i in range(n)], 0.0, GAMMA**k * reward)
        for i in np.flatnonzero(dones):
            info = infos[i]
            assert "terminal_observation" in info
            if info["handover"] and i not in first_objective:
                assert not info["TimeLimit.truncated"]
                # The discounted return is that of paying one step's cost through the whole
                # capture time: -dt (1 - gamma^T) / (1 - gamma), T = agent steps + finish steps.
                total_steps = (k + 1) + round(-info["tail_reward"] / DT_ORBITS)
                expected = -DT_ORBITS * (1 - GAMMA**total_steps) / (1 - GAMMA)
                assert discounted_return[i] == pytest.approx(expected, rel=1e-4)
                first_objective[int(i)] = -(k + 1) * DT_ORBITS + info["tail_reward"]
            start[i] = True
        # New episodes never start at the barrier (the law alone would fly them).
        assert not handover_due(obs[dones], PARAMS).any()
        if len(first_objective) == n:
            break
    assert len(first_objective) == n
    # The objective is minus the capture time (less one step) of the same episode run whole.
    for i, episode in enumerate(reference.episodes):
        assert episode.capture_time_orbits is not None
        assert first_objective[i] == pytest.approx(-(episode.capture_time_orbits - DT_ORBITS), rel=1e-5)


def test_termination_costs_the_horizon_and_the_penalty() -> None:
    adapter = objective_env(2, termination_penalty=5.0)
    adapter.seed(3)
    adapter.reset()
    horizon = PARAMS.max_episode_steps
    for k in range(1, 200):
        _, reward, dones, infos = adapter.step(np.full((2, 1), -1.0))  # full brake: reaches the lower stop
        if dones[0]:
            assert not infos[0]["handover"] and not infos[0]["TimeLimit.truncated"]
            lost = horizon - k + 1  # this step and every remaining one, paid discounted
            assert reward[0] == pytest.approx(-DT_ORBITS * (1 - GAMMA**lost) / (1 - GAMMA) - 5.0, rel=1e-5)
            break
        assert reward[0] == pytest.approx(-DT_ORBITS)
    else:
        pytest.fail("full brake never ended the episode")


def test_hybrid_model_saves_loads_and_hands_over(tmp_path: Path) -> None:
    from agents.learning.config import TrainConfig
    from agents.learning.policies import LearnedPolicy, load_policy
    from agents.learning.training import train

    params = TetherParams(horizon_orbits=0.5)
    config = TrainConfig(
        total_timesteps=1024, n_envs=4, n_steps=128, batch_size=256, n_epochs=1, eval_every=0,
        checkpoint_every=0, env={"horizon_orbits": 0.5},
    )  # fmt: skip
    result = train(config, tmp_path / "run", progress=False)
    loaded = load_policy(result.model_dir, params)
    assert isinstance(loaded, LearnedPolicy) and loaded.base_policy == "yoyo_finish"
    in_memory = LearnedPolicy(result.model.policy, AgentInterface(params), base_policy="yoyo_finish")  # type: ignore[arg-type]
    a = evaluate_policy(in_memory, n_episodes=3, seed=4, params=params)
    b = evaluate_policy(loaded, n_episodes=3, seed=4, params=params)
    assert [e.to_dict() for e in a.episodes] == [e.to_dict() for e in b.episodes]
    # Below the barrier the command is the capped law's, whatever the network says.
    env = TetherLibrationVectorEnv(num_envs=1, params=params)
    below = {name: 0.0 for name in STATE_FIELDS} | {"phi": 0.005, "theta": 0.05, "length": 1050.0}
    obs, _ = env.reset(options={"initial_state": below})
    action, _ = loaded.predict(obs, episode_start=np.ones(1, dtype=np.bool_))
    law, _ = YoYoPolicy(params).predict(obs)
    expected = np.minimum(np.asarray(law, dtype=np.float64).reshape(-1), AgentInterface(params).deployment_cap(obs))
    assert np.asarray(action).reshape(-1) == pytest.approx(expected)


def test_roll_cost_charges_the_log_roll_amplitude() -> None:
    adapter = objective_env(2, roll_cost=2.0)
    adapter.seed(11)
    adapter.reset()
    _, reward, dones, infos = adapter.step(np.zeros((2, 1)))
    assert not dones.any()
    amplitude = np.array([info["roll_amplitude"] for info in infos])
    expected = -DT_ORBITS * (1.0 + 2.0 * np.log(np.maximum(amplitude / 0.01, 1.0)))
    assert reward == pytest.approx(expected, rel=1e-5)


def test_objective_is_the_env_capture_time_charge() -> None:
    """The hybrid's per-step charge is the capture env's step cost while outside the capture bounds."""
    from tether_env.task.kernel import kernel_params, log_excess_batch

    objective = RewardConfig(objective="capture_time", roll_cost=2.0, pitch_cost=0.5, length_cost=0.25)
    venv = TetherLibrationVectorEnv(3, autoreset_mode=AutoresetMode.SAME_STEP)
    wrapped = HandoverObjective(venv, INTERFACE, GAMMA, objective)
    wrapped.reset(seed=5)
    _, reward, terminated, _, info = wrapped.step(np.zeros((3, 1)))
    assert not terminated.any() and not info["captured"].any()
    kernel = kernel_params(PARAMS, objective)
    log_roll = log_excess_batch(info["roll_amplitude"], kernel.capture_roll, kernel.roll_log_cap)
    log_pitch = log_excess_batch(info["pitch_amplitude"], kernel.capture_pitch, kernel.pitch_log_cap)
    log_length = log_excess_batch(np.abs(info["length_error"]), kernel.capture_length, kernel.length_log_cap)
    env_cost = kernel.step_orbits * (1.0 + 2.0 * log_roll + 0.5 * log_pitch + 0.25 * log_length)
    assert log_pitch.min() > 0.0 and log_length.min() > 0.0
    assert reward == pytest.approx(-env_cost, rel=1e-12)


def test_objective_must_be_capture_time() -> None:
    venv = TetherLibrationVectorEnv(1, autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="capture_time RewardConfig"):
        HandoverObjective(venv, INTERFACE, GAMMA, RewardConfig())
