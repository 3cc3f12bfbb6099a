"""gSDE exploration (state-dependent, held for sde_sample_freq steps) on top of linear.py's setup."""
import runpy
import sys

import agents.learning.training.envs as envs

FREQ = int(sys.argv.pop(1))
_orig = envs.algorithm_kwargs


def kwargs(config):
    return {**_orig(config), "use_sde": True, "sde_sample_freq": FREQ}


envs.algorithm_kwargs = kwargs
sys.argv = ["linear.py", *sys.argv[1:]]
runpy.run_path("linear.py", run_name="__main__")
