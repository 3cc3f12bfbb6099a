"""What a reset takes, shared by both tether models: the checked arguments, the initial state drawn
from a scenario or given in ``options["initial_state"]`` (its documented bounds), and the reset options."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tether_env.params import RewardConfig, Scenario, TetherParams, as_real_array, get_scenario
from tether_env.physics.rigid import STATE_FIELDS, FloatArray, linear_mode_state
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_RATE_BOUND


def resolve_task(
    params: TetherParams | None, scenario: str | Scenario, reward: RewardConfig | None
) -> tuple[TetherParams, Scenario, RewardConfig]:
    """Defaults and checks of the arguments every front end takes (clear ValueErrors)."""
    params = params if params is not None else TetherParams()
    if not isinstance(params, TetherParams):
        raise ValueError(f"params must be a TetherParams, got {type(params).__name__}")
    resolved = get_scenario(scenario)
    resolved.check_fits(params)
    reward = reward if reward is not None else RewardConfig()
    if not isinstance(reward, RewardConfig):
        raise ValueError(f"reward must be a RewardConfig, got {type(reward).__name__}")
    return params, resolved, reward


def sample_initial_state(rng: np.random.Generator, scenario: Scenario, params: TetherParams) -> FloatArray:
    """Draw one initial state (shape (6,)) from ``scenario``: amplitude, phase, length."""
    u = rng.random(5)
    roll_amp = scenario.roll_amplitude_min + u[0] * (scenario.roll_amplitude_max - scenario.roll_amplitude_min)
    pitch_amp = scenario.pitch_amplitude_min + u[2] * (scenario.pitch_amplitude_max - scenario.pitch_amplitude_min)
    length = scenario.length_min + u[4] * (scenario.length_max - scenario.length_min)
    return linear_mode_state(roll_amp, 2 * math.pi * u[1], pitch_amp, 2 * math.pi * u[3], length, params.orbit_rate)


def parse_initial_state(spec: Any, params: TetherParams, n: int | None = None) -> FloatArray:
    """Build initial state(s) from a mapping of all six named fields (SI units).

    Every field of :data:`~tether_env.physics.rigid.STATE_FIELDS` is required: the state is
    exact, nothing is filled in.  With ``n`` given, each field may be a scalar or a
    sequence of ``n`` values and an ``(n, 6)`` array is returned; otherwise a ``(6,)`` array.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"options['initial_state'] must be a dict with keys {STATE_FIELDS}, got {type(spec).__name__}")
    unknown = set(spec) - set(STATE_FIELDS)
    if unknown:
        raise ValueError(f"unknown initial_state keys {sorted(unknown)}; allowed: {list(STATE_FIELDS)}")
    missing = [name for name in STATE_FIELDS if name not in spec]
    if missing:
        raise ValueError(f"initial_state lacks {missing}: give all six fields {list(STATE_FIELDS)} (SI units)")
    shape = () if n is None else (n,)
    columns = [state_column(name, spec[name], shape, n) for name in STATE_FIELDS]
    state = np.stack(columns, axis=-1).astype(np.float64)
    lengths = state[..., 4]
    if np.any(lengths <= params.min_length) or np.any(lengths >= params.max_length):
        raise ValueError(f"initial_state length must lie inside the stops ({params.min_length}, {params.max_length}) m")
    if np.any(np.abs(state[..., 0]) >= params.angle_limit) or np.any(np.abs(state[..., 2]) >= params.angle_limit):
        raise ValueError(f"initial_state angles must be inside the angle limit {params.angle_limit} rad")
    bounds = initial_rate_bounds(params)
    for name in ("theta_dot", "phi_dot", "length_dot"):
        check_rate(name, state[..., STATE_FIELDS.index(name)], bounds[name], params)
    return np.ascontiguousarray(state)


def initial_rate_bounds(params: TetherParams) -> dict[str, float]:
    """The largest |rate| of an initial state, per rate field (SI units), for an env with ``params``.

    Each is the rate whose observation reaches the observation space's bound (:data:`OBS_RATE_BOUND`):
    theta_dot 100 sqrt(3) omega 0.2 (0.0337 rad/s by default), phi_dot 100 * 2 omega 0.2 (0.0390 rad/s),
    length_dot (and the elastic reel_rate) 100 m/s, but at most half the lower stop per RK4 substep, so
    that the length stays positive inside a substep (Eqs. (1)-(2) divide by it).  The reel's braking
    cannot build more than about 15 m/s between the default stops.
    """
    omega = params.orbit_rate
    substep = params.control_interval / params.substeps_per_step
    return {
        "theta_dot": OBS_RATE_BOUND * math.sqrt(3.0) * omega * OBS_ANGLE_SCALE,
        "phi_dot": OBS_RATE_BOUND * 2.0 * omega * OBS_ANGLE_SCALE,
        "length_dot": min(OBS_RATE_BOUND * OBS_LENGTH_RATE_SCALE, 0.5 * params.min_length / substep),
    }


def check_rate(name: str, values: FloatArray, bound: float, params: TetherParams) -> None:
    """ValueError, naming the field and its bound, if any of ``values`` (rad/s or m/s) exceeds ``bound``."""
    over = np.abs(values) > bound
    if not np.any(over):
        return
    unit = "m/s" if name in ("length_dot", "reel_rate") else "rad/s"
    first = float(np.asarray(values)[over].flat[0])
    why = f"{OBS_RATE_BOUND:g} in observation units, the observation space's bound"
    if unit == "m/s":
        why += f", and at most half the {params.min_length:g}-m lower stop per substep"
    raise ValueError(f"initial_state[{name!r}] must be within +-{bound:.6g} {unit} ({why}), got {first!r}")


def state_column(name: str, raw: Any, shape: tuple[int, ...], n: int | None) -> FloatArray:
    """One field of an initial state as a float64 array of ``shape`` (ValueError if not real, finite, broadcastable)."""
    value = as_real_array(raw, f"initial_state[{name!r}]")
    try:
        value = np.broadcast_to(value, shape)
    except ValueError as exc:
        raise ValueError(
            f"initial_state[{name!r}] must be a scalar"
            + ("" if n is None else f" or have {n} values")
            + f", got shape {value.shape}"
        ) from exc
    if not np.all(np.isfinite(value)):
        raise ValueError(f"initial_state[{name!r}] must be finite, got {raw!r}")
    return value


def check_reset_options(options: Any, allowed: tuple[str, ...]) -> None:
    """ValueError unless ``options`` is None or a dict whose keys are all in ``allowed``."""
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = sorted(str(k) for k in options if k not in allowed)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(allowed)}")
