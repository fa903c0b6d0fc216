"""Agent-side pieces shared by training, evaluation and the curves (baselines/rl/).

Everything here lives on the agent's side of the benchmark (what the scenario, the suites and the
score see is unchanged):

* :class:`ShapedReward` — the training reward, computed from the tracking error e = q_d − q in the
  observation (docs/envs.md, "Observation"), bounded in [0, 1], 0 on a terminating step;
* :class:`ResidualVecEnv` — the residual action a = clip(a_base + β·r, −1, 1) of
  ``underwater_arm.benchmark.residual.combine``, on a whole Rust batch at once;
* :func:`fixed_obs_normalizer` — a ``VecNormalize`` with fixed (not running) statistics;
* :class:`TrainedPolicy` — model + saved normalisation + action repeat (+ residual base) as one
  policy with SB3's ``predict``, acting at 1 kHz by holding its action for ``action_repeat`` steps;
* :func:`heldout_eval` — RMS tracking error / score on held-out training-distribution episodes.
"""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np

#: Seeds of the held-out training-distribution episodes used for the learning curves (outside
#: the training seeds, which are small integers and the chains they seed, and outside the
#: reserved evaluation range [900000000, 901000000)).
HELDOUT_SEED = 800_000_000
DOF = 6


def obs_error(obs: np.ndarray, dof: int = DOF) -> np.ndarray:
    """The tracking error block e = q_d − q (rad) of observations (…, 7n + preview·n)."""
    return obs[..., 2 * dof:3 * dof]


def log_reward(e: np.ndarray, floor: float = 1e-5, ceiling: float = math.pi) -> np.ndarray:
    """Shaped training reward of a per-step error e (N, dof), rad:

        ē = sqrt(mean_i e_i²),   r = clip(log(ceiling / ē) / log(ceiling / floor), 0, 1),

    so r ∈ [0, 1]; every halving of the RMS error pays the same (log(2)/log(ceiling/floor) ≈ 0.055
    with the defaults), down to ``floor``. It rewards precision at every scale, unlike
    −Σ w e², whose gradient vanishes at mrad errors.
    """
    ebar = np.sqrt(np.mean(np.square(e), axis=-1))
    r = np.log(ceiling / np.maximum(ebar, floor)) / math.log(ceiling / floor)
    return np.clip(r, 0.0, 1.0)


def _vec_env_wrapper():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


def make_shaped_reward(venv, floor: float = 1e-5, effort_weight: float = 0.0, dof: int = DOF):
    """Wrap an SB3 VecEnv so that its reward is :func:`log_reward` of the error after the step
    (from the terminal observation for finished envs), minus ``effort_weight · mean a²``, and 0
    on a terminating step (divergence or joint limit), so crashing forfeits all future reward:
    crashing early never beats tracking badly. The env's own reward is kept in
    ``info["env_reward"]``."""
    base = _vec_env_wrapper()

    class ShapedReward(base):
        def __init__(self, venv):
            super().__init__(venv)
            self._a = None

        def reset(self):
            return self.venv.reset()

        def step_async(self, actions):
            self._a = np.asarray(actions)
            self.venv.step_async(actions)

        def step_wait(self):
            obs, env_reward, dones, infos = self.venv.step_wait()
            o = obs.copy()
            term = np.zeros(len(dones), dtype=bool)
            for i in np.flatnonzero(dones):
                o[i] = infos[i]["terminal_observation"]
                term[i] = not infos[i].get("TimeLimit.truncated", False)
            r = log_reward(obs_error(o, dof), floor)
            if effort_weight:
                r = r - effort_weight * np.mean(np.square(np.clip(self._a, -1, 1)), axis=-1)
            r[term] = 0.0
            for i, inf in enumerate(infos):
                inf["env_reward"] = float(env_reward[i])
            return obs, r.astype(np.float32), dones, infos

    return ShapedReward(venv)


