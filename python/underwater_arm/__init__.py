"""underwater_arm: an open benchmark for underwater robot-arm control.

A Rust core simulates the 6-DOF underwater manipulator of Fu et al. (Newton–Euler dynamics
with rotor inertia, Morison drag and added mass, buoyancy, thermal joint friction, Gaussian
torque disturbances), exposed here as :class:`ArmModel` and :class:`Simulator`.
"""

from __future__ import annotations

from . import errors
from . import policies
from .evaluation import evaluate
from ._core import (
    ArmModel,
    Disturbance,
    FourierTrajectory,
    Simulator,
    TemperatureSchedule,
    __version__,
    simd_mode,
)
from .errors import UnderwaterArmError
from .envs import RandomFourierTrajectories, UnderwaterArmEnv, UnderwaterArmVectorEnv, register_envs
register_envs()

__all__ = [
    "ArmModel",
    "Disturbance",
    "FourierTrajectory",
    "Simulator",
    "TemperatureSchedule",
    "UnderwaterArmError",
    "errors",
    "evaluate",
    "policies",
    "simd_mode",
    "__version__",
]
