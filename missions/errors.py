"""One error hierarchy for everything a user can get wrong or a device can do wrong.

Messages say what was expected, what came, and the likely fix. The CLI prints
``str(error)`` as one line and exits with ``exit_code``; it never shows a traceback
for these.
"""

from __future__ import annotations


class MissionRunnerError(Exception):
    """Root of every error this product raises on purpose."""

    exit_code = 1

    def __str__(self) -> str:
        return _one_line(super().__str__())  # a path or key with a newline in it must not split the line


class MissionError(MissionRunnerError, ValueError):
    """A mission file (or a file it references) is invalid: exit code 2.

    ``where`` is ``file:line:column`` (or just ``file``); ``field`` the dotted field path.
    """

    exit_code = 2

    def __init__(self, message: str, *, where: str = "", field: str = "") -> None:
        self.where = where
        self.field = field
        self.detail = message
        prefix = f"{where}: " if where else ""
        at = f"{field}: " if field else ""
        super().__init__(f"{prefix}{at}{message}")


def _one_line(text: str) -> str:
    """Control characters (a key or value with a newline in it) escaped, so the error stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class UsageError(MissionRunnerError):
    """Bad command-line usage: exit code 2."""

    exit_code = 2


class BackendError(MissionRunnerError):
    """A backend could not be started or failed while running: exit code 1."""


class BackendNotAvailable(BackendError, LookupError):
    """The mission names a backend this installation cannot provide."""


class CommunicationError(BackendError, IOError):
    """The link to a device failed: no answer, a corrupt answer, or the port went away."""


class DeviceError(BackendError):
    """A device answered but refused an instruction, or reports a fault or an unsafe state."""


class CameraError(BackendError):
    """The camera could not be opened, or stopped delivering frames."""


class RunLogError(MissionRunnerError):
    """A run log cannot be written, or a file given as a run log is not one: exit code 2."""

    exit_code = 2


class MissingExtra(MissionRunnerError):
    """A command needs an optional dependency that is not installed (the message says which extra)."""


class CalibrationError(MissionRunnerError):
    """`mission calibrate` could not learn the colours: the lap failed, or it does not match the map (exit 1)."""
