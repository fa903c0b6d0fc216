"""The exception tree of ``underwater_arm``.

Every error the package raises on purpose derives from :class:`UnderwaterArmError`. Bad
input also derives from :class:`ValueError` (or :class:`OSError` for files), run-time
failures from :class:`RuntimeError`, so generic handlers keep working. The compiled core
converts each of its error kinds to exactly one of these classes and sets the structured
fields (``name``, ``expected``, ``got``, ``file``, ``field``, ``value``...) as attributes.
"""

from __future__ import annotations

import re

_PROCESSING = re.compile(r"while processing '([^']+)'")


class UnderwaterArmError(Exception):
    """Root of every error raised by ``underwater_arm``."""


class InputError(UnderwaterArmError, ValueError):
    """An argument has the wrong shape, value or type.

    Errors raised while the compiled core converts an argument do not know the argument's
    name; PyO3 then adds the note ``"while processing 'x'"``. That note fills in ``name`` and
    prefixes the message (``"temperature: expected a real number (float or int), got str 'a'"``),
    so every message names its argument.
    """

    def add_note(self, note: str, /) -> None:
        m = _PROCESSING.fullmatch(note)
        if m is not None and getattr(self, "name", "") is None:
            self.name = m.group(1)
            if self.args:
                self.args = (f"{self.name}: {self.args[0]}", *self.args[1:])
            return
        super().add_note(note)


class InputTypeError(InputError, TypeError):
    """An argument has the wrong type: complex, str, bool where a number is expected, ...
    (attributes ``name``, ``expected``, ``got``). Also a :class:`TypeError`."""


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
    "InputTypeError",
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
