# The end-to-end PPO run (the shipped `ppo_e2e` policy): `tether-rl train --config agents/configs/ppo_e2e.yaml`.
# Laid over the shipped defaults (agents/configs/ppo_default.yaml): only what differs is listed here.
# The learning signal is the env's own: TetherLibrationCapture-v0's capture-time reward and held-capture episode end
# (tether_env/env_capture.py). agents/configs/rl_zoo/ppo.yml is the same run for RL Baselines3 Zoo.
env_id: TetherLibrationCapture-v0
base_policy: none
total_timesteps: 20_000_000
reward: null   # the capture env's own reward (tether_env.env_capture.CAPTURE_REWARD), no overrides
