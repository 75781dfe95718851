"""One error hierarchy for everything a user can get wrong or a device can do wrong.

Messages say what was expected, what came, and the likely fix. The CLI prints
``str(error)`` as one line and exits with ``exit_code``; it never shows a traceback
for these.
"""

from __future__ import annotations

from hal.errors import (
    BackendError,
    BackendNotAvailable,
    CameraError,
    CommunicationError,
    ConfigError,
    DeviceError,
    one_line,
)

__all__ = ["BackendError", "BackendNotAvailable", "CameraError", "CommunicationError", "ConfigError", "DeviceError",
           "HANDLED", "MissionRunnerError", "MissionError", "UsageError", "RunLogError", "MissingExtra",
           "CalibrationError"]


class MissionRunnerError(Exception):
    """Root of the mission layer's errors; with the backends' (hal.errors) they are every error raised on purpose (HANDLED)."""

    exit_code = 1

    def __str__(self) -> str:
        return one_line(super().__str__())  # a path or key with a newline in it must not split the line


class MissionError(MissionRunnerError, ValueError):
    """A mission file (or a file it references) is invalid: exit code 2.

    ``where`` is ``file:line:column`` (or just ``file``); ``field`` the dotted field path.
    """

    exit_code = 2

    def __init__(self, message: str, *, where: str = "", field: str = "") -> None:
        self.where = where
        self.field = field
        self.detail = message
        self.also: list[MissionError] = []  # further problems in the same file (mission check lists them all)
        prefix = f"{where}: " if where else ""
        at = f"{field}: " if field else ""
        super().__init__(f"{prefix}{at}{message}")



class UsageError(MissionRunnerError):
    """Bad command-line usage: exit code 2."""

    exit_code = 2


class RunLogError(MissionRunnerError):
    """A run log cannot be written, or a file given as a run log is not one: exit code 2."""

    exit_code = 2


class MissingExtra(MissionRunnerError):
    """A command needs an optional dependency that is not installed (the message says which extra)."""


class CalibrationError(MissionRunnerError):
    """`mission calibrate` could not learn the colours: the lap failed, or it does not match the map (exit 1)."""


#: Every error raised on purpose, by this layer or a lower one: one clear line and its exit code.
HANDLED: tuple[type[Exception], ...] = (MissionRunnerError, BackendError, ConfigError)
