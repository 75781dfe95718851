"""Our command watchdog: stop the wheels when the control loop stops commanding them.

Why: the OpenCR firmware keeps the last velocity for as long as heartbeats arrive, and
has no timeout of its own on the command (ROBOTIS-GIT/turtlebot3 #1154). If the tree
hangs, the robot would drive on. This runs in its own thread, so it fires even when
nothing calls ``command()`` or ``advance()`` any more.
"""

from __future__ import annotations

import threading
import time
from typing import Callable


class CommandWatchdog:
    """Calls ``on_expire`` once when no command has arrived for ``timeout_s`` while moving.

    ``kick(moving)`` records each command; a zero command needs no watchdog. After firing
    it stays quiet until the next non-zero command. Errors from ``on_expire`` are kept in
    ``last_error`` (the thread must survive a broken link) and it retries on the next check.
    """

    def __init__(self, timeout_s: float, on_expire: Callable[[], None], *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not timeout_s > 0:
            raise ValueError(f"watchdog timeout must be positive, got {timeout_s!r}")
        self.timeout_s = timeout_s
        self.on_expire = on_expire
        self.clock = clock
        self.fired = 0
        self.last_error: BaseException | None = None
        self._lock = threading.Lock()
        self._last_kick = clock()
        self._armed = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def kick(self, moving: bool) -> None:
        with self._lock:
            self._last_kick = self.clock()
            self._armed = moving

    def check(self) -> bool:
        """One check; True if it fired (the thread calls this every ``timeout_s / 5``)."""
        # The lock is held through on_expire, so a command that arrives meanwhile waits in
        # kick() and is written after the zero, never overwritten by it.
        with self._lock:
            if not (self._armed and self.clock() - self._last_kick >= self.timeout_s):
                return False
            try:
                self.on_expire()
            except Exception as exc:  # keep watching; the next check tries again
                self.last_error = exc
                return False
            self._armed = False
            self.fired += 1
            return True

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="command-watchdog", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        thread, self._thread = self._thread, None
        self._stop.set()
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

    def _run(self) -> None:
        period = self.timeout_s / 5.0
        while not self._stop.wait(period):
            self.check()
