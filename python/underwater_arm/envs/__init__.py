"""Gymnasium environments of the underwater arm.

- :class:`UnderwaterArmEnv`: one env (``gymnasium.make("UnderwaterArm-v0")``);
- :class:`UnderwaterArmVectorEnv`: N envs batched in Rust
  (``gymnasium.make_vec("UnderwaterArm-v0", num_envs=N, vectorization_mode="vector_entry_point")``);
- :class:`RandomFourierTrajectories`: the random trajectory distribution;
- :class:`RecordVideo`: Gymnasium's RecordVideo, recording episodes in real time (25 fps);
- :func:`make_sb3_vec_env` / ``UnderwaterArmSB3VecEnv`` (in :mod:`underwater_arm.envs.sb3`,
  needs stable-baselines3): the adapter to SB3's ``VecEnv``.
"""

from __future__ import annotations

from typing import Any

from .._core import RandomFourierTrajectories
from .arm_env import UnderwaterArmEnv
from .registration import ENV_IDS, register_envs
from .vector_env import UnderwaterArmVectorEnv
from .video import RecordVideo


def make_sb3_vec_env(*args: Any, **kwargs: Any) -> Any:
    """See :func:`underwater_arm.envs.sb3.make_sb3_vec_env` (imports stable-baselines3)."""
    from .sb3 import make_sb3_vec_env as make

    return make(*args, **kwargs)


__all__ = [
    "ENV_IDS",
    "RandomFourierTrajectories",
    "RecordVideo",
    "UnderwaterArmEnv",
    "UnderwaterArmVectorEnv",
    "make_sb3_vec_env",
    "register_envs",
]
