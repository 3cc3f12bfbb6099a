# RL Baselines3 Zoo hyperparameters for the end-to-end problem, TetherLibrationCapture-v0: the same RecurrentPPO run as
# `tether-rl train --algo RecurrentPPO` (agents/configs/recurrent_ppo.yaml; tests/agents/test_rl_zoo.py pins the values equal).
#
#   python -m rl_zoo3.train --algo ppo_lstm --env TetherLibrationCapture-v0 --gym-packages tether_env \
#       -conf agents/configs/rl_zoo/ppo_lstm.yml --seed 0
#
# RL Zoo builds its envs with gym.make (one per n_envs, DummyVecEnv); tether-rl train steps the same env in
# one compiled batch. The MDP (dynamics, limits, interface, reward, episode end) and the RecurrentPPO settings are the
# same; neither kickstarts.
TetherLibrationCapture-v0:
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: 'MlpLstmPolicy'
  n_steps: 512
  batch_size: 2048
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "{'norm_obs': False, 'norm_reward': True, 'clip_reward': 100.0}"
  policy_kwargs: "dict(net_arch=dict(pi=[64], vf=[64]), log_std_init=-2.0, lstm_hidden_size=64, n_lstm_layers=1)"