def make_residual_vec_env(venv, base_name: str, bound: float):
    """Wrap an SB3 VecEnv so the agent's action r is a correction of the built-in base policy
    (batched; one controller state per env, reset at each env's episode start):
    a = clip(a_base(obs) + bound·r, −1, 1) (``underwater_arm.benchmark.residual.combine``)."""
    import gymnasium as gym

    from underwater_arm.benchmark.loading import load_builtin_policy
    from underwater_arm.benchmark.residual import combine

    base_cls = _vec_env_wrapper()

    class ResidualVecEnv(base_cls):
        def __init__(self, venv):
            n = venv.action_space.shape[0]
            super().__init__(venv, action_space=gym.spaces.Box(-1.0, 1.0, (n,), np.float32))
            self.base = load_builtin_policy(base_name)
            self.bound = float(bound)
            self._obs = None
            self._start = None

        def reset(self):
            self._obs = self.venv.reset()
            self._start = np.ones(self.num_envs, dtype=bool)
            self.base.reset()
            return self._obs

        def step_async(self, actions):
            a_base, _ = self.base.predict(self._obs, episode_start=self._start, deterministic=True)
            self.venv.step_async(combine(a_base, actions, self.bound))

        def step_wait(self):
            obs, r, dones, infos = self.venv.step_wait()
            self._obs, self._start = obs, dones.copy()
            return obs, r, dones, infos

    return ResidualVecEnv(venv)


def obs_scales(dof: int = DOF, obs_dim: int | None = None, scales: dict | None = None) -> np.ndarray:
    """Per-entry scales of the fixed observation normalisation (blocks of docs/envs.md)."""
    s = {"q": 1.0, "qd": 0.5, "e": 0.005, "ed": 0.05, "q_ref": 1.0, "qd_ref": 0.5, "qdd_ref": 2.0, "preview": 1.0}
    s.update(scales or {})
    blocks = ["q", "qd", "e", "ed", "q_ref", "qd_ref", "qdd_ref"]
    out = np.concatenate([np.full(dof, float(s[b])) for b in blocks])
    obs_dim = obs_dim or 7 * dof
    if obs_dim > out.size:
        out = np.concatenate([out, np.full(obs_dim - out.size, float(s["preview"]))])
    return out


def fixed_obs_normalizer(venv, scales: np.ndarray, clip_obs: float):
    """A ``VecNormalize`` that maps obs ↦ clip(obs / scale, ±clip_obs) with fixed statistics
    (mean 0, var scale² − ε, never updated: ``training=False``); saved and applied at scoring
    time like any VecNormalize."""
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(venv, training=False, norm_obs=True, norm_reward=False, clip_obs=clip_obs)
    vn.obs_rms.mean = np.zeros_like(vn.obs_rms.mean)
    vn.obs_rms.var = np.square(scales) - vn.epsilon
    return vn


def load_normalizer(path: "str | Path"):
    """The saved observation ``VecNormalize`` (without its venv): ``normalize_obs`` works."""
    with open(path, "rb") as f:
        vn = pickle.load(f)
    vn.training = False
    return vn


