"""The capture env with the linear target map (zero-mean exploration reaches the env to first order), then
train_shaped.py's main.  Scenario 'easy' is registered too."""
import runpy
import sys

import tether_env.envs.capture as capture
from tether_env.envs.interface import AgentInterface
from tether_env.params import SCENARIOS, Scenario

SCENARIOS["easy"] = Scenario(name="easy", roll_amplitude_max=0.04, pitch_amplitude_max=0.02, length_min=990.0,
                             length_max=1010.0)
capture.capture_interface = lambda params: AgentInterface(params, target_shape="linear")
sys.argv = ["train_shaped.py", *sys.argv[1:]]
runpy.run_path("train_shaped.py", run_name="__main__")
