"""The console entry points: signals honoured from the first instant, and quiet broken pipes.

``run-mission`` and ``mission`` start here, not in :mod:`missions.commands.cli`, whose imports
(NumPy, OpenCV, py_trees, pydantic) take most of a second (and even importing the ``missions``
package takes some milliseconds). Before those imports this module
installs SIGINT and SIGTERM handlers that print one line (``run-mission: interrupted``) and
exit 130: nothing has started yet, so there is nothing to stop. A shell's background job
inherits SIGINT ignored; it is honoured here all the same, as the run itself does. Once the
commands are imported, SIGINT raises KeyboardInterrupt again (the commands stop the robot on
it) and one that escapes them is the same one line and 130.

A reader that closes the pipe early (``mission schema | head``) is not an error of ours: no
traceback, exit 141 (128 + SIGPIPE, what a shell reports for a program killed by it).

This module imports nothing of the mission code before the handlers are in, and the packages it
lives in (``missions``, ``missions.commands``) import nothing at all: keep it so
(tests/test_startup_signals.py).
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any, Callable, Sequence

INTERRUPTED = 130
BROKEN_PIPE = 141


def _early_handler(prog: str) -> Callable[[int, Any], None]:
    line = f"{prog}: interrupted\n".encode()

    def handler(signum: int, frame: Any) -> None:
        try:
            os.write(2, line)
        finally:
            os._exit(INTERRUPTED)

    return handler


def _main(prog: str, name: str, argv: Sequence[str] | None) -> int:
    early = _early_handler(prog)
    signal.signal(signal.SIGINT, early)
    signal.signal(signal.SIGTERM, early)
    try:
        from hal.image_limits import limit_opencv

        limit_opencv()  # OpenCV's decoder limits, before anything imports cv2 (hal/__init__.py does it too)
        from missions.commands import cli

        main = getattr(cli, name)
        # The commands stop the robot on KeyboardInterrupt; SIGTERM stays the early exit until a
        # command that drives installs its own (run-mission, mission calibrate).
        signal.signal(signal.SIGINT, signal.default_int_handler)
        return main(argv)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return BROKEN_PIPE


def _quiet_stdout() -> None:
    """After a broken pipe: send what is still buffered for stdout nowhere, so exit does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def run_mission(argv: Sequence[str] | None = None) -> int:
    return _exit_flushing(_main("run-mission", "run_mission_main", argv))


def mission(argv: Sequence[str] | None = None) -> int:
    return _exit_flushing(_main("mission", "mission_main", argv))


def _exit_flushing(code: int) -> int:
    """Flush stdout now, so a pipe closed by its reader is caught here rather than at exit."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _quiet_stdout()
        return BROKEN_PIPE
    except (OSError, ValueError):
        pass
    return code
