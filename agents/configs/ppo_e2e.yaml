# The end-to-end PPO run (the shipped `ppo_e2e` policy): `tether-rl train --config agents/configs/ppo_e2e.yaml`.
# Laid over the shipped defaults (agents/configs/ppo_default.yaml): only what differs is listed here.
# The learning signal is the env's own: TetherLibrationCapture-v0's capture-time reward and held-capture
# episode end (tether_env/envs/capture.py). It starts from the pump law (kickstart: pump, as the default) and
# fine-tunes gently: lower learning rate and exploration than the hybrid's, because the kickstarted policy is
# already good and larger steps wore its precision near capture away (README, "What we tried").
# agents/configs/rl_zoo/ppo.yml is the same MDP and PPO settings for RL Baselines3 Zoo (which has no kickstart).
env_id: TetherLibrationCapture-v0
base_policy: none
reward: null   # the capture env's own reward (tether_env.envs.capture.CAPTURE_REWARD), no overrides
learning_rate: 1.0e-4
log_std_init: -3.0
