"""Register an easy scenario, then run train_shaped.py's main."""
import runpy
import sys

from tether_env.params import SCENARIOS, Scenario

SCENARIOS["easy"] = Scenario(name="easy", roll_amplitude_max=0.04, pitch_amplitude_max=0.02, length_min=990.0,
                             length_max=1010.0)
sys.argv = ["train_shaped.py", *sys.argv[1:]]
runpy.run_path("train_shaped.py", run_name="__main__")
