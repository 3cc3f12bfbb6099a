env_id: TetherLibrationCapture-v0
base_policy: none
kickstart: none
learning_rate: 3.0e-4
log_std_init: -2.0
total_timesteps: 4_000_000
eval_every: 250_000
eval_episodes: 50
checkpoint_every: 500_000
reward:
  roll_cost: 0.0
  pitch_cost: 0.0
  length_cost: 0.0
