"""The yo-yo law under the stretch limits of an elastic tether.

The governor is checked against the 1-D stretch model it comes from (baselines.stretch_limits), the
reel kinematics under a slew limit against their closed form, the planned strokes on the elastic env
(at rest on the target, the tension above zero), and the whole law on a few episodes: the note's law
goes slack on the elastic tether (Harman's finding), the law with the limits does not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.evaluation import evaluate_policy
from baselines import YoYoParams, YoYoPolicy
from baselines.law_params import reel_limit_params, stroke_params
from baselines.limited_strokes import (
    PHASE_TOWARD,
    StrokeState,
    accel_action,
    accel_ceiling,
    command_for_mean,
    limited_stroke_step,
    next_ring,
    reel_interval,
    ring_decay,
)
from baselines.stretch_limits import stretch_safe_limits
from baselines.yoyo_kernel import F_ACCEL, F_COMMAND, F_PREV_PHI, F_RING, I_HAS_PREV, I_HAS_RATE
from tether_env import TetherLibrationEnv, TetherLibrationVectorEnv, TetherParams
from tether_env.physics.rigid import tension_per_mass

ELASTIC = TetherParams(tether_model="elastic")
OMEGA = ELASTIC.orbit_rate
SAFE_JERK = stretch_safe_limits(TetherParams(), 1000.0).max_jerk


def test_governor_from_rest_is_the_step_limit_of_the_stretch_model() -> None:
    rp = reel_limit_params(YoYoParams(stretch_tension_margin=0.0), ELASTIC)
    limits = stretch_safe_limits(TetherParams(), 1000.0)
    # From axial rest at the static tension, no floor: the largest step is 3 omega^2 L / (1 + rho).
    assert accel_ceiling(0.0, 0.0, 3 * OMEGA**2, 1000.0, rp) == pytest.approx(limits.max_accel_step, rel=1e-12)
    # A ring left by earlier changes costs its amplitude, shared by (1 + rho) like the margin itself.
    ring = 5e-4
    assert accel_ceiling(0.0, ring, 3 * OMEGA**2, 1000.0, rp) == pytest.approx(
        limits.max_accel_step - ring / (1 + 0.8590), rel=2e-4
    )
    # Braking at -D raises the quasi-static tension by D, and its release to zero swings it down to
    # 3 omega^2 L - rho D: allowed in one step exactly while rho D <= 3 omega^2 L.
    release = 3 * OMEGA**2 * 1000.0 / rp.step_trough_ratio
    assert accel_ceiling(-0.99 * release, 0.0, 3 * OMEGA**2, 1000.0, rp) > 0.0
    assert accel_ceiling(-1.01 * release, 0.0, 3 * OMEGA**2, 1000.0, rp) < 0.0


def test_ring_decays_at_the_axial_damping_rate() -> None:
    rp = reel_limit_params(YoYoParams(), ELASTIC)
    decay = ring_decay(1000.0, 10.0, rp)
    assert decay == pytest.approx(math.exp(-0.05 * math.sqrt(1570.0 / 1000.0) * 10.0), rel=1e-12)  # 0.53
    assert next_ring(0.0, 0.0, 1e-3, decay, 1000.0, rp) == pytest.approx(1e-3 * decay / math.sqrt(1 - 0.05**2))


@pytest.mark.parametrize(("a0", "command"), [(0.0, 2e-3), (1e-3, -4e-3), (-5e-3, 5e-3), (0.0, 0.1), (2e-3, 2e-3)])
def test_reel_kinematics_under_a_slew_limit(a0: float, command: float) -> None:
    jerk, h = 4.45e-4, 10.0
    a_end, dv, dx = reel_interval(a0, command, h, jerk)
    # Against a fine quadrature of the ramp a(t) = a0 + sign * min(j t, |command - a0|).
    t = np.linspace(0.0, h, 200_001)
    accel = a0 + np.sign(command - a0) * np.minimum(jerk * t, abs(command - a0))
    rate = np.concatenate([[0.0], np.cumsum(0.5 * (accel[1:] + accel[:-1]) * np.diff(t))])
    position = np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))
    assert a_end == pytest.approx(accel[-1], abs=1e-15)
    assert dv == pytest.approx(rate[-1], rel=1e-8, abs=1e-15)
    assert dx == pytest.approx(position, rel=1e-7, abs=1e-13)
    # The command that gives an interval's mean acceleration inverts it (where the ramp ends inside it).
    if abs(command - a0) < jerk * h:
        assert command_for_mean(a0, dv / h, h, jerk) == pytest.approx(command, rel=1e-9, abs=1e-15)
    assert reel_interval(a0, command, h, math.inf) == (command, command * h, 0.5 * command * h * h)


def run_stroke(params: TetherParams, start: float, target: float, pitch: float = 0.0) -> tuple[float, float, float]:
    """One planned stroke in the elastic env: (reel length at the end, its rate, lowest tension)."""
    sp = stroke_params(params, 1.0)
    rp = reel_limit_params(YoYoParams(), params)
    env = TetherLibrationEnv(params=params)
    env.reset(options={"initial_state": {"theta": pitch, "theta_dot": 0.0, "phi": 0.1, "phi_dot": 0.0,
                                         "length": start, "length_dot": 0.0}})  # fmt: skip
    s = 1.0 if target > start else -1.0
    phase, accel, ring, command, lowest = PHASE_TOWARD, 0.0, 0.0, 0.0, math.inf
    h = params.control_interval
    for k in range(200):
        st = env.state
        if k > 0:
            now = reel_interval(accel, command, h, rp.reel_jerk)[0]
            ring = next_ring(ring, accel, now, ring_decay(st.reel_length, h, rp), st.reel_length, rp)
            accel = now
        bracket = tension_per_mass(st.theta, st.theta_dot, st.phi, st.phi_dot, 1.0, 0.0, OMEGA)
        plan = StrokeState(s * (target - st.reel_length), s * st.reel_rate, st.reel_length, accel, ring)
        command, phase, done = limited_stroke_step(plan, s, phase, bracket, sp, rp)
        if done:
            break
        _, _, terminated, _, info = env.step(np.array([accel_action(command, st.reel_length, st.reel_rate, sp)]))
        assert not terminated, info["termination_reason"]
        lowest = min(lowest, info["tension"])
    assert done
    return env.state.reel_length, env.state.reel_rate, lowest


@pytest.mark.parametrize("jerk", [0.0, SAFE_JERK], ids=["steps", "slew"])
@pytest.mark.parametrize(("start", "target"), [(1000.0, 1050.0), (1050.0, 950.0), (1000.0, 1003.0)])
def test_planned_strokes_land_at_rest_on_the_target_and_stay_taut(start: float, target: float, jerk: float) -> None:
    params = TetherParams(tether_model="elastic", reel_jerk_limit=jerk)
    end, rate, lowest = run_stroke(params, start, target, pitch=0.05)
    assert end == pytest.approx(target, abs=0.05)
    assert abs(rate) < 1e-4
    # The governor keeps a tenth of 3 omega^2 l; the libration drifts it a little within a step.
    assert lowest > 0.5 * 0.1 * 3 * OMEGA**2 * min(start, target)


def test_limits_default_on_for_the_elastic_tether_only() -> None:
    assert YoYoPolicy(ELASTIC).kernel_params.reel.enabled
    assert not YoYoPolicy(TetherParams()).kernel_params.reel.enabled
    assert not YoYoPolicy(ELASTIC, stretch_limits=False).kernel_params.reel.enabled
    assert YoYoPolicy(TetherParams(), stretch_limits=True).kernel_params.reel.enabled


@pytest.mark.parametrize(
    ("field", "value"), [("stretch_tension_margin", 1.0), ("stretch_brake_coeff", 0.0), ("stretch_limits", "yes")]
)
def test_bad_limit_parameters_raise(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        YoYoParams(**{field: value})  # type: ignore[arg-type]


def test_the_notes_law_goes_slack_on_the_elastic_tether_and_the_limited_law_captures() -> None:
    """Harman's finding and its fix, on 12 paper episodes of the benchmark's seeds."""
    unlimited = evaluate_policy(YoYoPolicy(ELASTIC, stretch_limits=False), n_episodes=12, seed=10_000, params=ELASTIC)
    assert unlimited.summary()["tension_violations"] == 12
    limited = evaluate_policy(YoYoPolicy(ELASTIC), n_episodes=12, seed=10_000, params=ELASTIC)
    summary = limited.summary()
    assert summary["tension_violations"] == 0 and summary["min_tension"] > 0
    assert summary["success_rate"] == 1.0


def test_the_limited_law_runs_the_same_on_a_slewing_reel() -> None:
    params = TetherParams(tether_model="elastic", reel_jerk_limit=SAFE_JERK)
    summary = evaluate_policy(YoYoPolicy(params), n_episodes=6, seed=10_000, params=params).summary()
    assert summary["tension_violations"] == 0 and summary["success_rate"] == 1.0


# A start just above the hybrid's hand-over barrier (benchmark episode 523), and reel commands like the
# ones the step-limited agent gave before it handed over: a retraction built up 2.1e-4 m/s^2 a step.
NEAR_BARRIER = {"theta": 0.005463, "theta_dot": -9.2556e-05, "phi": -0.0097799, "phi_dot": 4.174e-06,
                "length": 1056.3796, "length_dot": 0.0}  # fmt: skip
AGENT_COMMANDS = [-0.0021, -0.0042, -0.0063, -0.0081, -0.0081, -0.0081]


def _driven(params: TetherParams, follow: bool) -> tuple[TetherLibrationVectorEnv, YoYoPolicy, np.ndarray]:
    """The env after the agent's commands, and a law that followed them (or stood by): (env, law, obs)."""
    env = TetherLibrationVectorEnv(1, params=params)
    obs, _ = env.reset(options={"initial_state": {k: np.array([v]) for k, v in NEAR_BARRIER.items()}})
    law = YoYoPolicy(params)
    for command in AGENT_COMMANDS:
        action = np.array([[command]])
        if follow:
            law.predict(obs)
            law.applied(obs, action)
        obs, *_ = env.step(action)
    law.take_over(np.ones(1, dtype=np.bool_))
    return env, law, obs