class TrainedPolicy:
    """A trained agent as the benchmark runs it at 1 kHz: ``obs → normalize → model.predict``,
    the action held for ``action_repeat`` calls (a fresh decision at steps 0, k, 2k, …), and for a
    residual agent combined with the base policy's action at every step (the base acting on the
    raw observation). Acts on single observations or (N, obs_dim) batches in lockstep."""

    def __init__(self, model, normalizer=None, action_repeat: int = 1, residual: dict | None = None,
                 name: str = "rl"):
        self.model, self.normalizer, self.k, self.name = model, normalizer, int(action_repeat), name
        self.base = None
        if residual:
            from underwater_arm.benchmark.loading import load_builtin_policy

            self.base, self.bound = load_builtin_policy(residual["base"]), float(residual["bound"])
        self._t = 0
        self._held = None

    supports_batch = True

    @classmethod
    def load(cls, zip_path: "str | Path") -> "TrainedPolicy":
        import stable_baselines3 as sb3
        import torch

        torch.set_num_threads(1)
        zip_path = Path(zip_path)
        meta = json.loads(zip_path.with_suffix(".json").read_text("utf-8"))
        model = getattr(sb3, meta["algorithm"]).load(str(zip_path), device="cpu")
        norm = meta.get("normalization") or {}
        vn = load_normalizer(zip_path.parent / norm["file"]) if norm.get("file") else None
        return cls(model, vn, int(meta.get("action_repeat", 1)), meta.get("residual"), name=meta.get("name", "rl"))

    def reset(self):
        self._t, self._held = 0, None
        if self.base is not None:
            self.base.reset()

    def _decide(self, obs):
        x = self.normalizer.normalize_obs(obs) if self.normalizer is not None else obs
        a, _ = self.model.predict(x, deterministic=True)
        return np.asarray(a, dtype=np.float64)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        if episode_start is not None and np.all(np.asarray(episode_start)):
            self._t, self._held = 0, None
        if self._held is None or self._t % self.k == 0 or self._held.shape[:-1] != obs.shape[:-1]:
            self._held = self._decide(obs)
        self._t += 1
        a = self._held
        if self.base is not None:
            from underwater_arm.benchmark.residual import combine

            a_base, _ = self.base.predict(obs, episode_start=episode_start, deterministic=True)
            a = combine(a_base, a, self.bound)
        return a, state


def heldout_eval(act, n_episodes: int = 8, seed: int = HELDOUT_SEED, env_id: str = "UnderwaterArmRandom-v0",
                 action_repeat: int = 1, steps: int | None = None, env_kwargs: dict | None = None,
                 reset_fn=None) -> dict:
    """Run ``n_episodes`` held-out training-distribution episodes (seeds ``seed + i``) at 1 kHz in
    one Rust batch; ``act(obs (N, d)) → actions (N, dof)`` is called every ``action_repeat``
    steps and its action held in between. Returns the per-episode RMS tracking errors (rad, over
    all steps and joints until the end or the termination), the failures, and the benchmark's
    score (1000 · CVaR₀.₂, a failed episode counting as π rad; docs/benchmark.md)."""
    import gymnasium as gym

    import underwater_arm  # noqa: F401
    from underwater_arm.benchmark.metrics import FAILURE_ERROR, cvar

    venv = gym.make_vec(env_id, num_envs=n_episodes, vectorization_mode="vector_entry_point", num_threads=1,
                        hydrodynamic_info=False, **(env_kwargs or {}))
    obs, _ = venv.reset(seed=seed)
    if reset_fn is not None:
        reset_fn()
    n = venv.single_action_space.shape[0]
    sq = np.zeros(n_episodes)
    cnt = np.zeros(n_episodes)
    alive = np.ones(n_episodes, dtype=bool)
    failed = np.zeros(n_episodes, dtype=bool)
    total = steps or int(venv.metadata.get("max_episode_steps", 0) or 10_000)
    a = None
    for t in range(total):
        if t % action_repeat == 0:
            a = np.asarray(act(obs), dtype=np.float64).reshape(n_episodes, n)
        obs, _, term, trunc, _ = venv.step(a)
        e = obs_error(obs, n)
        sq[alive] += np.sum(e[alive] ** 2, axis=1)
        cnt[alive] += n
        failed |= alive & term
        alive &= ~(term | trunc)
        if not alive.any():
            break
    venv.close()
    rms = np.sqrt(sq / np.maximum(cnt, 1))
    per_ep = np.where(failed, FAILURE_ERROR, rms)
    return {"rms_error": rms.tolist(), "failures": int(failed.sum()), "mean_rms_error": float(np.mean(rms)),
            "score": 1000.0 * cvar(per_ep)}
