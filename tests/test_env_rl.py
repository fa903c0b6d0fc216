"""stable-baselines3 PPO and SAC run a short learn() on the single and on the batched env.
Kept to a few hundred steps: this checks the plumbing, not learning."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import underwater_arm  # noqa: F401

sb3 = pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO, SAC  # noqa: E402

from underwater_arm.envs import make_sb3_vec_env  # noqa: E402

SHORT = dict(episode_duration=0.1)  # 100-step episodes, so learn() crosses episode ends


def _check_policy(model, env_obs_dim=42):
    obs = np.zeros(env_obs_dim)
    a, _ = model.predict(obs, deterministic=True)
    assert a.shape == (6,) and np.all(np.isfinite(a))


def test_ppo_single_env():
    env = gym.make("UnderwaterArmRandom-v0", **SHORT)
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    _check_policy(model)


def test_ppo_batched_env():
    venv = make_sb3_vec_env("UnderwaterArmRandom-v0", num_envs=4, seed=0, **SHORT)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    assert model.num_timesteps >= 512
    assert len(model.ep_info_buffer) == 0 or all(np.isfinite(e["r"]) for e in model.ep_info_buffer)
    _check_policy(model)


def test_sac_single_env():
    env = gym.make("UnderwaterArm-v0", **SHORT)
    model = SAC("MlpPolicy", env, learning_starts=64, batch_size=32, buffer_size=1000, seed=0, device="cpu",
                policy_kwargs={"net_arch": [32, 32]})
    model.learn(200)
    assert model.num_timesteps >= 200
    _check_policy(model)


def test_sac_batched_env():
    venv = make_sb3_vec_env("UnderwaterArm-v0", num_envs=4, seed=0, **SHORT)
    model = SAC("MlpPolicy", venv, learning_starts=64, batch_size=32, buffer_size=1000, train_freq=1,
                gradient_steps=1, seed=0, device="cpu", policy_kwargs={"net_arch": [32, 32]})
    model.learn(400)
    assert model.num_timesteps >= 400
    _check_policy(model)
