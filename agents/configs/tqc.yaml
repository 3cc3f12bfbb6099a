# TQC from scratch on the end-to-end problem: `tether-rl train --algo TQC` trains with this file (so does
# `--config agents/configs/tqc.yaml`). It is laid over the shipped defaults (agents/configs/ppo_default.yaml) and
# lists every key TQC uses that differs from them; the PPO-only keys there keep their defaults, unused.
#
# From scratch: no kickstart (no teacher), no yo-yo law (base_policy none). The problem is the end-to-end one of
# ppo_e2e.yaml: TetherLibrationCapture-v0, its own capture-time reward and held-capture episode end.
# Hyperparameters: SAC's (sac.yaml: Adam 3e-4, minibatch 256, tau 0.005, one gradient step per transition from
# one env, a learned temperature aiming at entropy -1, 256 x 256 ReLU layers, a 1M-transition buffer, 10,000
# random steps first) with TQC's distributional critics (Kuznetsov et al. 2020; sb3-contrib's defaults): 2
# critics of 25 quantiles each, the top 2 of each dropped from the target (the paper's value for most tasks).
# gamma is this task's, as for the PPO runs: 0.999 (1,000 steps of 10 s = 1.6 orbits; the capture takes 3 to 6 orbits).
# Rewards are normalized as for PPO (VecNormalize; SB3 stores the env's rewards in the buffer and scales a
# sample with the statistics of the moment).
#
# Budget: 500,000 env steps (65 episodes of the 12-orbit horizon); training speed on one core: notes/algo.md.
# agents/configs/rl_zoo/tqc.yml is the same run for RL Baselines3 Zoo.
algo: TQC
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward
kickstart: none
total_timesteps: 500_000
n_envs: 1
eval_every: 50_000
checkpoint_every: 100_000   # each checkpoint keeps the replay buffer (about 120 bytes a transition)

gamma: 0.999
learning_rate: 3.0e-4
batch_size: 256
ent_coef: auto
net_arch: [256, 256]
buffer_size: 1_000_000
learning_starts: 10_000
train_freq: 1
gradient_steps: 1
tau: 0.005
target_entropy: auto
top_quantiles_to_drop_per_net: 2
