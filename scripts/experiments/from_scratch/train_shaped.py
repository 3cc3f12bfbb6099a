"""Experiment: potential-based shaping on TetherLibrationCapture-v0, PPO from scratch.

    PYTHONPATH=/work/snap_limit python train_shaped.py WEIGHT FLOOR -- <tether-rl train args>

Adds F = Phi(s') - Phi(s) to each step's reward of the training env (validation scores the unshaped task),
Phi(obs) = -WEIGHT * (3 l(A_roll) + 1.5 l(A_pitch) + l(|dL|)), l(x) = ln(max(x, FLOOR b) / b) from the capture
env's log-amplitude features.  On an episode end s' is the terminal observation.
"""
import math
import sys

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

import agents.learning.training.envs as envs

WEIGHT, FLOOR = float(sys.argv[1]), float(sys.argv[2])
MODE = sys.argv[3] if sys.argv[3] != "--" else "sum"
LN20, LN51 = math.log(20.0), math.log1p(50.0)


def potential(obs):
    obs = np.asarray(obs, dtype=np.float64).reshape(-1, 13)
    floor = math.log(FLOOR)
    roll = np.maximum(obs[:, 8] * LN20, floor)
    pitch = np.maximum(obs[:, 11] * LN20, floor)
    err_over_b = np.expm1(np.abs(obs[:, 12]) * LN51)
    length = np.log(np.maximum(err_over_b, FLOOR))
    if MODE == "max":  # ~ the optimal time to go: orbits per e-fold of the largest excess over its bound
        return -WEIGHT * np.maximum(np.maximum(roll, pitch), length)
    return -WEIGHT * (3.0 * roll + 1.5 * pitch + length)


class PotentialShaping(VecEnvWrapper):
    def reset(self):
        obs = self.venv.reset()
        self.phi = potential(obs)
        return obs

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        nxt = obs.copy()
        for i, done in enumerate(dones):
            if done:
                nxt[i] = infos[i]["terminal_observation"]
        phi_next = potential(nxt)
        shaped = reward + (phi_next - self.phi).astype(np.float32)
        self.phi = potential(obs)
        return obs, shaped, dones, infos


_orig = envs.wrap_normalization


def wrap(venv, config):
    return _orig(PotentialShaping(venv), config)


envs.wrap_normalization = wrap

from agents.app.cli import main  # noqa: E402

sys.exit(main(sys.argv[sys.argv.index("--") + 1:]))
