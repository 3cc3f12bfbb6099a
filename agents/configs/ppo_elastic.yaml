# The learned policy for the elastic tether (the shipped `ppo_elastic` policy):
#   tether-rl train --config agents/configs/ppo_elastic.yaml
# Laid over the shipped defaults (the kickstarted yoyo_finish hybrid, agents/configs/ppo_default.yaml): the
# same learning problem on the elastic tether, on the env's stepping reel, with the agent's reel commands
# stepped by at most 2.1e-4 m/s^2 per control step: baselines.stretch_limits.interface_step_limit at 800 m,
# the shortest length the +-200 m target range reaches (the stacked axial ringing of steps every 10 s stays
# inside the tension that the interface's deployment cap leaves). The law that finishes applies its own
# stretch limits.
env:
  tether_model: elastic
accel_step_limit: 2.1e-4
