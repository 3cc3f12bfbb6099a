# CrossQ from scratch on the end-to-end problem: `tether-rl train --algo CrossQ` trains with this file (so does
# `--config agents/configs/crossq.yaml`). It is laid over the shipped defaults (agents/configs/ppo_default.yaml) and
# lists every key CrossQ uses that differs from them; the PPO-only keys there keep their defaults, unused.
#
# From scratch: no kickstart (no teacher), no yo-yo law (base_policy none). The problem is the end-to-end one of
# ppo_e2e.yaml: TetherLibrationCapture-v0, its own capture-time reward and held-capture episode end.
# Hyperparameters: the CrossQ paper's (Bhatt et al. 2024; sb3-contrib's defaults): Adam 1e-3 (betas 0.5, 0.999,
# built in), minibatch 256, one critic step per transition from one env and an actor step every third (sb3-contrib's
# policy_delay, fixed), batch renormalization in actor and critics and no target networks (so no tau), a learned
# temperature aiming at entropy -1, a 1M-transition buffer, 10,000 uniformly random steps first. The critics are
# 256 x 256 (the paper's are 2048 wide; sb3-contrib's 1024): on a CPU a 2048-wide critic step takes some 50 times
# longer, and this task has 13 features and one action. gamma is this task's, as for the PPO runs: 0.999 (1,000
# steps of 10 s = 1.6 orbits; the capture takes 3 to 6 orbits). Rewards are normalized as for PPO (VecNormalize).
#
# Budget: 300,000 env steps (39 episodes of the 12-orbit horizon: CrossQ needs fewer samples than SAC, the
# paper's point); training speed on one core: notes/algo.md.
# agents/configs/rl_zoo/crossq.yml is the same run for RL Baselines3 Zoo.
algo: CrossQ
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward
kickstart: none
total_timesteps: 300_000
n_envs: 1
eval_every: 50_000
checkpoint_every: 100_000   # each checkpoint keeps the replay buffer (about 120 bytes a transition)

gamma: 0.999
learning_rate: 1.0e-3
batch_size: 256
ent_coef: auto
net_arch: [256, 256]
buffer_size: 1_000_000
learning_starts: 10_000
train_freq: 1
gradient_steps: 1
target_entropy: auto
