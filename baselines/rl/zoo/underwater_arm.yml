# rl-zoo3 hyperparameters for the underwater-arm benchmark (docs/rl.md, "rl-zoo3").
#
#   python -m rl_zoo3.train --algo ppo --env UnderwaterArmRandom-v0 --gym-packages underwater_arm \
#       -conf baselines/rl/zoo/underwater_arm.yml --env-kwargs max_episode_steps:2000 frame_skip:5 \
#       hydrodynamic_info:False --seed 1
#
# Train on the training-distribution id (random trajectories), never on UnderwaterArm-v0's
# scored episodes. rl-zoo3 vectorises with its own DummyVecEnv/SubprocVecEnv (not the Rust batch:
# use baselines/rl/train.py for that). Do not put a TimeLimit in env_wrapper (its evaluation loop
# never ends); cap the episode with --env-kwargs max_episode_steps:N instead. frame_skip:5 makes the
# agent act every 5 ms (an episode is then 2000 agent steps).
UnderwaterArmRandom-v0:
  n_envs: 16
  n_timesteps: !!float 2e7
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.98}"
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-3.0)"
