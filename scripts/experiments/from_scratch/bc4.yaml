env_id: TetherLibrationCapture-v0
base_policy: none
reward: null
interface_kind: target_length
target_range: 500.0
cap_share: 0.9
kickstart: optimal
kickstart_reference: /work/exp/bc4/teacher145
kickstart_epochs: 40
net_arch: [256, 256]
learning_rate: 1.0e-4
log_std_init: -3.0
total_timesteps: 16384
eval_every: 16384
checkpoint_every: 0
