"""A single-file torch PPO in CleanRL's style (ppo_continuous_action.py's algorithm: GAE, clipped
surrogate and value loss, advantage normalisation, one state-independent log-std), stepping the
Rust batch directly through Gymnasium's vector API, for the throughput comparison of
benchmarks/bench_train.py (docs/rl.md, "CleanRL"). Written from the algorithm's description;
no CleanRL code.

The batch uses Gymnasium's NEXT_STEP autoreset: the step after an env finished is its reset step
(reward 0, action ignored), so that transition is masked out of the loss.

    python benchmarks/cleanrl_style_ppo.py --total-timesteps 200000 [--num-envs 64] [--num-steps 128]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

import underwater_arm  # noqa: F401  (registers the ids)


def layer(i, o, std=np.sqrt(2)):
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.zeros_(lin.bias)
    return lin


class Agent(nn.Module):
    def __init__(self, d, n, hidden=64):
        super().__init__()
        self.critic = nn.Sequential(layer(d, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(), layer(hidden, 1, 1.0))
        self.actor = nn.Sequential(layer(d, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(), layer(hidden, n, 0.01))
        self.logstd = nn.Parameter(torch.zeros(1, n))

    def dist(self, x):
        mu = self.actor(x)
        return torch.distributions.Normal(mu, self.logstd.expand_as(mu).exp())


def train(total_timesteps: int, num_envs: int = 64, num_steps: int = 128, minibatch: int = 2048, epochs: int = 5,
          lr: float = 3e-4, gamma: float = 0.99, lam: float = 0.95, clip: float = 0.2, seed: int = 0,
          env_id: str = "UnderwaterArmRandom-v0") -> float:
    """Train and return the end-to-end env-steps/s (after the first iteration, like the SB3 timing)."""
    torch.manual_seed(seed)
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", hydrodynamic_info=False)
    d, n = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    agent = Agent(d, n)
    opt = torch.optim.Adam(agent.parameters(), lr=lr, eps=1e-5)
    T, N = num_steps, num_envs
    obs_b = torch.zeros(T, N, d)
    act_b = torch.zeros(T, N, n)
    logp_b = torch.zeros(T, N)
    rew_b = torch.zeros(T, N)
    done_b = torch.zeros(T, N)
    val_b = torch.zeros(T, N)
    valid_b = torch.zeros(T, N)
    o, _ = envs.reset(seed=seed)
    obs = torch.as_tensor(o, dtype=torch.float32)
    done = torch.zeros(N)
    was_done = np.zeros(N, dtype=bool)
    iters = max(2, total_timesteps // (T * N) + 1)
    t0 = None
    for it in range(iters):
        if it == 1:
            t0 = time.perf_counter()
        for t in range(T):
            obs_b[t], done_b[t] = obs, done
            valid_b[t] = torch.as_tensor(~was_done, dtype=torch.float32)
            with torch.no_grad():
                dist = agent.dist(obs)
                a = dist.sample()
                logp_b[t] = dist.log_prob(a).sum(1)
                val_b[t] = agent.critic(obs).squeeze(1)
            act_b[t] = a
            o, r, term, trunc, _ = envs.step(np.clip(a.numpy(), -1, 1))
            rew_b[t] = torch.as_tensor(r, dtype=torch.float32)
            was_done = term | trunc
            obs = torch.as_tensor(o, dtype=torch.float32)
            done = torch.as_tensor(term, dtype=torch.float32)
        with torch.no_grad():
            nxt = agent.critic(obs).squeeze(1)
            adv = torch.zeros(T, N)
            last = torch.zeros(N)
            end_next = torch.as_tensor(was_done, dtype=torch.float32)
            for t in reversed(range(T)):
                # bootstrap unless the env terminated (a truncated episode bootstraps from its
                # final observation); cut the λ-chain at any episode end
                nv, nd, ne = (nxt, done, end_next) if t == T - 1 else (val_b[t + 1], done_b[t + 1], 1 - valid_b[t + 1])
                delta = rew_b[t] + gamma * nv * (1 - nd) - val_b[t]
                last = delta + gamma * lam * (1 - ne) * last
                adv[t] = last
            ret = adv + val_b
        bo, ba, bl, badv, bret, bv = (x.reshape(T * N, *x.shape[2:]) for x in (obs_b, act_b, logp_b, adv, ret, valid_b))
        idx = np.arange(T * N)
        for _ in range(epochs):
            np.random.shuffle(idx)
            for s in range(0, T * N, minibatch):
                mb = idx[s:s + minibatch]
                dist = agent.dist(bo[mb])
                ratio = (dist.log_prob(ba[mb]).sum(1) - bl[mb]).exp()
                m = bv[mb]
                a_ = (badv[mb] - badv[mb].mean()) / (badv[mb].std() + 1e-8)
                pg = torch.max(-a_ * ratio, -a_ * ratio.clamp(1 - clip, 1 + clip))
                vl = 0.5 * (agent.critic(bo[mb]).squeeze(1) - bret[mb]) ** 2
                loss = ((pg + 0.5 * vl) * m).sum() / m.sum().clamp(min=1)
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                opt.step()
    envs.close()
    return (iters - 1) * T * N / (time.perf_counter() - t0)


def throughput(steps: int, num_envs: int = 64, num_steps: int = 128) -> float:
    torch.set_num_threads(1)
    return train(steps, num_envs=num_envs, num_steps=num_steps)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--total-timesteps", type=int, default=200_000)
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--num-steps", type=int, default=128)
    args = ap.parse_args()
    print(f"{throughput(args.total_timesteps, args.num_envs, args.num_steps):,.0f} env-steps/s")