def test_a_law_taking_over_a_moving_reel_governs_from_its_acceleration() -> None:
    """The law's first stroke after another controller: from rest in its memory it steps the reel by
    more than the tension can carry; having followed the reel (applied, take_over) it stays taut."""
    outcomes = {}
    for follow in (True, False):
        env, law, obs = _driven(ELASTIC, follow)
        lowest, reason = math.inf, ""
        for _ in range(30):
            action, _ = law.predict(obs)
            obs, _, terminated, _, info = env.step(action)
            lowest = min(lowest, float(info["tension"][0]))
            if terminated[0]:
                reason = str(info["termination_reason"][0])
                break
        outcomes[follow] = (lowest, reason)
    assert outcomes[False][1] == "tension"
    floor = 0.1 * 3.0 * OMEGA**2 * NEAR_BARRIER["length"]  # the governor's tension margin
    assert outcomes[True][1] == "" and outcomes[True][0] > 0.9 * floor


def test_take_over_keeps_only_the_reel_memory() -> None:
    _, law, obs = _driven(ELASTIC, follow=True)
    fmem, imem = law.reel_memory()
    # The reel acceleration now and the last command: the agent's (-0.0081 of the 0.1 m/s^2 brake); a
    # ringing bound from its steps; a rate held.
    assert fmem[0, F_ACCEL] == pytest.approx(-8.1e-4, rel=1e-3)
    assert fmem[0, F_COMMAND] == pytest.approx(-8.1e-4, rel=1e-3)
    assert fmem[0, F_RING] > 0.0 and imem[0, I_HAS_RATE] == 1
    law.predict(obs)
    assert law._imem[0, I_HAS_PREV] == 1  # the law's roll-event memory...
    following = law.reel_memory()
    law.take_over(np.ones(1, dtype=np.bool_))
    assert law._imem[0, I_HAS_PREV] == 0 and law._fmem[0, F_PREV_PHI] == 0.0  # ...forgotten; the reel's kept
    kept = law.reel_memory()
    assert np.array_equal(kept[0], following[0]) and np.array_equal(kept[1], following[1])
    assert np.array_equal(law._fmem, kept[0]) and np.array_equal(law._imem, kept[1])
    law.reset()
    assert not law.reel_memory()[0].any() and not law.reel_memory()[1].any()
    with pytest.raises(ValueError, match="applied needs 1"):
        law.applied(obs, np.zeros((2, 1)))


def test_take_over_and_applied_change_nothing_on_the_rigid_tether() -> None:
    """Without stretch limits the law has no reel memory: taking over is a fresh start, bit for bit."""
    rigid = TetherParams()
    _, followed, obs = _driven(rigid, follow=True)
    fresh = YoYoPolicy(rigid)
    for _ in range(3):
        a, _ = followed.predict(obs)
        b, _ = fresh.predict(obs)
        assert np.array_equal(a, b)
        followed.applied(obs, np.array([[0.5]]))
    assert not followed.reel_memory()[0].any() and not followed.reel_memory()[1].any()
