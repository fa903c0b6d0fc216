"""Residual reinforcement learning on top of a reference policy (docs/benchmark.md, "RL
entries").

The agent's action r ∈ [−1, 1]^n is a bounded correction added to the base policy's normalised
torque (by default P3, ``ModelCompensatedRBFSMC``):

    a = clip(a_base(obs) + β · r, −1, 1),   τ = a ⊙ τ_max,

with bound β (default :data:`DEFAULT_BOUND`), so the correction is at most β·τ_max per joint.
:class:`ResidualActionWrapper` applies it inside an environment for training;
:class:`ResidualPolicy` applies the same :func:`combine` at evaluation time (single or batched
observations), so training and scoring see the same closed loop.

``gymnasium.make("underwater_arm.benchmark.residual:UnderwaterArmResidual-v0", base=..., bound=...,
**env_kwargs)`` builds the wrapped paper scenario without a prior import.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

#: Default bound β of the residual correction (fraction of τ_max).
DEFAULT_BOUND = 0.2


def combine(base_action, correction, bound: float):
    """a = clip(a_base + β·r, −1, 1) with r clipped to [−1, 1] first (any shape)."""
    r = np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    return np.clip(np.asarray(base_action, dtype=np.float64) + bound * r, -1.0, 1.0)


def _check_bound(bound) -> float:
    b = float(bound)
    if not (0.0 < b <= 2.0) or not np.isfinite(b):
        raise ValueError(f"bound must be a finite fraction of τ_max in (0, 2], got {bound!r}")
    return b


class ResidualActionWrapper(gym.Wrapper):
    """The agent acts with a correction r; the wrapped env receives ``combine(base(obs), r, bound)``.

    ``base`` is a policy with SB3-style ``predict`` and ``reset`` (e.g. P3); it is reset at
    every ``reset`` and sees the same observations as the agent. ``info["base_action"]`` and
    ``info["residual_action"]`` record both parts.
    """

    def __init__(self, env: gym.Env, base, bound: float = DEFAULT_BOUND):
        super().__init__(env)
        self.base = base
        self.bound = _check_bound(bound)
        n = env.action_space.shape[0]
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._obs = None
        self._start = True

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        if hasattr(self.base, "reset"):
            self.base.reset()
        self._obs, self._start = obs, True
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("step() before reset()")
        a_base, _ = self.base.predict(self._obs, state=None, episode_start=np.array([self._start]),
                                      deterministic=True)
        self._start = False
        a = combine(a_base, action, self.bound)
        obs, reward, terminated, truncated, info = self.env.step(a)
        info = dict(info, base_action=np.asarray(a_base), residual_action=np.asarray(action))
        self._obs = obs
        return obs, reward, terminated, truncated, info


class ResidualPolicy:
    """Evaluation-time residual policy: ``combine(base.predict(obs), model.predict(obs), bound)``.
    Acts on one observation (7n,) or a batch (N, 7n) when both parts do."""

    def __init__(self, base, model, bound: float = DEFAULT_BOUND, name: str = "residual"):
        self.base, self.model, self.bound, self.name = base, model, _check_bound(bound), name

    @property
    def supports_batch(self) -> bool:
        return bool(getattr(self.base, "supports_batch", True)) and bool(getattr(self.model, "supports_batch", True))

    def reset(self):
        for part in (self.base, self.model):
            r = getattr(part, "reset", None)
            if callable(r):
                r()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a_base, _ = self.base.predict(obs, state=None, episode_start=episode_start, deterministic=True)
        r, _ = self.model.predict(obs, episode_start=episode_start, deterministic=True)
        return combine(a_base, r, self.bound), state


def make_residual_env(base: str = "rbf-smc-model", bound: float = DEFAULT_BOUND, env_id: str = "UnderwaterArm-v0",
                      **env_kwargs):
    """Entry point of ``UnderwaterArmResidual-v0``: ``env_id`` made with ``env_kwargs`` and wrapped
    by :class:`ResidualActionWrapper` around the named built-in base policy."""
    from .builtin import load_builtin_policy

    import underwater_arm  # noqa: F401  (registers the environments)

    env = gym.make(env_id, **env_kwargs)
    return ResidualActionWrapper(env, load_builtin_policy(base), bound)


if "UnderwaterArmResidual-v0" not in gym.registry:
    gym.register("UnderwaterArmResidual-v0", entry_point="underwater_arm.benchmark.residual:make_residual_env")
