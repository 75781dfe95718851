"""A live status line for a terminal: one line, redrawn in place a few times a second.

Shows what an operator asks while the robot drives: how long it has run (simulated and
wall-clock), where it thinks it is and how sure, deliveries done and left, and which
behaviour is in control. Only for terminals: piped stderr keeps one line per event.
"""

from __future__ import annotations

import os
import shutil
import time
from typing import Any, Callable

import numpy as np

from behaviours.state import MissionState

CLEAR = "\r\x1b[K"


class StatusLine:
    """Redraws itself at most every ``interval_s`` wall-clock seconds."""

    def __init__(self, labels: tuple[str, ...], stream: Any, *, simulated: bool, interval_s: float = 0.1,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.labels = labels
        self.stream = stream
        self.simulated = simulated
        self.interval_s = interval_s
        self.clock = clock
        self._wall0 = clock()
        self._last_draw = -float("inf")
        self._shown = False

    def text(self, state: MissionState, t: float) -> str:
        wall = self.clock() - self._wall0
        clock = f"{t:6.1f} s sim {wall:5.1f} s wall" if self.simulated else f"{t:6.1f} s"
        if state.updates:
            belief = state.filter.belief
            best = int(np.argmax(belief))
            where = f"office {self.labels[best]} {belief[best]:.0%}"
        else:
            where = "office ?"
        done, total = len(state.deliveries), len(state.targets)
        return f"{clock} | {where} | delivered {done}/{total} | {state.active or '-'}"

    def update(self, state: MissionState, t: float) -> None:
        now = self.clock()
        if now - self._last_draw < self.interval_s:
            return
        self._last_draw = now
        width = max(20, self._columns() - 1)
        self.stream.write(CLEAR + self.text(state, t)[:width])
        self.stream.flush()
        self._shown = True

    def _columns(self) -> int:
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = 0
        return columns or shutil.get_terminal_size(fallback=(100, 24)).columns

    def clear(self) -> None:
        """Remove the line (before an event line is printed, and at the end)."""
        if self._shown:
            self.stream.write(CLEAR)
            self.stream.flush()
            self._shown = False
            self._last_draw = -float("inf")  # redraw right after the event line
