#!/usr/bin/env python
"""Speed benchmark of the tether environment.

Prints, measured side by side in one run (repeated trials interleaved, medians reported):

(a) single-env ``step()`` of ``TetherLibration-v0`` through ``gym.make`` at default settings
    against ``Pendulum-v1`` through ``gym.make``, as a ratio (target <= 1.5);
(b) the batched RK4 integrator in nanoseconds per environment per RK4 substep at
    N = 1, 1,000 and 10,000 on one core (target <= 150 ns at N = 1,000), beside a pure-numpy
    vectorized RK4 of the same equations (``dynamics.libration_accelerations`` on arrays);
(c) for reference, the native vector env's ``step()`` per environment at N = 1,000.

Run: ``python scripts/speed/bench_env_speed.py`` (about a minute; ``--quick`` for a smoke run).
"""

from __future__ import annotations

from timing import interleaved, pin_to_one_core  # first: single-threaded numpy and numba

# isort: split
import argparse
import math
import platform
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import tether_env  # noqa: F401  (registers TetherLibration-v0)
from tether_env.envs.vector import TetherLibrationVectorEnv
from tether_env.params import TetherParams
from tether_env.physics.rigid import libration_accelerations, linear_mode_state, tension_per_mass
from tether_env.physics.rigid_integrator import IntegratorParams, StepResult, integrate, integrate_batch

ENV_TARGET_RATIO = 1.5
KERNEL_TARGET_NS = 150.0


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


# ---------------------------------------------------------------------------
# (a) single-env step() through gym.make
# ---------------------------------------------------------------------------


def env_step_trial(env: gym.Env[Any, Any], actions: list[np.ndarray], seed: int) -> float:
    """Microseconds per step() over ``actions``; the reset before is not timed."""
    env.reset(seed=seed)
    step = env.step
    start = time.perf_counter_ns()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:  # never in practice (see the checks in main); kept for safety
            raise RuntimeError("an episode ended inside a timed block; use fewer --steps")
    return (time.perf_counter_ns() - start) / len(actions) / 1e3


def bench_env_step(trials: int, steps: int) -> dict[str, float]:
    # Zero commands (the work per step does not depend on the command; any open-loop random sequence
    # soon ends the episode at a length stop): a live, librating paper-scenario episode for the whole block.
    actions = [np.zeros(1, dtype=np.float32) for _ in range(steps)]
    tether = gym.make("TetherLibration-v0")
    # Pendulum's registered 200-step TimeLimit would put resets inside the timed block: raise it,
    # keeping the same wrapper stack (TimeLimit, OrderEnforcing, PassiveEnvChecker).
    pendulum = gym.make("Pendulum-v1", max_episode_steps=10 * steps)
    tether_raw = tether.unwrapped
    pendulum_raw = pendulum.unwrapped
    for env in (tether, pendulum):  # warm up (JIT compile / cache load, passive checker's first calls)
        env_step_trial(env, actions[:100], seed=0)
    seeds = iter(range(10**6))
    return interleaved(
        {
            "tether": lambda: env_step_trial(tether, actions, next(seeds) % 100),
            "pendulum": lambda: env_step_trial(pendulum, actions, next(seeds) % 100),
            "tether_raw": lambda: env_step_trial(tether_raw, actions, next(seeds) % 100),
            "pendulum_raw": lambda: env_step_trial(pendulum_raw, actions, next(seeds) % 100),
        },
        trials,
    )


# ---------------------------------------------------------------------------
# (b) the batched integrator
# ---------------------------------------------------------------------------


