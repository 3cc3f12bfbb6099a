# RL Baselines3 Zoo hyperparameters for the end-to-end problem, TetherLibrationCapture-v0: the same PPO run as
# `tether-rl train --config agents/configs/ppo_e2e.yaml` (tests/agents/test_rl_zoo.py pins the values equal).
#
#   python -m rl_zoo3.train --algo ppo --env TetherLibrationCapture-v0 --gym-packages tether_env \
#       -conf agents/configs/rl_zoo/ppo.yml --seed 0
#
# RL Zoo builds its envs with gym.make (one per n_envs, DummyVecEnv); tether-rl train steps the same env in
# one compiled batch. The MDP (dynamics, limits, interface, reward, episode end) and the PPO settings are the
# same; tether-rl train also kickstarts from the pump law (kickstart: pump), which RL Zoo does not do, and halves
# its learning rate every 0.5M steps (learning_rate_half_life), where RL Zoo's stays 1e-4 (its schedules are linear).
TetherLibrationCapture-v0:
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  n_steps: 2048
  batch_size: 8192
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "{'norm_obs': False, 'norm_reward': True, 'clip_reward': 100.0}"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-3.0)"
