"""A lower action rate on the 1 kHz suites (docs/leaderboard.md, "Policy sidecar").

A policy that declares ``action_repeat = k`` acts every k control steps: at the first step of an
episode and then at steps k, 2k, … it sees the current observation and picks an action, which
the harness holds (applies unchanged) for the next k environment steps, the last hold cut short
where the episode ends. Its control rate is 1/(k·dt) = 1000/k Hz on the suites of protocol v1
(control period dt = 1 ms, docs/benchmark.md §1). k = 1 is an ordinary policy.
"""

from __future__ import annotations

import numpy as np

#: Largest action repeat accepted (1 Hz on the 1 kHz suites).
MAX_ACTION_REPEAT = 1000


def check_action_repeat(k, where: str = "action_repeat") -> int:
    """``k`` as an int in [1, :data:`MAX_ACTION_REPEAT`], else ValueError naming ``where``."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= int(k) <= MAX_ACTION_REPEAT:
        raise ValueError(f"{where} must be an integer in [1, {MAX_ACTION_REPEAT}] (env steps per action), got {k!r}")
    return int(k)


def control_rate_hz(k: int, dt: float = 1e-3) -> float:
    """The control rate 1/(k·dt) of a policy acting every k steps of dt seconds."""
    return 1.0 / (k * dt)


class HeldActionPolicy:
    """Wrap an SB3-style policy so that it is asked for an action every ``k`` calls of
    ``predict`` and its last action is returned in between (one observation or a batch of
    episodes that step in lockstep, as the runner's batches do). ``reset()`` (called by the
    runner before each episode or batch) and an all-True ``episode_start`` restart the count."""

    def __init__(self, policy, k: int):
        self.policy = policy
        self.k = check_action_repeat(k)
        self.name = getattr(policy, "name", type(policy).__name__)
        self._t = 0
        self._held = None
        self._state = None

    @property
    def supports_batch(self) -> bool:
        return bool(getattr(self.policy, "supports_batch", True))

    def reset(self):
        self._t, self._held, self._state = 0, None, None
        r = getattr(self.policy, "reset", None)
        if callable(r):
            r()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and np.all(episode_start):
            self._t, self._held = 0, None
        batch = np.shape(obs)[:-1]
        if self._held is not None and np.shape(self._held)[:-1] != batch:
            # A new batch shape is a new set of episodes: decide afresh.
            self._t, self._held = 0, None
        if self._held is None or self._t % self.k == 0:
            a, self._state = self.policy.predict(obs, state=self._state, episode_start=episode_start,
                                                 deterministic=True)
            self._held = np.array(a, copy=True)
        self._t += 1
        return self._held.copy(), state


def _gym_wrapper_base():
    import gymnasium as gym

    return gym.Wrapper


class ActionRepeatWrapper(_gym_wrapper_base()):
    """The training-side counterpart of :class:`HeldActionPolicy`: one ``step(a)`` applies ``a``
    for ``k`` env steps (fewer if the episode ends first) and returns the last observation,
    ``terminated``/``truncated`` and info, and the sum of the k rewards;
    ``info["action_repeat_steps"]`` is the number of env steps taken. An agent trained through it
    sees exactly the observations the scoring harness gives it with ``action_repeat = k``."""

    def __init__(self, env, k: int):
        super().__init__(env)
        self.k = check_action_repeat(k)

    def step(self, action):
        total = 0.0
        for i in range(self.k):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        info = dict(info, action_repeat_steps=i + 1)
        return obs, total, terminated, truncated, info
