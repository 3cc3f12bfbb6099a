# PPO from scratch on the end-to-end problem: the PPO run of `tether-rl algorithms` (the benchmark of algorithms
# from scratch), and `tether-rl train --config agents/configs/ppo_scratch.yaml` trains one seed of it. It is laid
# over the shipped defaults (agents/configs/ppo_default.yaml), whose PPO settings it shares; only what differs is
# listed here.
#
# From scratch: no kickstart (no teacher), no yo-yo law (base_policy none). The problem is the end-to-end one of
# ppo_e2e.yaml: TetherLibrationCapture-v0, its own capture-time reward and held-capture episode end.
# Hyperparameters: the shipped PPO run's (32 sub-envs, rollouts of 512 steps, minibatch 2048, 5 epochs, gamma
# 0.999, GAE 0.98, Adam 3e-4, clip 0.2, initial log std -2, 64 x 64 tanh layers), the same as recurrent_ppo.yaml
# less its LSTM, so that the two differ in the recurrence alone. ppo_e2e.yaml's lower learning rate (1e-4) and
# exploration (log std -3) were chosen to fine-tune a kickstarted policy without wearing it away; a policy that
# starts from nothing has to explore.
kickstart: none
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward
