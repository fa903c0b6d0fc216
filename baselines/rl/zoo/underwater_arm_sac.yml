# rl-zoo3 SAC hyperparameters for the underwater-arm benchmark (docs/rl.md, "rl-zoo3"):
#
#   python -m rl_zoo3.train --algo sac --env UnderwaterArmRandom-v0 --gym-packages underwater_arm \
#       -conf baselines/rl/zoo/underwater_arm_sac.yml --env-kwargs max_episode_steps:2000 frame_skip:5 \
#       hydrodynamic_info:False --seed 1
UnderwaterArmRandom-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"
