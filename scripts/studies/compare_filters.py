#!/usr/bin/env python
"""Extended against linear Kalman filter on the same runs: accuracy and consistency.

Monte-Carlo runs from "paper"-scenario librations (roll up to 0.2 rad, pitch up to 0.1 rad,
random phases, 950-1,050 m) under a yo-yo-like length profile, simulated with the env's
integrator and read with white angle noise; each filter starts from the t = 0 reading alone.
Prints, per filter and process noise, the RMS estimation errors of the angles, rates and
equivalent amplitudes after 1 and 2 orbits, and the mean NEES of the 4 libration components
(consistent: inside the 99.9 % chi-square band printed with it).

    python scripts/studies/compare_filters.py --runs 200 --noise 1e-3
"""

from __future__ import annotations

import argparse
import math
from statistics import NormalDist

import numpy as np

from tether_env.params import TetherParams
from tether_env.physics.rigid import linear_mode_state
from tether_env.physics.rigid_integrator import integrate
from tether_env.sensing.kalman import LibrationFilter, length_accel_law
from tether_env.sensing.sensors import Sensor, SensorParams

PARAMS = TetherParams()
OMEGA = PARAMS.orbit_rate
DT = PARAMS.control_interval


def reeling(k: int, state: np.ndarray) -> np.ndarray:
    """Every 320 steps: deploy at +1 for 200 s, brake; half a cycle later retract and slow down at +1."""
    phase = k % 320
    if phase < 20 or 160 < phase <= 180:
        return np.ones(state.shape[0])
    if phase == 160:
        return np.full(state.shape[0], -0.43)
    rate, length = state[:, 5], state[:, 4]
    return np.where(
        rate > 0,
        np.clip(-rate / (PARAMS.brake_accel_limit * DT), -1, 0),
        np.clip(-rate / (PARAMS.deploy_accel_gain * length * DT), 0, 1),
    )


def chi2_band(dof: int, tail: float) -> tuple[float, float]:
    z = NormalDist().inv_cdf(1 - tail / 2)
    c = 2.0 / (9.0 * dof)
    return dof * (1 - c - z * math.sqrt(c)) ** 3, dof * (1 - c + z * math.sqrt(c)) ** 3


def amplitudes(x: np.ndarray) -> np.ndarray:
    return np.stack(
        [np.hypot(x[:, 0], x[:, 1] / (math.sqrt(3) * OMEGA)), np.hypot(x[:, 2], x[:, 3] / (2 * OMEGA))], axis=1
    )


def evaluate(model: str, accel_noise: float, noise: float, runs: int, seed: int) -> dict[int, dict[str, float]]:
    rng = np.random.default_rng(seed)
    truth = np.ascontiguousarray(
        linear_mode_state(
            rng.uniform(0, 0.2, runs), rng.uniform(0, 2 * math.pi, runs),
            rng.uniform(0, 0.1, runs), rng.uniform(0, 2 * math.pi, runs),
            rng.uniform(950, 1050, runs), OMEGA,
        )
    )  # fmt: skip
    sensor = SensorParams(angle_noise_std=noise, history=0.0)
    everyone = np.ones(runs, dtype=np.bool_)
    sens = Sensor(sensor, runs)
    for i in range(runs):
        sens.seed(i, seed + i)
    sens.start_episodes(everyone)
    filt = LibrationFilter(PARAMS, sensor, runs, model=model, angle_accel_noise=accel_noise)
    filt.reset(sens.sample(truth, everyone))
    orbit = round(PARAMS.orbit_period / DT)
    out: dict[int, dict[str, float]] = {}
    for k in range(1, 2 * orbit + 1):
        gain, offset = length_accel_law(reeling(k, truth), PARAMS)
        integrate(truth, gain, offset, OMEGA, DT, PARAMS.physics_substep, stop_on_slack=False)
        est, cov = filt.update(sens.sample(truth, everyone), gain, offset)
        if k % orbit == 0:
            err = (est - truth)[:, :4]
            rms = np.sqrt(np.mean(err**2, axis=0))
            amp = np.sqrt(np.mean((amplitudes(est) - amplitudes(truth)) ** 2, axis=0))
            nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov[:, :4, :4]), err)
            out[k // orbit] = {
                "angle": float(rms[[0, 2]].max()),
                "rate": float(rms[[1, 3]].max()),
                "amplitude": float(amp.max()),
                "nees": float(nees.mean()),
            }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--noise", type=float, default=1e-3, help="white angle noise std (rad)")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    low, high = (v / args.runs for v in chi2_band(4 * args.runs, 1e-3))
    print(f"# {args.runs} runs, angle noise {args.noise:g} rad, yo-yo-like reeling; worst of pitch/roll RMS errors")
    print(f"# mean NEES of 4 libration components; consistent inside [{low:.2f}, {high:.2f}]")
    print(f"{'filter':>9} {'q':>7} {'orbit':>5} {'angle rad':>10} {'rate rad/s':>11} {'ampl. rad':>10} {'NEES':>9}")
    for model, q in (("extended", 0.0), ("extended", 1e-9), ("linear", 0.0), ("linear", 1e-7), ("linear", 3e-7)):
        for orbit, r in evaluate(model, q, args.noise, args.runs, args.seed).items():
            print(
                f"{model:>9} {q:7.0e} {orbit:5d} {r['angle']:10.2e} {r['rate']:11.2e} {r['amplitude']:10.2e} "
                f"{r['nees']:9.2f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
