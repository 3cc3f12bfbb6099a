# Shipped PPO configuration: `tether-rl train` with no options trains with this file,
# and it is the one that produced agents/models/ppo_default/. Every key is a field of
# agents.learning.config.TrainConfig (see its docstrings); these values are TrainConfig's defaults
# (tests/agents/test_config.py pins the two equal). It lists every key PPO uses; the keys only other
# algorithms use (RecurrentPPO's LSTM, the off-policy replay buffer) are in their files (sac.yaml, ...).
# A file given with `--config` is laid over this one: keys it leaves out keep these values.

# -- run
total_timesteps: 2_000_000
seed: 0
n_envs: 32
scenario: paper
env_id: TetherLibration-v0  # the hybrid learns on v0 through its own objective wrapper
base_policy: yoyo_finish   # "yoyo_finish" (hybrid: the yo-yo law finishes) or "none" (the env's reward)
roll_cost: 3.0             # "yoyo_finish" only: per-step charge on the log roll amplitude (its capture-time objective)
termination_penalty: 12.0  # "yoyo_finish" only: extra cost (orbits) of an episode ended early
accel_step_limit: 0.0      # m/s^2 per control step of the agent's reel commands (0: none; for the elastic tether)
interface_kind: target_length  # the agent asks for a tether length ("reel_command": the env's reel command)
target_range: 200.0        # m: the target-length output +-1 asks for L_nom +- this
cap_share: 0.75            # share of the static tension a deployment command may use
torch_threads: 1
kickstart: pump            # start from the smooth pump law (behaviour cloning), then PPO ("none": from scratch)
kickstart_reference: ""    # kickstart "optimal" only: a `tether-rl optimal --reference flyable` run
kickstart_steps: 4096
kickstart_epochs: 20

# -- PPO (Stable-Baselines3)
algo: PPO                  # or SAC, TQC, CrossQ, RecurrentPPO: their shipped files are sac.yaml, ...
n_steps: 512
batch_size: 2048
n_epochs: 5
gamma: 0.999
gae_lambda: 0.98
learning_rate: 3.0e-4
learning_rate_half_life: 0   # timesteps over which the learning rate halves (0: constant)
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
net_arch: [64, 64]
log_std_init: -2.0

# -- reward normalization (SB3 VecNormalize; its statistics are saved with the model)
normalize_reward: true
clip_reward: 100.0         # clip of the normalized reward (also caps the termination penalty)

# -- evaluation on the fixed validation set, and checkpoints
eval_every: 250_000
eval_episodes: 100
eval_seed: 900_000
checkpoint_every: 500_000

# -- overrides of tether_env.TetherParams fields (e.g. control_interval: 10.0)
env: {}
# -- overrides of tether_env.RewardConfig fields (the hybrid learns its own objective; these score validation)
reward:
  roll_weight: 0.35
  pitch_weight: 0.15
  length_weight: 0.1
  uncaptured_weight: 0.4

# -- sensing: "state" shows the agent the exact state; "measured" the sensors' readings through an estimator
observation_mode: state
# -- overrides of tether_env.SensorParams fields (observation_mode measured only)
sensor: {}
# -- "kalman" or "difference" with observation_mode measured; "none" with state
estimator: none
