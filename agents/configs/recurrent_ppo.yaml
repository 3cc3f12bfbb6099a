# RecurrentPPO from scratch on the end-to-end problem: `tether-rl train --algo RecurrentPPO` trains with this file
# (so does `--config agents/configs/recurrent_ppo.yaml`). It is laid over the shipped defaults
# (agents/configs/ppo_default.yaml), whose PPO settings it shares; only what differs is listed here.
#
# From scratch: no kickstart (no teacher), no yo-yo law (base_policy none). The problem is the end-to-end one of
# ppo_e2e.yaml: TetherLibrationCapture-v0, its own capture-time reward and held-capture episode end.
# Hyperparameters: the shipped PPO run's (32 sub-envs, rollouts of 512 steps, minibatch 2048, 5 epochs, gamma
# 0.999, GAE 0.98, Adam 3e-4, clip 0.2, initial log std -2) with RL Zoo's recurrent policy for continuous
# control (rl_zoo3's ppo_lstm.yml): an LSTM of 64 units for the policy and one for the value, then one hidden
# layer of 64. The observation is the full state, so the LSTM has nothing to remember that the features do not
# show: this run is the recurrent baseline for the measured-angle problem (observation_mode: measured on
# TetherLibration-v0), where it might.
#
# Budget: 2,000,000 env steps, as the PPO runs; training speed on one core: notes/algo.md.
# agents/configs/rl_zoo/ppo_lstm.yml is the same run for RL Baselines3 Zoo.
algo: RecurrentPPO
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward
kickstart: none
total_timesteps: 2_000_000

net_arch: [64]
lstm_hidden_size: 64
n_lstm_layers: 1