def numpy_rk4(
    state: np.ndarray,
    gain: np.ndarray,
    offset: np.ndarray,
    omega: float,
    n_substeps: int,
    dt: float,
    min_length: float,
    max_length: float,
    angle_limit: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pure-numpy vectorized RK4 of the same equations with the same per-substep checks as the kernel.

    Returns (min_tension, event, elapsed); ``state`` is updated in place.
    """
    th, thd, ph, phd, ln, lnd = (state[:, k].copy() for k in range(6))
    lowest = tension_per_mass(th, thd, ph, phd, ln, gain * ln + offset, omega)
    event = np.where(lowest < 0.0, 1, 0).astype(np.int8)
    alive = event == 0
    steps = np.zeros(len(th))
    h = 0.5 * dt
    s = dt / 6.0
    for _ in range(n_substeps):
        a1, b1 = libration_accelerations(th, thd, ph, phd, ln, lnd, omega)
        c1 = gain * ln + offset
        t2, td2, p2, pd2, l2, ld2 = th + h * thd, thd + h * a1, ph + h * phd, phd + h * b1, ln + h * lnd, lnd + h * c1
        a2, b2 = libration_accelerations(t2, td2, p2, pd2, l2, ld2, omega)
        c2 = gain * l2 + offset
        t3, td3, p3, pd3, l3, ld3 = th + h * td2, thd + h * a2, ph + h * pd2, phd + h * b2, ln + h * ld2, lnd + h * c2
        a3, b3 = libration_accelerations(t3, td3, p3, pd3, l3, ld3, omega)
        c3 = gain * l3 + offset
        t4, td4, p4, pd4, l4, ld4 = (
            th + dt * td3, thd + dt * a3, ph + dt * pd3, phd + dt * b3, ln + dt * ld3, lnd + dt * c3,
        )  # fmt: skip
        a4, b4 = libration_accelerations(t4, td4, p4, pd4, l4, ld4, omega)
        c4 = gain * l4 + offset
        th = np.where(alive, th + s * (thd + 2.0 * td2 + 2.0 * td3 + td4), th)
        thd = np.where(alive, thd + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4), thd)
        ph = np.where(alive, ph + s * (phd + 2.0 * pd2 + 2.0 * pd3 + pd4), ph)
        phd = np.where(alive, phd + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4), phd)
        ln = np.where(alive, ln + s * (lnd + 2.0 * ld2 + 2.0 * ld3 + ld4), ln)
        lnd = np.where(alive, lnd + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4), lnd)
        steps += alive
        tension = tension_per_mass(th, thd, ph, phd, ln, gain * ln + offset, omega)
        lowest = np.where(alive, np.minimum(lowest, tension), lowest)
        code = np.select(
            [
                tension < 0.0,
                (ln < min_length) | (ln > max_length),
                (np.abs(th) > angle_limit) | (np.abs(ph) > angle_limit),
            ],
            [1, 2, 3],
            0,
        )
        event = np.where(alive, code, event).astype(np.int8)
        alive &= event == 0
    state[:] = np.stack([th, thd, ph, phd, ln, lnd], axis=1)
    return lowest, event, steps * dt


class IntegratorCase:
    """A batch of N librating systems from the paper scenario, a mix of commands, one control interval per call."""

    def __init__(self, n: int, params: TetherParams, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.params = params
        self.n = n
        self.omega = params.orbit_rate
        self.initial = np.ascontiguousarray(
            linear_mode_state(
                rng.uniform(0, 0.2, n), rng.uniform(0, 2 * math.pi, n),
                rng.uniform(0, 0.1, n), rng.uniform(0, 2 * math.pi, n),
                rng.uniform(900, 1100, n), self.omega,
            )
        )  # fmt: skip
        # small deployments and brakings that keep every system inside its limits for the whole trial
        command = rng.uniform(-0.005, 0.005, n)
        self.gain = np.where(command > 0, command * params.deploy_accel_gain, 0.0)
        self.offset = np.where(command < 0, command * 1e-4, 0.0)
        self.substeps = params.substeps_per_step
        self.dt = params.control_interval / self.substeps
        self.active = np.ones(n, dtype=np.bool_)
        self.out = StepResult(np.zeros(n), np.zeros(n, dtype=np.int8), np.zeros(n))
        self.kernel_params = IntegratorParams(
            self.omega, self.substeps, self.dt, params.min_length, params.max_length, params.angle_limit, 0.0
        )
        self.state = self.initial.copy()
        self.events_seen = 0

    def restart(self) -> None:
        self.state[:] = self.initial

    def kernel(self) -> None:
        integrate_batch(self.state, self.gain, self.offset, self.active, self.kernel_params, self.out)
        self.events_seen += int(np.count_nonzero(self.out.event))

    def public(self) -> None:
        p = self.params
        res = integrate(
            self.state, self.gain, self.offset, self.omega, p.control_interval, p.physics_substep,
            p.min_length, p.max_length, p.angle_limit,
        )  # fmt: skip
        self.events_seen += int(np.count_nonzero(res.event))

    def numpy(self) -> None:
        p = self.params
        _, event, _ = numpy_rk4(
            self.state, self.gain, self.offset, self.omega, self.substeps, self.dt,
            p.min_length, p.max_length, p.angle_limit,
        )  # fmt: skip
        self.events_seen += int(np.count_nonzero(event))


def ns_per_env_substep(case: IntegratorCase, method: Callable[[], None], calls: int) -> float:
    case.restart()
    start = time.perf_counter_ns()
    for _ in range(calls):
        method()
    elapsed = time.perf_counter_ns() - start
    return elapsed / (calls * case.n * case.substeps)


def calls_for(case: IntegratorCase, method: Callable[[], None], budget_s: float) -> int:
    case.restart()
    start = time.perf_counter()
    method()
    once = max(time.perf_counter() - start, 1e-7)
    return max(1, min(int(budget_s / once), 500))


def check_numpy_reference(params: TetherParams) -> float:
    """Largest relative difference between the numpy reference and the kernel after 100 control intervals."""
    a, b = IntegratorCase(200, params, seed=5), IntegratorCase(200, params, seed=5)
    for _ in range(100):
        a.kernel()
        b.numpy()
    assert a.events_seen == 0 and b.events_seen == 0
    scale = np.array([0.2, 1e-3, 0.2, 1e-3, 1000.0, 1.0])
    return float(np.max(np.abs(a.state - b.state) / scale))


def bench_integrator(sizes: list[int], trials: int, budget_s: float) -> dict[int, dict[str, float]]:
    params = TetherParams()
    out: dict[int, dict[str, float]] = {}
    for n in sizes:
        case = IntegratorCase(n, params)
        methods = {"kernel": case.kernel, "integrate()": case.public, "numpy": case.numpy}
        for m in methods.values():  # warm up: JIT (or cache load) and numpy's first calls
            m()
        calls = {name: calls_for(case, m, budget_s) for name, m in methods.items()}

        def timer(method: Callable[[], None], n_calls: int, case: IntegratorCase = case) -> Callable[[], float]:
            return lambda: ns_per_env_substep(case, method, n_calls)

        out[n] = interleaved({name: timer(m, calls[name]) for name, m in methods.items()}, trials)
        if case.events_seen:
            raise RuntimeError(f"{case.events_seen} integrator events during the N={n} timing; the trial is not steady")
    return out


# ---------------------------------------------------------------------------
# (c) the vector env
# ---------------------------------------------------------------------------


def bench_vector_env(n: int, trials: int, steps: int) -> float:
    venv = TetherLibrationVectorEnv(n)
    actions = np.random.default_rng(1).uniform(-0.001, 0.05, (steps, n, 1)).astype(np.float32)
    venv.reset(seed=0)
    venv.step(actions[0])

    def trial() -> float:
        venv.reset(seed=0)
        start = time.perf_counter_ns()
        for a in actions:
            venv.step(a)
        return (time.perf_counter_ns() - start) / (steps * n) / 1e3

    return interleaved({"vector": trial}, trials)["vector"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=15, help="interleaved trials per measurement (median)")
    parser.add_argument("--steps", type=int, default=3000, help="env steps per trial in (a)")
    parser.add_argument("--budget", type=float, default=0.15, help="seconds per integrator trial in (b)")
    parser.add_argument("--quick", action="store_true", help="a smoke run: 3 trials, short blocks")
    args = parser.parse_args(argv)
    if args.quick:
        args.trials, args.steps, args.budget = 3, 300, 0.02

    pinned = pin_to_one_core()
    import numba

    print(f"# tether-rl env speed: {cpu_name()}, {pinned}")
    print(f"# python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"gymnasium {gym.__version__}")  # fmt: skip
    print(f"# {args.trials} interleaved trials per figure, medians\n")

    env = bench_env_step(args.trials, args.steps)
    ratio = env["tether"] / env["pendulum"]
    print(f"(a) single-env step() through gym.make, default settings ({args.steps} steps per trial)")
    print(f"    TetherLibration-v0  {env['tether']:7.2f} us/step   (unwrapped {env['tether_raw']:.2f} us)")
    print(f"    Pendulum-v1         {env['pendulum']:7.2f} us/step   (unwrapped {env['pendulum_raw']:.2f} us)")
    verdict = "meets" if ratio <= ENV_TARGET_RATIO else "MISSES"
    print(f"    ratio tether / pendulum = {ratio:.2f}  ({verdict} the target <= {ENV_TARGET_RATIO})\n")

    params = TetherParams()
    agreement = check_numpy_reference(params)
    sizes = [1, 1000, 10000]
    integ = bench_integrator(sizes, args.trials, args.budget)
    print(
        f"(b) batched RK4 integrator, ns per environment per RK4 substep, one core "
        f"({params.substeps_per_step} substeps of {params.physics_substep:g} s per call = one control interval)"
    )
    print(f"    {'N':>6}  {'kernel':>9}  {'integrate()':>11}  {'numpy RK4':>10}  {'numpy / kernel':>14}")
    for n in sizes:
        r = integ[n]
        ratio_n = r["numpy"] / r["kernel"]
        print(f"    {n:>6}  {r['kernel']:9.1f}  {r['integrate()']:11.1f}  {r['numpy']:10.1f}  {ratio_n:14.1f}")
    k = integ[1000]["kernel"]
    verdict = "meets" if k <= KERNEL_TARGET_NS else "MISSES"
    print(f"    N = 1,000 kernel: {k:.1f} ns ({verdict} the target <= {KERNEL_TARGET_NS:g} ns)")
    print(f"    numpy reference agrees with the kernel to {agreement:.1e} (relative, 1,000 s of libration)\n")

    per_env = bench_vector_env(1000, max(3, args.trials // 3), max(20, args.steps // 30))
    print("(c) native vector env step(), N = 1,000")
    print(f"    {per_env:.3f} us per environment-step ({1e6 / per_env / 1e6:.2f} M env-steps/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
