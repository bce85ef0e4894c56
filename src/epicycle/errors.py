"""Exception and warning types raised by epicycle.

Every error message names the field, file or quantity concerned, the value found and what is
allowed, so that the command-line interface can print it as one line.
"""

from __future__ import annotations


class EpicycleError(Exception):
    """Base class of all errors raised by epicycle.

    ``parameter`` names the argument of the library function the error is about (``overrides``,
    ``duration``, ...) when there is one: the command line adds the flag that feeds it.
    """

    def __init__(self, message: str = "", *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


class ConfigError(EpicycleError, ValueError):
    """An invalid configuration value, an unknown key, or an unreadable configuration file."""


class DataError(EpicycleError, ValueError):
    """A data file that cannot be read or does not contain what is needed."""


class SolverError(EpicycleError, RuntimeError):
    """The time integration failed: divergence, step-size collapse or too many steps."""


class GeometryWarning(UserWarning):
    """A gear-geometry rule is violated but the configuration asked for warnings, not errors."""


class ResourceError(EpicycleError, ValueError):
    """A request for more memory, disk, cases or work than the documented ceilings allow
    (:mod:`epicycle.config.limits`), refused before anything runs; the message states the
    estimate, the ceiling and a way out."""
