"""Decorators that keep time on the HAL clock.

py_trees' own ``Timeout`` reads the wall clock; in the simulator time is simulated, so a
timeout must read ``hal.now()`` like every other timed behaviour. ``Retry``, ``Repeat`` and
``Inverter`` keep no time and come from py_trees as they are.
"""

from __future__ import annotations

from typing import Any

import py_trees

Status = py_trees.common.Status


class HalTimeout(py_trees.decorators.Decorator):
    """FAILURE (the child stopped, so a motion child stops the wheels) once ``duration_s`` of HAL
    time has passed with the child still RUNNING; otherwise the child's status."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration_s: float) -> None:
        super().__init__(name=name, child=child)
        self.duration_s = duration_s
        self._hal: Any = None
        self._start = 0.0

    def setup(self, **kwargs: Any) -> None:
        self._hal = kwargs.get("hal")
        if self._hal is None:
            raise KeyError(f"{self.name}: setup() needs hal= (the clock a timeout keeps)")

    def initialise(self) -> None:
        self._start = self._hal.now()

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self._hal.now() - self._start >= self.duration_s:
            self.decorated.stop(Status.INVALID)
            self.feedback_message = f"timed out after {self.duration_s:g} s"
            return Status.FAILURE
        return self.decorated.status
