"""What a backend can do wrong: a device that does not answer, refuses, or a setting it cannot use.

Messages say what was expected, what came, and the likely fix, on one line. The command
layer prints ``str(error)`` and exits with ``exit_code``; it never shows a traceback for these.
A :class:`ConfigError` names the setting by its dotted path (``sim.world.image``); the mission
layer, which knows where that setting is in the file, adds file:line:column.
"""

from __future__ import annotations


def one_line(text: str) -> str:
    """Control characters (a key or value with a newline in it) escaped, so an error stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class BackendError(Exception):
    """A backend could not be started or failed while running: exit code 1."""

    exit_code = 1

    def __str__(self) -> str:
        return one_line(super().__str__())


class BackendNotAvailable(BackendError, LookupError):
    """The mission names a backend this installation cannot provide."""


class CommunicationError(BackendError, IOError):
    """The link to a device failed: no answer, a corrupt answer, or the port went away."""


class DeviceError(BackendError):
    """A device answered but refused an instruction, or reports a fault or an unsafe state."""


class CameraError(BackendError):
    """The camera could not be opened, or stopped delivering frames."""


class ConfigError(ValueError):
    """A backend setting (or a file it names) cannot be used: exit code 2.

    ``field`` is the dotted path of the setting; ``where`` a file when the error is about a
    file's contents (a floor image), else empty: the mission layer locates ``field``.
    """

    exit_code = 2

    def __init__(self, message: str, *, field: str = "", where: str = "") -> None:
        self.detail = message
        self.field = field
        self.where = where
        super().__init__(message)

    def __str__(self) -> str:
        prefix = f"{self.where}: " if self.where else ""
        at = f"{self.field}: " if self.field else ""
        return one_line(f"{prefix}{at}{self.detail}")
