"""Conditions the mission tree branches on. Each is SUCCESS when it holds."""

from __future__ import annotations

import math

from behaviours.base import Condition
from behaviours.config import StopWhen


class CameraStale(Condition):
    """Holds when the newest frame is older than ``max_age_s`` (or none has arrived)."""

    def __init__(self, name: str, max_age_s: float) -> None:
        super().__init__(name)
        self.max_age_s = max_age_s
        self._stale = False

    def check(self) -> bool:
        stale = not self.state.frame_age <= self.max_age_s
        if stale != self._stale:
            kind = "guard_triggered" if stale else "guard_cleared"
            self.state.event(self.hal.now(), kind, guard="stale_camera", age_s=self.state.frame_age)
            self._stale = stale
        return stale


class MissionDone(Condition):
    """Holds when ``stop_when`` is met; records why in ``state.finished``."""

    def __init__(self, name: str, stop_when: StopWhen, start_time: float = 0.0) -> None:
        super().__init__(name)
        self.stop_when = stop_when
        self.start_time = start_time

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self.start_time = self.hal.now()

    def check(self) -> bool:
        state = self.state
        if state.pending is not None:
            return False  # never stop in the middle of a delivery
        reason = None
        if self.stop_when.all_delivered and state.tasks and not state.tasks_left:
            reason = "all targets delivered" if not state.tasks_ordered else "all tasks done"
        elif self.stop_when.all_delivered and not state.tasks and not state.remaining_targets:
            reason = "all targets delivered"
        elif self.stop_when.laps is not None and len(state.updates) >= math.ceil(self.stop_when.laps * state.n_offices):
            reason = f"{self.stop_when.laps:g} laps driven"
        elif self.stop_when.time_s is not None and self.hal.now() - self.start_time >= self.stop_when.time_s:
            reason = f"time limit of {self.stop_when.time_s:g} s reached"
        if reason and state.finished is None:
            state.finished = reason
        return reason is not None


class DeliveryPending(Condition):
    def check(self) -> bool:
        return self.state.pending is not None


class NewPatch(Condition):
    """Holds on a patch that has not been read yet."""

    def check(self) -> bool:
        return self.state.tracker.unhandled


class OnPatch(Condition):
    def check(self) -> bool:
        return self.state.tracker.on_patch
