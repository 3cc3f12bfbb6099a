# The PPO run taught by the optimum (the `ppo_opt` policy, not shipped yet: see docs/experiment-log.md, rounds 5, 6
# and 8; the best student so far, 41 % validation success, came from these settings):
#   tether-rl optimal --reference flyable --seed 500000 --episodes 300 --policies yoyo --out runs/optimal_teacher
#   tether-rl train --config agents/configs/ppo_opt.yaml --out runs/ppo_opt
# Laid over the shipped defaults (agents/configs/ppo_default.yaml): only what differs is listed here.
# The teacher is the flyable optimal reference on "paper" states of seeds 500,000-500,299 (apart from the
# benchmark's 10,000-10,999 and the validation's 900,000-): the policy's mean is fitted to its actions on the
# env's own observations (kickstart "optimal"; through the target-length interface, each label is the target
# whose PD law asks for the reference's length acceleration), then PPO fine-tunes on TetherLibrationCapture-v0's
# reward. The target range spans the stops (500 m) and the deployment cap keeps 10 % of the static tension, as
# the flyable reference does; no law, pump or solver acts at run time.
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward (tether_env.envs.capture.CAPTURE_REWARD), no overrides
interface_kind: target_length
target_range: 500.0
cap_share: 0.9
kickstart: optimal
kickstart_reference: runs/optimal_teacher
kickstart_epochs: 40
net_arch: [256, 256]
learning_rate: 1.0e-4
log_std_init: -3.0
# Training that holds its best (as ppo_e2e.yaml): 4x the samples an update and a rate halving every 0.5M steps.
total_timesteps: 3_000_000
eval_every: 250_000
n_steps: 2048
batch_size: 8192
learning_rate_half_life: 500_000
