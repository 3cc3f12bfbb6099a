"""The native vector env equals N single envs step for step, autoresets included."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams

ENV_ID = "TetherLibration-v0"
N = 6
PARAMS = TetherParams(horizon_orbits=0.1)  # 65 control steps: truncations happen too
OMEGA = PARAMS.orbit_rate
INFO_KEYS = (
    "tension",
    "length_accel",
    "time",
    "roll_energy",
    "pitch_energy",
    "roll_amplitude",
    "pitch_amplitude",
    "length_error",
    "captured",
    "termination_reason",
)

EQUILIBRIUM = {"theta": 0.0, "theta_dot": 0.0, "phi": 0.0, "phi_dot": 0.0, "length": 1000.0, "length_dot": 0.0}


def mixed_actions(rng: np.random.Generator) -> np.ndarray:
    """Per sub-env: random bang-bang (frequent length stops), full brake (terminates within ~10 steps),
    small deployments (reach the horizon), full deployment (goes slack or reaches the horizon), random."""
    a = np.empty((N, 1), dtype=np.float32)
    a[0, 0] = rng.choice([-1.0, 1.0])
    a[1, 0] = rng.uniform(-1.0, 1.0)
    a[2, 0] = -1.0
    a[3, 0] = rng.uniform(-0.02, 0.2)
    a[4, 0] = 1.0
    a[5, 0] = rng.uniform(-0.3, 1.5)  # beyond +1 too: clipped in both envs alike
    return a


def assert_same_info(vinfo: dict[str, Any], i: int, info: dict[str, Any]) -> None:
    for key in INFO_KEYS:
        assert vinfo["_" + key][i]
        v = vinfo[key][i]
        if key == "tension" and isinstance(v, float | np.floating):
            # at a reset both evaluate Eq. (3) with numpy, the vector env on arrays, which may use
            # SIMD sin/cos that differ from the scalar ones in the last bit
            assert v == pytest.approx(info[key], rel=1e-13, abs=1e-18), key
        else:
            assert v == info[key], key


def make_singles(params: TetherParams = PARAMS) -> list[TetherLibrationEnv]:
    return [TetherLibrationEnv(params=params) for _ in range(N)]


def test_metadata_and_spaces() -> None:
    venv = TetherLibrationVectorEnv(N, params=PARAMS)
    single = TetherLibrationEnv(params=PARAMS)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert venv.single_action_space == single.action_space
    assert venv.single_observation_space == single.observation_space
    assert venv.action_space.shape == (N, 1) and venv.observation_space.shape == (N, 6)
    same = TetherLibrationVectorEnv(N, params=PARAMS, autoreset_mode=AutoresetMode.SAME_STEP)
    assert same.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP  # the instance's choice did not leak


@pytest.mark.parametrize("explicit", [False, True], ids=["seeded", "explicit-initial-states"])
def test_next_step_autoreset_matches_single_envs(explicit: bool) -> None:
    seed = 11
    venv = TetherLibrationVectorEnv(N, params=PARAMS)
    singles = make_singles()
    if explicit:
        rng0 = np.random.default_rng(0)
        spec = {
            "theta": rng0.uniform(-0.1, 0.1, N),
            "theta_dot": rng0.uniform(-0.3, 0.3, N) * OMEGA,
            "phi": rng0.uniform(-0.2, 0.2, N),
            "phi_dot": rng0.uniform(-0.3, 0.3, N) * OMEGA,
            "length": rng0.uniform(900, 1100, N),
            "length_dot": rng0.uniform(-0.2, 0.2, N),
        }
        vobs, vinfo = venv.reset(seed=seed, options={"initial_state": spec})
        firsts = [
            s.reset(seed=seed + i, options={"initial_state": {k: float(v[i]) for k, v in spec.items()}})
            for i, s in enumerate(singles)
        ]
        for i in range(N):
            assert venv.state.theta[i] == spec["theta"][i]
            assert singles[i].state.length == spec["length"][i]
    else:
        vobs, vinfo = venv.reset(seed=seed)
        firsts = [s.reset(seed=seed + i) for i, s in enumerate(singles)]
    for i, (obs, info) in enumerate(firsts):
        np.testing.assert_array_equal(vobs[i], obs)
        assert_same_info(vinfo, i, info)

    rng = np.random.default_rng(99)
    needs_reset = [False] * N
    n_terminated = n_truncated = n_autoreset = 0
    reasons: set[str] = set()
    for _ in range(400):
        actions = mixed_actions(rng)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        assert vobs.dtype == np.float32 and vrew.dtype == np.float64
        assert vterm.dtype == np.bool_ and vtrunc.dtype == np.bool_
        for i, env in enumerate(singles):
            if needs_reset[i]:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
                n_autoreset += 1
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            np.testing.assert_array_equal(vobs[i], obs)
            assert vrew[i] == reward
            assert vterm[i] == terminated and vtrunc[i] == truncated
            assert_same_info(vinfo, i, info)
            np.testing.assert_array_equal(np.array(venv.state)[:, i], np.array(env.state))
            needs_reset[i] = terminated or truncated
            n_terminated += terminated
            n_truncated += truncated
            if terminated:
                reasons.add(info["termination_reason"])
    # the comparison really went through terminations, truncations and autoresets
    assert n_terminated >= 20 and n_truncated >= 5 and n_autoreset >= 25
    assert reasons >= {"length", "tension"}


def test_same_step_autoreset_matches_single_envs() -> None:
    seed = 5
    venv = TetherLibrationVectorEnv(N, params=PARAMS, autoreset_mode=AutoresetMode.SAME_STEP)
    singles = make_singles()
    vobs, vinfo = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=seed + i)
        np.testing.assert_array_equal(vobs[i], obs)
    rng = np.random.default_rng(3)
    n_done = 0
    for _ in range(300):
        actions = mixed_actions(rng)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(singles):
            obs, reward, terminated, truncated, info = env.step(actions[i])
            assert vrew[i] == reward
            assert vterm[i] == terminated and vtrunc[i] == truncated
            if terminated or truncated:
                n_done += 1
                assert vinfo["_final_obs"][i] and vinfo["_final_info"][i]
                np.testing.assert_array_equal(vinfo["final_obs"][i], obs)
                assert_same_info(vinfo["final_info"], i, info)
                obs, info = env.reset()
            elif "_final_obs" in vinfo:
                assert not vinfo["_final_obs"][i] and vinfo["final_obs"][i] is None
            np.testing.assert_array_equal(vobs[i], obs)
            assert_same_info(vinfo, i, info)
    assert n_done >= 25


def test_matches_gymnasium_sync_vector_env() -> None:
    """Gymnasium's own SyncVectorEnv over gym.make'd single envs is the reference for NEXT_STEP semantics."""
    kwargs: dict[str, Any] = {"params": PARAMS, "max_episode_steps": PARAMS.max_episode_steps}
    native = gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="sync", **kwargs)
    assert sync.metadata["autoreset_mode"] == native.metadata["autoreset_mode"]
    a_obs, a_info = native.reset(seed=21)
    b_obs, b_info = sync.reset(seed=21)
    np.testing.assert_array_equal(a_obs, b_obs)
    np.testing.assert_array_equal(a_info["roll_energy"], b_info["roll_energy"])
    rng = np.random.default_rng(8)
    dones = 0
    for _ in range(250):
        actions = mixed_actions(rng)
        a = native.step(actions)
        b = sync.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in INFO_KEYS:
            if key == "tension":
                np.testing.assert_allclose(a[4][key], b[4][key], rtol=1e-13, atol=1e-18)
            else:
                np.testing.assert_array_equal(a[4][key], b[4][key])
            np.testing.assert_array_equal(a[4]["_" + key], b[4]["_" + key])
        dones += int(np.sum(a[2] | a[3]))
    assert dones >= 20
    native.close()
    sync.close()


def test_vector_reset_seed_list_and_unseeded_resets() -> None:
    venv = TetherLibrationVectorEnv(3, params=PARAMS)
    obs_list, _ = venv.reset(seed=[4, 9, 2])
    singles = [TetherLibrationEnv(params=PARAMS) for _ in range(3)]
    for i, s in enumerate((4, 9, 2)):
        np.testing.assert_array_equal(obs_list[i], singles[i].reset(seed=s)[0])
    again, _ = venv.reset()  # continues each sub-env's generator
    for i in range(3):
        np.testing.assert_array_equal(again[i], singles[i].reset()[0])
    with pytest.raises(ValueError, match="seed list"):
        venv.reset(seed=[1, 2])


def test_vector_initial_state_scalars_broadcast_and_validation() -> None:
    venv = TetherLibrationVectorEnv(3, params=PARAMS)
    venv.reset(options={"initial_state": {**EQUILIBRIUM, "phi": 0.1, "length": [950.0, 1000.0, 1050.0]}})
    s = venv.state
    np.testing.assert_array_equal(s.phi, [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(s.length, [950.0, 1000.0, 1050.0])
    np.testing.assert_array_equal(s.theta, 0.0)
    with pytest.raises(ValueError, match="3 values"):
        venv.reset(options={"initial_state": {**EQUILIBRIUM, "phi": [0.1, 0.2]}})
    with pytest.raises(ValueError, match="finite"):
        venv.reset(options={"initial_state": {**EQUILIBRIUM, "phi": [0.1, np.nan, 0.0]}})
    with pytest.raises(ValueError, match="inside the stops"):
        venv.reset(options={"initial_state": {**EQUILIBRIUM, "length": [1000.0, 1000.0, 400.0]}})
    with pytest.raises(ValueError, match="unknown initial_state keys"):
        venv.reset(options={"initial_state": {**EQUILIBRIUM, "L": 1000.0}})


@pytest.mark.parametrize(
    "actions",
    [
        np.zeros((N, 2)),
        np.zeros((N + 1, 1)),
        np.zeros((1,)),
        np.zeros((N, 1, 1)),
        np.zeros(N),
        np.array([[0.0]] * (N - 1) + [[np.nan]]),
        np.array([[np.inf]] * N),
        "zeros",
        None,
    ],
    ids=["(N,2)", "(N+1,1)", "(1,)", "(N,1,1)", "(N,)", "nan", "inf", "str", "None"],
)
def test_bad_actions_raise(actions: Any) -> None:
    venv = TetherLibrationVectorEnv(N, params=PARAMS)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        venv.step(actions)
    venv.step(np.zeros((N, 1)))  # still usable


def test_step_before_reset_and_bad_construction() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        TetherLibrationVectorEnv(2).step(np.zeros((2, 1)))
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="num_envs"):
            TetherLibrationVectorEnv(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="render"):
        TetherLibrationVectorEnv(2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="autoreset_mode"):
        TetherLibrationVectorEnv(2, autoreset_mode="bogus")
    with pytest.raises(ValueError, match="autoreset_mode"):
        TetherLibrationVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="max_episode_steps"):
        TetherLibrationVectorEnv(2, params=PARAMS, max_episode_steps=7741)


def test_batch_of_one_thousand_agrees_with_a_few_singles() -> None:
    """A large batch is stepped in one call; spot-check members against single envs."""
    n = 1000
    venv = TetherLibrationVectorEnv(n, params=PARAMS)
    vobs, _ = venv.reset(seed=100)
    picks = [0, 137, 999]
    singles = {i: TetherLibrationEnv(params=PARAMS) for i in picks}
    for i in picks:
        np.testing.assert_array_equal(vobs[i], singles[i].reset(seed=100 + i)[0])
    rng = np.random.default_rng(1)
    for _ in range(20):
        actions = rng.uniform(-0.05, 0.5, (n, 1)).astype(np.float32)
        vobs, vrew, vterm, _, _ = venv.step(actions)
        for i in picks:
            obs, r, te, *_ = singles[i].step(actions[i])
            np.testing.assert_array_equal(vobs[i], obs)
            assert vrew[i] == r and vterm[i] == te


def test_partial_reset_with_reset_mask() -> None:
    n = 4
    env = TetherLibrationVectorEnv(num_envs=n)
    env.reset(seed=5)
    for _ in range(3):
        obs, *_ = env.step(np.zeros((n, 1)))
    before = np.column_stack(env.state)
    mask = np.array([False, True, False, True])
    obs, info = env.reset(seed=[None, 40, None, 41], options={"reset_mask": mask})
    after = np.column_stack(env.state)
    # Untouched sub-envs keep their state and step count; the masked ones restart.
    assert np.array_equal(after[~mask], before[~mask])
    assert list(env.elapsed_steps) == [3, 0, 3, 0]
    for i, seed in ((1, 40), (3, 41)):
        single = TetherLibrationEnv()
        single_obs, _ = single.reset(seed=seed)
        assert np.array_equal(obs[i], single_obs)
    assert info["length_error"].shape == (n,)
    # Without seeds the masked sub-envs draw from their own generators: a new draw, not a repeat.
    obs2, _ = env.reset(options={"reset_mask": mask})
    assert not np.array_equal(obs2[mask], obs[mask])
    assert np.array_equal(obs2[~mask], obs[~mask])


def test_reset_mask_errors() -> None:
    env = TetherLibrationVectorEnv(num_envs=2)
    with pytest.raises(RuntimeError, match="partial reset"):
        env.reset(options={"reset_mask": np.array([True, False])})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(ValueError, match="both"):
        env.reset(options={"reset_mask": np.array([True, False]), "initial_state": {**EQUILIBRIUM, "length": 1000.0}})
