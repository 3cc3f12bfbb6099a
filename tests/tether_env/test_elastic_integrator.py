"""The elastic integrators: the split's per-step accuracy against a fine RK4 reference, the exact reel
motion, the slew limit, the events and the input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.stretch_limits import stretch_safe_limits
from tether_env.params import TetherParams
from tether_env.physics.elastic import axial_period, elastic_state_from_rigid, reel_advance, reel_law_from_action
from tether_env.physics.elastic_integrator import elastic_integrator_params, integrate_elastic
from tether_env.physics.rigid import linear_mode_state

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
ELASTIC = TetherParams()
AXIAL_PERIOD_500 = axial_period(ELASTIC.axial_stiffness, ELASTIC.axial_damping_ratio, 500.0)


def params(substep: float = 1.0, max_jerk: float = math.inf, **kwargs):
    return elastic_integrator_params(ELASTIC, max_substep=substep, max_jerk=max_jerk, **kwargs)


def cases(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Librating equilibrium starts at 520-1,480 m, and two actions each (mostly gentle, some full range)."""
    rng = np.random.default_rng(seed)
    rigid = linear_mode_state(
        rng.uniform(0, 0.2, n), rng.uniform(0, 2 * math.pi, n),
        rng.uniform(0, 0.1, n), rng.uniform(0, 2 * math.pi, n), rng.uniform(520, 1480, n), OMEGA,
    )  # fmt: skip
    actions = np.where((np.arange(n) % 3 == 0)[:, None], rng.uniform(-1, 1, (n, 2)), rng.uniform(-0.03, 0.7, (n, 2)))
    return elastic_state_from_rigid(rigid, OMEGA, ELASTIC.axial_stiffness), actions


def step(state: np.ndarray, action: np.ndarray, reel_accel: np.ndarray, p, method: str):
    s, ra = state.copy(), reel_accel.copy()
    gain, offset = reel_law_from_action(action, PARAMS.deploy_accel_gain, PARAMS.brake_accel_limit)
    return s, integrate_elastic(s, gain, offset, p, ra, method=method), ra


@pytest.mark.parametrize("max_jerk", [math.inf, stretch_safe_limits(ELASTIC, 1000.0).max_jerk])
def test_split_meets_the_per_step_accuracy_requirement(max_jerk: float) -> None:
    """Per 10-s step against RK4 at 2 ms (its own error: 1e-13 rad, 1e-10 m): 1e-6 rad in the angles,
    1e-4 m in L and l, the reported lowest tension within 5 % where it is at least a fifth of the static
    tension (closer to zero a relative error is meaningless), and the same slack verdicts.

    A first step with its own action leaves the axial mode ringing; the measured step starts from it.
    """
    fine = params(0.002, max_jerk)
    start, actions = cases(60, seed=3)
    first, pre, accel = step(start, actions[:, 0], np.zeros(len(start)), fine, "rk4")
    keep = pre.event == 0
    assert keep.sum() >= 40
    start, accel, action = first[keep], accel[keep], actions[keep, 1]
    ref_state, ref, _ = step(start, action, accel, fine, "rk4")
    state, got, _ = step(start, action, accel, params(1.0, max_jerk), "split")
    taut = ref.event == 0
    assert taut.sum() >= 30
    assert np.all((got.event == 1) == (ref.event == 1))
    err = np.abs(state - ref_state)[taut]
    assert err[:, [0, 2]].max() < 1e-6
    assert err[:, [4, 6]].max() < 1e-4
    static = 3 * OMEGA**2 * start[:, 6]
    sig = taut & (ref.min_tension > 0.2 * static)
    assert sig.sum() >= 20
    assert np.all(np.abs(got.min_tension - ref.min_tension)[sig] < 0.05 * ref.min_tension[sig])


