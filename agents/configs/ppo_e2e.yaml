# The end-to-end PPO run (the shipped `ppo_e2e` policy): `tether-rl train --config agents/configs/ppo_e2e.yaml`.
# Laid over the shipped defaults (agents/configs/ppo_default.yaml): only what differs is listed here.
# The learning signal is the env's own: TetherLibrationCapture-v0's capture-time reward and held-capture
# episode end (tether_env/envs/capture.py). It starts from the pump law (kickstart: pump, as the default) and
# fine-tunes gently: lower learning rate and exploration than the hybrid's, because the kickstarted policy is
# already good and larger steps wore its precision near capture away (README, "What we tried").
# agents/configs/rl_zoo/ppo.yml is the same MDP and PPO settings for RL Baselines3 Zoo (which has no kickstart,
# and whose learning rate stays constant: its schedules are linear).
# The shipped model (agents/models/ppo_e2e/) was trained before the last three keys (n_steps 512, batch 2048,
# a constant rate; commit 21c5b1b): those runs lost validation success after 1.25-1.5M steps (docs/experiment-log.md,
# round 7); with them a run holds it to 3M.
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward (tether_env.envs.capture.CAPTURE_REWARD), no overrides
learning_rate: 1.0e-4
log_std_init: -3.0
# Each PPO update moves the policy by about the same amount whatever the rate down to ~1e-5 (the clip range at
# log std -3 sets it), and successive updates walk at random: what wears the fine-tuned precision away is the
# number of updates.  So: 4x the samples an update (the same 8 minibatches an epoch), and a rate that halves every
# 0.5M steps, below 1e-5 from ~1.7M, after which the updates no longer move the policy.
n_steps: 2048
batch_size: 8192
learning_rate_half_life: 500_000
