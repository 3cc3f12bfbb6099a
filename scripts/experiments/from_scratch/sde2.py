"""gSDE exploration (state-dependent noise, resampled every FREQ steps; -1: once per rollout) with
train_shaped.py's potential shaping on the default capture env."""
import runpy
import sys

import agents.learning.training.envs as envs

FREQ = int(sys.argv.pop(1))
_orig = envs.algorithm_kwargs


def kwargs(config):
    return {**_orig(config), "use_sde": True, "sde_sample_freq": FREQ}


envs.algorithm_kwargs = kwargs
sys.argv = ["train_shaped.py", *sys.argv[1:]]
runpy.run_path("train_shaped.py", run_name="__main__")