def test_split_and_rk4_agree_on_when_the_tether_goes_slack() -> None:
    """A deployment step at the c omega^2 l limit from rest goes slack within the first axial half-period
    (about 2.5 s); the split sees it at its tension node spacing (1/40 period, 0.13 s)."""
    state = elastic_state_from_rigid(np.array([[0, 0, 0, 0, 1000.0, 0.0]]), OMEGA, ELASTIC.axial_stiffness)
    _, ref, _ = step(state, np.array([1.0]), np.zeros(1), params(0.002), "rk4")
    _, got, _ = step(state, np.array([1.0]), np.zeros(1), params(), "split")
    assert ref.event[0] == got.event[0] == 1
    assert 0.5 < ref.elapsed[0] < 2.5
    assert abs(got.elapsed[0] - ref.elapsed[0]) < AXIAL_PERIOD_500 / 40 + 0.002


def test_reel_motion_is_exact() -> None:
    # Constant acceleration: l = l0 + v t + a t^2 / 2.
    assert reel_advance(1000.0, 0.5, 0.0, 10.0, 0.0, -0.01, 0.0, math.inf) == pytest.approx(
        (1000.0 + 5.0 - 0.5, 0.5 - 0.1), rel=1e-15
    )
    # Deployment at (1.5 omega)^2 l from rest: l = l0 cosh(1.5 omega t); over 300 s (q = g t^2 = 0.19, closed form)
    # and 10 s (series).
    g = (1.5 * OMEGA) ** 2
    for t in (10.0, 300.0):
        r = math.sqrt(g)
        assert reel_advance(1000.0, 0.0, 0.0, t, g, 0.0, 0.0, math.inf) == pytest.approx(
            (1000.0 * math.cosh(r * t), 1000.0 * r * math.sinh(r * t)), rel=1e-14
        )
    # A slew lag of -2e-3 m/s^2 closed at 1e-3 m/s^3 (2 s), then 1e-3 m/s^2 held: piecewise polynomial.
    jerk, lag0, offset = 1e-3, -2e-3, 1e-3
    l_close = 0.0 + (offset + lag0) * 2.0**2 / 2 + jerk * 2.0**3 / 6
    v_close = (offset + lag0) * 2.0 + jerk * 2.0**2 / 2
    expected = (l_close + v_close * 3.0 + offset * 3.0**2 / 2, v_close + offset * 3.0)
    assert reel_advance(0.0, 0.0, 0.0, 5.0, 0.0, offset, lag0, jerk) == pytest.approx(expected, rel=1e-13, abs=1e-16)
    # Split anywhere, the same motion.
    mid = reel_advance(0.0, 0.0, 0.0, 1.3, 0.0, offset, lag0, jerk)
    assert reel_advance(*mid, 1.3, 3.7, 0.0, offset, lag0, jerk) == pytest.approx(expected, rel=1e-13, abs=1e-16)


def test_slew_limit_approaches_the_command_at_the_jerk_limit() -> None:
    state = elastic_state_from_rigid(np.array([[0, 0, 0, 0, 1000.0, 0.0]]), OMEGA, ELASTIC.axial_stiffness)
    jerk = 1e-4
    target = -2e-3
    reel_accel = np.zeros(1)
    s = state.copy()
    integrate_elastic(s, 0.0, target, params(max_jerk=jerk), reel_accel)
    assert reel_accel[0] == pytest.approx(-10.0 * jerk)  # 10 s into a 20-s ramp
    integrate_elastic(s, 0.0, target, params(max_jerk=jerk), reel_accel)
    assert reel_accel[0] == pytest.approx(target)
    # Slew off: the reel acceleration is the command, as in the rigid env; and the two agree once closed.
    free = np.zeros(1)
    integrate_elastic(state.copy(), 0.0, target, params(), free)
    assert free[0] == target


