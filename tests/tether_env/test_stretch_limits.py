"""The stretch-safe reel limits, against the simulated 1-D stretch model and the full elastic model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from baselines.stretch_limits import (
    interface_step_limit,
    ramp_swing,
    step_tension_low,
    step_trough_ratio,
    stretch_safe_limits,
)
from tether_env import TetherLibrationVectorEnv
from tether_env.envs.interface import AgentInterface
from tether_env.envs.wrappers import VectorAgentInterface
from tether_env.params import TetherParams
from tether_env.physics.elastic import elastic_state_from_rigid
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_elastic

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
LENGTH = 1000.0


def one_d_tension(
    elastic: TetherParams, reel_accel, duration: float, static: float = 3 * OMEGA**2 * LENGTH
) -> tuple[np.ndarray, np.ndarray]:
    """The 1-D stretch model xddot + C xdot + K x = 3 omega^2 L - u(t) from axial rest; (t, T = K x + C xdot)."""
    stiffness = elastic.axial_stiffness / LENGTH
    damping = 2 * elastic.axial_damping_ratio * math.sqrt(stiffness)

    def rates(t: float, y: np.ndarray) -> list[float]:
        return [y[1], static - reel_accel(t) - stiffness * y[0] - damping * y[1]]

    sol = solve_ivp(rates, (0.0, duration), [static / stiffness, 0.0], max_step=2e-3, rtol=1e-11, atol=1e-15)
    return sol.t, stiffness * sol.y[0] + damping * sol.y[1]


def test_step_trough_ratio() -> None:
    assert step_trough_ratio(0.0) == 1.0  # the undamped swing: 2 da
    assert step_trough_ratio(0.05) == pytest.approx(0.8587, abs=1e-4)
    assert np.all(np.diff([step_trough_ratio(z) for z in np.linspace(0, 0.9, 10)]) < 0)
    with pytest.raises(ValueError):
        step_trough_ratio(1.0)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.3])
def test_step_trough_matches_the_one_d_model(zeta: float) -> None:
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=zeta)
    static = 3 * OMEGA**2 * LENGTH
    step = 0.5 * static
    _, tension = one_d_tension(elastic, lambda t: step, 8.0)  # the first trough comes at half a period, 2.5 s
    assert tension.min() == pytest.approx(step_tension_low(static, step, zeta), abs=1e-6 * step)
    # A step down raises the tension first: its low point is where it started.
    _, tension = one_d_tension(elastic, lambda t: -step, 8.0)
    assert tension.min() == pytest.approx(step_tension_low(static, -step, zeta), abs=1e-9 * step)


@pytest.mark.parametrize("zeta", [0.0, 0.05])
@pytest.mark.parametrize("phase", [0.5, 1.0, 2.0, 3.0])
def test_ramp_swing_matches_the_one_d_model(zeta: float, phase: float) -> None:
    """After a ramp at jerk j lasting tau (wd tau = ``phase`` rad) the tension rings about its new
    quasi-static value with the envelope (j / wd)|exp(-sigma tau) - exp(-i wd tau)|: the first peak
    reaches it exactly at zeta = 0, and within the half-period decay exp(-sigma pi / wd) otherwise."""
    elastic = TetherParams(axial_stiffness=1570.0, axial_damping_ratio=zeta)
    wd = math.sqrt(1.57) * math.sqrt(1 - zeta**2)
    tau = phase / wd
    jerk = 1e-4
    t, tension = one_d_tension(elastic, lambda t: jerk * min(t, tau), tau + 2 * math.pi / wd)
    after = t > tau
    peak = np.max(np.abs(tension[after] - (3 * OMEGA**2 * LENGTH - jerk * tau)))
    swing = ramp_swing(jerk, tau, elastic, LENGTH)
    assert swing <= 2 * jerk / wd
    if zeta == 0.0:
        assert peak == pytest.approx(swing, rel=1e-5)
    else:
        assert math.exp(-zeta * math.sqrt(1.57) * math.pi / wd) * swing <= peak <= swing


def test_limits_at_one_km() -> None:
    lim = stretch_safe_limits(TetherParams(), LENGTH)
    w2l = OMEGA**2 * LENGTH
    assert lim.static_tension == pytest.approx(3 * w2l)
    assert lim.max_accel_step == pytest.approx(3 * w2l / 1.8587, rel=1e-4)  # 1.61 omega^2 L = 1.53e-3 m/s^2
    assert lim.max_accel_step < PARAMS.deploy_accel_coeff * w2l < PARAMS.brake_accel_limit
    assert lim.max_jerk == pytest.approx(lim.damped_axial_rate * 0.75 * w2l / 2)  # 4.45e-4 m/s^3
    assert lim.decay_rate == pytest.approx(0.05 * math.sqrt(1.57))
    # A margin lowers both; bad input is refused.
    tighter = stretch_safe_limits(TetherParams(), LENGTH, tension_floor=0.1 * w2l)
    assert tighter.max_accel_step < lim.max_accel_step and tighter.max_jerk < lim.max_jerk
    for kwargs in ({"tension_floor": 0.75 * w2l}, {"length": 0.0}):
        with pytest.raises(ValueError):
            stretch_safe_limits(TetherParams(), **({"length": LENGTH} | kwargs))
    with pytest.raises(ValueError, match="TetherParams"):
        stretch_safe_limits({"axial_stiffness": 1570.0}, LENGTH)


# ---------------------------------------------------------------------------
# The full model: steps and ramps of the reel from the equilibrium start
# ---------------------------------------------------------------------------


def full_model_low(
    reel_accel_target: float, start_accel: float, max_jerk: float, method: str, steps: int = 6, reel_rate: float = 0.0
) -> tuple[float, int]:
    """Lowest tension and first event over ``steps`` control steps of a constant reel command.

    From 1 km with no libration, the reel paying out at ``reel_rate`` with acceleration ``start_accel``
    and the spring in equilibrium for it, then commanded to ``reel_accel_target`` (an offset law).
    """
    elastic = TetherParams()
    substep = 0.005 if method == "rk4" else 1.0
    p = elastic_integrator_params(elastic, max_substep=substep, max_jerk=max_jerk)
    state = elastic_state_from_rigid(np.array([[0, 0, 0, 0, LENGTH, 0.0]]), OMEGA, elastic.axial_stiffness)
    # The spring carries 3 omega^2 L - u: -u (l / k) more stretch than at rest.
    state[0, 6] += start_accel * state[0, 6] / elastic.axial_stiffness
    state[0, [5, 7]] = reel_rate
    reel_accel = np.array([start_accel])
    lowest, event = math.inf, 0
    for _ in range(steps):
        result = integrate_elastic(state, 0.0, reel_accel_target, p, reel_accel, method=method)
        lowest = min(lowest, result.min_tension[0])
        if result.event[0]:
            event = int(result.event[0])
            break
    return lowest, event


@pytest.mark.parametrize("method", ["split", "rk4"])
def test_step_at_the_limit_stays_taut_and_above_it_goes_slack(method: str) -> None:
    lim = stretch_safe_limits(TetherParams(), LENGTH)
    low, event = full_model_low(0.98 * lim.max_accel_step, 0.0, math.inf, method)
    assert event == 0 and low > 0
    # The trough is the 1-D model's to within 1 % of the step (the libration and reel couplings are 1e-3).
    expected = step_tension_low(lim.static_tension, 0.98 * lim.max_accel_step, 0.05)
    assert low == pytest.approx(expected, abs=0.01 * lim.max_accel_step)
    _, event = full_model_low(1.02 * lim.max_accel_step, 0.0, math.inf, method)
    assert event == 1


@pytest.mark.parametrize("method", ["split", "rk4"])
def test_note_commands_go_slack_and_slew_at_the_jerk_limit_keeps_them_taut(method: str) -> None:
    """The issue's mechanism: the note's deployment from rest (a step to 2.25 omega^2 L) and the release
    of a brake leave the elastic tether slack; ramped at ``max_jerk`` they do not.

    The brake is 0.01 m/s^2 (6.5 times the step limit), released while still paying out at 0.2 m/s,
    so that its ramp (22 s) ends before the reel turns round: a full 0.1 m/s^2 brake takes 225 s to
    release at this jerk, a law's business to plan.
    """
    lim = stretch_safe_limits(TetherParams(), LENGTH)
    deploy = PARAMS.deploy_accel_coeff * OMEGA**2 * LENGTH
    brake = 0.01
    assert full_model_low(deploy, 0.0, math.inf, method)[1] == 1
    assert full_model_low(0.0, -brake, math.inf, method, reel_rate=0.2)[1] == 1
    low, event = full_model_low(deploy, 0.0, lim.max_jerk, method)
    assert event == 0 and low > 0
    low, event = full_model_low(0.0, -brake, lim.max_jerk, method, reel_rate=0.2)
    assert event == 0 and low > 0


def test_interface_step_limit_keeps_a_stepping_reel_taut() -> None:
    """Commands ramped at the interface's step limit every 10 s, from full braking to the deployment cap and
    back, keep the elastic tether taut at the shortest length the target range reaches."""
    params = TetherParams(tether_model="elastic", horizon_orbits=0.5)
    limit = interface_step_limit(params, 800.0)
    assert limit == pytest.approx(2.1e-4, rel=0.01)
    interface = AgentInterface(params, accel_step_limit=limit)
    venv = VectorAgentInterface(TetherLibrationVectorEnv(1, params=params), interface)
    start = {"theta": [0.0], "theta_dot": [0.0], "phi": [0.0], "phi_dot": [0.0], "length": [800.0], "length_dot": [0.0]}
    venv.reset(options={"initial_state": start})
    low = np.inf
    for u in [-1.0] * 30 + [1.0] * 30 + [-1.0] * 30:  # toward the stop, then out, then in: the limit binds
        _, _, terminated, _, info = venv.step(np.array([[u]], dtype=np.float32))
        assert not terminated[0], info["termination_reason"]
        low = min(low, float(info["tension"][0]))
    assert low > 0.0
