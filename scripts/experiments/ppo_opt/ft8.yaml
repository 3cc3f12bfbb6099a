env_id: TetherLibrationCapture-v0
base_policy: none
reward: null
interface_kind: target_length
target_range: 500.0
cap_share: 0.9
kickstart: optimal
kickstart_reference: runs/optimal_teacher   # the runs used a 145-state copy of it
kickstart_epochs: 40
net_arch: [256, 256]
learning_rate: 1.0e-4
log_std_init: -3.0
total_timesteps: 3_000_000
eval_every: 250_000
checkpoint_every: 0
n_steps: 2048
batch_size: 8192
learning_rate_half_life: 500_000
