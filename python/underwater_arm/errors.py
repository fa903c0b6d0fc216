"""The exception tree of ``underwater_arm``.

Every error the package raises on purpose derives from :class:`UnderwaterArmError`. Bad
input also derives from :class:`ValueError` (or :class:`OSError` for files), run-time
failures from :class:`RuntimeError`, so generic handlers keep working. The compiled core
converts each of its error kinds to exactly one of these classes and sets the structured
fields (``name``, ``expected``, ``got``, ``file``, ``field``, ``value``...) as attributes.
"""

from __future__ import annotations


class UnderwaterArmError(Exception):
    """Root of every error raised by ``underwater_arm``."""


class InputError(UnderwaterArmError, ValueError):
    """An argument has the wrong shape, value or type."""


class ShapeError(InputError):
    """An array has the wrong length or shape (attributes ``name``, ``expected``, ``got``)."""


class NonFiniteError(InputError):
    """An input holds NaN or infinity (attributes ``name``, ``index``, ``value``)."""


class InvalidParameterError(InputError):
    """A parameter is outside its valid range (attributes ``name``, ``value``, ``expected``)."""


class ConfigError(InputError):
    """A model or configuration file is invalid (attributes ``file``, ``field``, ``value``)."""


class UrdfError(ConfigError):
    """A URDF file does not parse or does not describe a supported serial arm."""


class ArmFileError(UnderwaterArmError, OSError):
    """A file could not be read or written (attribute ``path``)."""


class SimulationError(UnderwaterArmError, RuntimeError):
    """A failure while simulating."""


class DivergenceError(SimulationError):
    """The state diverged (NaN, inf or a joint speed above the model's limit)."""


class NumericalError(SimulationError):
    """A matrix that must be positive definite is not."""


class StateError(SimulationError):
    """An object was used out of order (e.g. ``step`` before ``reset``)."""


__all__ = [
    "UnderwaterArmError",
    "InputError",
    "ShapeError",
    "NonFiniteError",
    "InvalidParameterError",
    "ConfigError",
    "UrdfError",
    "ArmFileError",
    "SimulationError",
    "DivergenceError",
    "NumericalError",
    "StateError",
]
