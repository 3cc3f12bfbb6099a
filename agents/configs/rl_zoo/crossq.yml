# RL Baselines3 Zoo hyperparameters for the end-to-end problem, TetherLibrationCapture-v0: the same CrossQ run as
# `tether-rl train --algo CrossQ` (agents/configs/crossq.yaml; tests/agents/test_rl_zoo.py pins the values equal).
#
#   python -m rl_zoo3.train --algo crossq --env TetherLibrationCapture-v0 --gym-packages tether_env \
#       -conf agents/configs/rl_zoo/crossq.yml --seed 0
#
# RL Zoo builds its envs with gym.make (one per n_envs, DummyVecEnv); tether-rl train steps the same env in
# one compiled batch. The MDP (dynamics, limits, interface, reward, episode end) and the CrossQ settings are the
# same; neither kickstarts.
TetherLibrationCapture-v0:
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.999
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  target_entropy: 'auto'
  normalize: "{'norm_obs': False, 'norm_reward': True, 'clip_reward': 100.0}"
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], qf=[256, 256]))"
