# The learned policy for the elastic tether (the shipped `ppo_elastic` policy):
#   tether-rl train --config agents/configs/ppo_elastic.yaml
# Laid over the shipped defaults (the kickstarted yoyo_finish hybrid, agents/configs/ppo_default.yaml): the
# same learning problem on the elastic tether with the reel's slew limit at the stretch-safe jerk of the 1-D
# stretch model at 1 km (tether_env.stretch_limits: 4.45e-4 m/s^3), the reel hardware option that keeps the
# tension swing of the agent's commands positive; the law that finishes applies its own stretch limits.
env:
  tether_model: elastic
  reel_jerk_limit: 4.45e-4
