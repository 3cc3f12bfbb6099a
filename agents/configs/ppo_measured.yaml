# The shipped hybrid config trained on measured angles: `tether-rl train --config agents/configs/ppo_measured.yaml`.
# Laid over the shipped defaults (agents/configs/ppo_default.yaml): only what differs is listed here.
# The env reads the angles with 1e-3 rad of white noise (exact reel encoder, 300 s of readings before t = 0);
# the extended Kalman filter (tether_env.EstimatedState) turns them into the state observation the agent, the
# hybrid's hand-over test and the validation runs see.
observation_mode: measured
sensor:
  angle_noise_std: 1.0e-3
estimator: kalman
