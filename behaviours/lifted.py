"""Lifted: stop the wheels while the robot is in the air, and forget where it was.

A robot that is picked up is about to be put down somewhere else (a kidnap), or carried back
to the start. Whatever it believed about its position is void: the belief goes back to
uniform and deliveries wait for ``localization.min_updates`` readings taken after it was put
down, so it cannot deliver on the old belief. The wheels stay commanded to zero meanwhile,
so they do not spin in somebody's hands.
"""

from __future__ import annotations

import math

import py_trees

from behaviours.base import Condition, MissionBehaviour
from behaviours.config import LiftDetection
from perception.lift import LiftDetector, LiftLimits

Status = py_trees.common.Status


class Lifted(Condition):
    """Holds while the IMU says the robot is off the floor (never, on a backend without an IMU)."""

    def __init__(self, name: str, cfg: LiftDetection) -> None:
        super().__init__(name)
        self.limits = LiftLimits(math.radians(cfg.max_tilt_deg), cfg.max_accel_dev, cfg.confirm_s, cfg.settle_s)
        self.detector = LiftDetector(self.limits)

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self.detector = LiftDetector(self.limits)  # per run

    def check(self) -> bool:
        imu = self.hal.imu()
        if imu is None:
            return False
        change = self.detector.observe(imu.tilt, imu.accel, imu.stamp)
        if change == "put_down":
            self.state.lifted = False
            self.state.event(self.hal.now(), "put_down")
        return self.detector.lifted


class WhileLifted(MissionBehaviour):
    """Wheels at zero; on entry, the belief, a pending delivery and the last line sighting go."""

    moves = True

    def initialise(self) -> None:
        state = self.state
        now = self.hal.now()
        state.lifted = True
        dropped = state.drop_delivery()
        abandoned = dropped.office if dropped is not None else None
        state.filter.relocalize(1.0)
        state.updates_at_lift = len(state.updates)
        state.line_seen = None
        state.line_lost_crossing = False
        state.turn_round = None  # put down anywhere, facing either way: the readings so far say nothing
        if state.direction is not None:
            state.direction.reset()
        if state.tracker.on_patch:
            state.tracker.mark_handled()  # the patch under the robot when it was picked up is not read
        state.event(now, "lifted", abandoned_delivery=abandoned)
        self.hal.stop()

    def update(self) -> Status:
        self.hal.stop()
        self.feedback_message = "lifted: waiting to be put down"
        return Status.RUNNING
