"""Property-based tests of reset and step at and beyond the documented bounds.

Whatever initial state is asked for and whatever actions follow, the env either refuses with a
ValueError or returns finite observations and rewards; an episode that ends names its reason.
States are drawn at, inside and beyond the bounds (the exact bounds, one ulp past them, huge
values, inf, NaN), actions at and beyond the action space's bounds, on both tether models, the
single and the vector env, and on parameters whose dynamics do go non-finite (a brake of 1e300
m/s^2, a 2,000-s RK4 substep), where the step must end the episode as "diverged".
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tether_env import TetherLibrationEnv, TetherParams
from tether_env.envs.vector import TetherLibrationVectorEnv
from tether_env.physics.elastic import ELASTIC_STATE_FIELDS
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.task.kernel import TERMINATION_NAMES
from tether_env.task.reset import initial_rate_bounds

#: The measured observation of a diverged state overflows float32 before the env zeroes it.
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")
FUZZ = settings(max_examples=100, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
NUM_ENVS = 3
#: Defaults, and two parameter sets whose integration overflows: the guard's cases.
PARAMS = {
    "default": {},
    "huge_brake": {"brake_accel_limit": 1e300},
    "huge_substep": {"control_interval": 2000.0, "physics_substep": 2000.0},
}
#: The measured observation models the rigid tether only.
MODELS_AND_MODES = [("rigid", "state"), ("elastic", "state"), ("rigid", "measured")]
REASONS = set(TERMINATION_NAMES.values()) - {""}
SPECIAL = [0.0, math.inf, -math.inf, math.nan, 1e6, -1e6, 1e40, -1e40, 1e160, -1e160, 1e308, -1e308]


@cache
def tether_params(name: str, model: str) -> TetherParams:
    return TetherParams(tether_model=model, **PARAMS[name])


@cache
def single_env(name: str, model: str, mode: str = "state") -> TetherLibrationEnv:
    return TetherLibrationEnv(params=tether_params(name, model), observation_mode=mode)


@cache
def vector_env(name: str, model: str, mode: str = "state") -> TetherLibrationVectorEnv:
    return TetherLibrationVectorEnv(NUM_ENVS, params=tether_params(name, model), observation_mode=mode)


def field_bounds(params: TetherParams) -> dict[str, tuple[float, float]]:
    """The documented range of each initial-state field (open for angles and lengths, closed for rates)."""
    rates = initial_rate_bounds(params)
    lengths = (params.min_length, params.max_length)
    return {
        "theta": (-params.angle_limit, params.angle_limit),
        "theta_dot": (-rates["theta_dot"], rates["theta_dot"]),
        "phi": (-params.angle_limit, params.angle_limit),
        "phi_dot": (-rates["phi_dot"], rates["phi_dot"]),
        "length": lengths,
        "length_dot": (-rates["length_dot"], rates["length_dot"]),
        "reel_length": lengths,
        "reel_rate": (-rates["length_dot"], rates["length_dot"]),
    }


def field_value(low: float, high: float) -> st.SearchStrategy[float]:
    """A value at, next to, inside and far beyond [low, high]."""
    edges = [low, high, np.nextafter(low, -math.inf), np.nextafter(high, math.inf)]
    edges += [np.nextafter(low, math.inf), np.nextafter(high, -math.inf), 2 * low, 2 * high]
    return st.one_of(
        st.sampled_from([float(v) for v in edges] + SPECIAL),
        st.floats(low, high),
        st.floats(2 * low - high, 2 * high - low),
    )


def inside(low: float, high: float) -> st.SearchStrategy[float]:
    """A value well inside [low, high] (the nominal length sits inside the stops)."""
    return st.floats(low + 1e-6 * (high - low), high - 1e-6 * (high - low))


@st.composite
def initial_state(draw: Any, params: TetherParams, n: int | None) -> dict[str, Any]:
    """A six- or (elastic) eight-field state; each field drawn near its bounds or, mostly, inside them,
    so that many examples are accepted and stepped.  With ``n``, some fields are lists of ``n`` values
    (then a field is near its bounds less often: one value out of bounds refuses the whole batch)."""
    odds = 4 if n is None else 8
    bounds = field_bounds(params)
    names = ELASTIC_STATE_FIELDS if params.is_elastic and draw(st.booleans()) else STATE_FIELDS
    spec: dict[str, Any] = {}
    for name in names:
        low, high = bounds[name]
        value = field_value(low, high) if draw(st.integers(1, odds)) == 1 else inside(low, high)
        spec[name] = draw(st.lists(value, min_size=n, max_size=n)) if n and draw(st.booleans()) else draw(value)
    return spec


ACTION = st.one_of(
    st.sampled_from([-1.0, 1.0, 0.0, -1.0000001, 1.0000001, -1e300, 1e300, math.inf, -math.inf, math.nan]),
    st.floats(-1.0, 1.0),
)
#: (action, how many steps it is held): long holds of the extreme actions reach the stops.
ACTIONS = st.lists(st.tuples(ACTION, st.integers(1, 200)), min_size=1, max_size=4)


def reset_or_refusal(env: Any, spec: dict[str, Any]) -> tuple[Any, dict[str, Any]] | None:
    """``env.reset`` from ``spec``, or None if it refused with a ValueError (a clear refusal)."""
    try:
        result = env.reset(seed=0, options={"initial_state": spec})
    except ValueError:
        event("initial state refused")
        return None
    event("initial state accepted")
    return result


def step_or_refusal(env: Any, action: Any) -> tuple[Any, ...] | None:
    try:
        return env.step(action)
    except ValueError:  # check_action refuses a non-finite action; the env is unchanged
        return None


def check_reset(env: Any, obs: Any) -> None:
    """An accepted initial state observes inside the observation space."""
    assert np.all(np.isfinite(obs))
    assert env.observation_space.contains(obs), obs


@pytest.mark.parametrize(("model", "mode"), MODELS_AND_MODES)
@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(PARAMS)), actions=ACTIONS)
def test_single_env_never_returns_non_finite_unterminated(
    model: str, mode: str, data: Any, name: str, actions: list[tuple[float, int]]
) -> None:
    env = single_env(name, model, mode)
    spec = data.draw(initial_state(env.params, None))
    reset = reset_or_refusal(env, spec)
    if reset is None:
        return
    check_reset(env, reset[0])
    for action, hold in actions:
        for _ in range(hold):
            result = step_or_refusal(env, np.array([action]))
            if result is None:
                break
            obs, reward, terminated, truncated, info = result
            assert np.all(np.isfinite(obs)) and math.isfinite(reward), (obs, reward, info)
            assert (info["termination_reason"] in REASONS) == terminated, info["termination_reason"]
            if terminated or truncated:
                event(f"ended: {info['termination_reason'] or 'truncated'}")
                return


@pytest.mark.parametrize(("model", "mode"), MODELS_AND_MODES)
@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(PARAMS)), actions=ACTIONS)
def test_vector_env_never_returns_non_finite_unterminated(
    model: str, mode: str, data: Any, name: str, actions: list[tuple[float, int]]
) -> None:
    env = vector_env(name, model, mode)
    spec = data.draw(initial_state(env.params, NUM_ENVS))
    reset = reset_or_refusal(env, spec)
    if reset is None:
        return
    check_reset(env, reset[0])
    for action, hold in actions:
        batch = np.array(data.draw(st.lists(st.just(action) | ACTION, min_size=NUM_ENVS, max_size=NUM_ENVS)))
        for _ in range(hold):
            result = step_or_refusal(env, batch.reshape(NUM_ENVS, 1))
            if result is None:
                break
            obs, reward, terminated, _, info = result
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward)), (obs, reward, info)
            named = np.array([reason in REASONS for reason in info["termination_reason"]])
            assert np.array_equal(named, terminated), (info["termination_reason"], terminated)
            for reason in info["termination_reason"][terminated]:
                event(f"ended: {reason}")


@pytest.mark.parametrize(("model", "mode"), MODELS_AND_MODES)
def test_overflowing_step_ends_as_diverged_with_finite_values(model: str, mode: str) -> None:
    """A brake of 1e300 m/s^2 held for one step overflows the state: the step ends the episode
    as "diverged" with a finite observation and the termination reward, in the single and the vector env."""
    env = single_env("huge_brake", model, mode)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([-1.0]))
    assert terminated and not truncated
    assert info["termination_reason"] == "diverged"
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)
    assert reward == -float(env.max_episode_steps)  # the termination cost: this step and every one left
    assert not np.all(np.isfinite(env.state.as_array()))  # the state itself is left as it went
    vec = vector_env("huge_brake", model, mode)
    vec.reset(seed=0)
    obs, rewards, terminated, truncated, info = vec.step(np.array([[-1.0], [0.0], [-1.0]]))
    assert list(terminated) == [True, False, True] and not truncated.any()
    assert list(info["termination_reason"]) == ["diverged", "", "diverged"]
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
    obs, rewards, terminated, _, info = vec.step(np.zeros((NUM_ENVS, 1)))  # next-step autoreset
    assert np.all(np.isfinite(obs)) and list(terminated) == [False, False, False]


@pytest.mark.parametrize(
    ("field", "value"),
    [("length_dot", -1000.0), ("theta_dot", 1e160), ("phi_dot", 1e160), ("theta_dot", 1e40), ("theta_dot", 1e6)],
)
@pytest.mark.parametrize("model", ["rigid", "elastic"])
def test_states_the_env_cannot_simulate_are_refused_naming_field_and_bound(
    model: str, field: str, value: float
) -> None:
    params = tether_params("default", model)
    state = {name: 0.0 for name in STATE_FIELDS} | {"length": params.nominal_length, field: value}
    bound = initial_rate_bounds(params)[field]
    for env, spec in ((single_env("default", model), state), (vector_env("default", model), state)):
        with pytest.raises(ValueError, match=rf"initial_state\['{field}'\] must be within \+-{bound:.6g} "):
            env.reset(options={"initial_state": spec})


def test_rate_bounds_are_the_observation_space_bounds() -> None:
    """At its bound each rate observes exactly at the observation space's bound (100 units)."""
    env = single_env("default", "rigid")
    bounds = initial_rate_bounds(env.params)
    high = env.observation_space.high
    for field, column in (("theta_dot", 1), ("phi_dot", 3), ("length_dot", 5)):
        state = {name: 0.0 for name in STATE_FIELDS} | {"length": 1000.0, field: bounds[field]}
        obs, _ = env.reset(options={"initial_state": state})
        assert obs[column] == high[column] == 100.0
        with pytest.raises(ValueError, match=field):
            env.reset(options={"initial_state": state | {field: float(np.nextafter(bounds[field], math.inf))}})


def test_reel_rate_bound_of_an_eight_field_state() -> None:
    env = single_env("default", "elastic")
    bound = initial_rate_bounds(env.params)["length_dot"]
    state = {name: 0.0 for name in ELASTIC_STATE_FIELDS} | {"length": 1000.0, "reel_length": 1000.0}
    env.reset(options={"initial_state": state | {"reel_rate": -bound}})
    with pytest.raises(ValueError, match=r"initial_state\['reel_rate'\] must be within \+-100 m/s"):
        env.reset(options={"initial_state": state | {"reel_rate": -1000.0}})


def test_length_rate_bound_keeps_a_substep_above_zero_length() -> None:
    """With a short lower stop the length-rate bound is half the stop per substep, below 100 m/s."""
    params = TetherParams(min_length=20.0, physics_substep=2.0)
    assert initial_rate_bounds(params)["length_dot"] == pytest.approx(5.0)
