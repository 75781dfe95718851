"""Noticing that the robot was lifted (kidnapped) and put down again, from IMU samples.

Why: a robot carried elsewhere keeps a confident belief about where it is, and the colour
readings after it is put down can agree with that belief by chance for several offices (a
likelihood test cannot notice what does not contradict). Being picked up, though, is plain to
the IMU: the body tilts and the accelerometer feels the lift. So: stop the wheels while in the
air, and start localization again once the robot stands level and still.

Pure: samples in (tilt, acceleration, stamp), verdicts out; no I/O, no clock of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY = 9.80665


@dataclass(frozen=True)
class LiftLimits:
    max_tilt: float  # radians
    max_accel_dev: float  # m/s^2 away from gravity
    confirm_s: float  # how long beyond a limit before it counts
    settle_s: float  # how long level and still (within half the limits) before put down


class LiftDetector:
    """``observe`` each sample; ``lifted`` flips on after ``confirm_s`` beyond a limit and off
    after ``settle_s`` well within them. Returns "lifted" / "put_down" on those flips, else None."""

    def __init__(self, limits: LiftLimits) -> None:
        self.limits = limits
        self.lifted = False
        self._since: float | None = None  # when the samples started to disagree with the verdict

    def observe(self, tilt: float, accel: tuple[float, float, float], stamp: float) -> str | None:
        lim = self.limits
        deviation = abs(math.sqrt(sum(a * a for a in accel)) - GRAVITY)
        if self.lifted:
            against = tilt < lim.max_tilt / 2.0 and deviation < lim.max_accel_dev / 2.0  # level and still
            wait = lim.settle_s
        else:
            against = tilt > lim.max_tilt or deviation > lim.max_accel_dev
            wait = lim.confirm_s
        if not against:
            self._since = None
            return None
        if self._since is None:
            self._since = stamp
        if stamp - self._since < wait:
            return None
        self.lifted, self._since = not self.lifted, None
        return "lifted" if self.lifted else "put_down"