def test_length_events_are_on_the_reel_length() -> None:
    """The stops are the reel's (tether on the drum), so the event looks at l, not at L = l + stretch."""
    state = elastic_state_from_rigid(np.array([[0, 0, 0, 0, 1499.0, 0.5]]), OMEGA, ELASTIC.axial_stiffness)
    crossing = (1500.0 - state[0, 6]) / 0.5  # the reel reaches its stop 2.004 s in
    for method, p in (("split", params()), ("rk4", params(0.01))):
        s = state.copy()
        result = integrate_elastic(s, 0.0, 0.0, p, method=method)
        assert result.event[0] == 2 and s[0, 6] > 1500.0
        assert crossing <= result.elapsed[0] < crossing + p.substep  # at the first substep end past it
    # End mass past the stop by its stretch, reel 0.1 mm inside it: no event.
    inside = state.copy()
    inside[0, 5] = inside[0, 7] = 0.0
    inside[0, 4] += 1500.0 - 1e-4 - inside[0, 6]
    inside[0, 6] = 1500.0 - 1e-4
    assert inside[0, 4] > 1500.0
    assert integrate_elastic(inside, 0.0, 0.0, params()).event[0] == 0


def test_angle_event_and_inactive_rows() -> None:
    state = elastic_state_from_rigid(
        np.array([[0, 0, 1.04, 1e-3, 1000.0, 0.0], [0, 0, 1.04, 1e-3, 1000.0, 0.0]]), OMEGA, ELASTIC.axial_stiffness
    )
    before = state.copy()
    result = integrate_elastic(state, 0.0, 0.0, params(), active=np.array([True, False]))
    assert result.event[0] == 3 and result.event[1] == 0
    assert np.array_equal(state[1], before[1])


def test_same_input_same_numbers() -> None:
    start, actions = cases(20, seed=5)
    a = step(start, actions[:, 0], np.zeros(20), params(), "split")
    b = step(start, actions[:, 0], np.zeros(20), params(), "split")
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1].min_tension, b[1].min_tension)


def test_integrator_params_follow_the_env() -> None:
    tether = TetherParams(min_length=400.0, max_length=1600.0, axial_stiffness=1200.0, axial_damping_ratio=0.02)
    p = elastic_integrator_params(tether)
    assert (p.n_substeps, p.substep, p.min_length, p.max_length) == (10, 1.0, 400.0, 1600.0)
    assert (p.orbit_rate, p.angle_limit) == (tether.orbit_rate, tether.angle_limit)
    assert p.spring == (1200.0, 0.02)  # the one struct that carries the tether into the kernels
    assert p.tension_floor == 0.0 and p.max_jerk == math.inf
    # Tension nodes at most 1/40 of the axial period at the shortest tether (3.1 s at 400 m).
    assert 0.5 / p.nodes_per_half <= axial_period(1200.0, 0.02, 400.0) / 40
    assert elastic_integrator_params(tether, duration=5.0, max_substep=0.3).n_substeps == 17


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": 0.0},
        {"max_jerk": 0.0},
        {"max_substep": 0.0},
        {"nodes_per_axial_period": -1.0},
    ],
)
def test_bad_integrator_parameters_raise(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        elastic_integrator_params(ELASTIC, **kwargs)


def test_bad_calls_raise() -> None:
    with pytest.raises(ValueError, match="must be a TetherParams"):
        elastic_integrator_params(ELASTIC.__dict__)
    state = elastic_state_from_rigid(np.array([[0, 0, 0, 0, 1000.0, 0.0]]), OMEGA, ELASTIC.axial_stiffness)
    with pytest.raises(ValueError, match="shape"):
        integrate_elastic(state[:, :6].copy(), 0.0, 0.0, params())
    with pytest.raises(ValueError, match="method"):
        integrate_elastic(state, 0.0, 0.0, params(), method="euler")
    with pytest.raises(ValueError, match="rk4"):
        integrate_elastic(state, 0.0, 0.0, params(stop_on_slack=False), method="split")
    with pytest.raises(ValueError, match="reel_accel"):
        integrate_elastic(state, 0.0, 0.0, params(), reel_accel=np.zeros(2))
