"""Turning in place on odometry: the angle turned so far, and the rate that closes the rest.

Shared by the task step ``TurnBy``, the turn round (``TurnRound``) and the line search's sweeps
(the rate). The heading is summed tick by tick, each step wrapped, so a half turn (or more) is
counted whole where the heading itself wraps at +-180 degrees.
"""

from __future__ import annotations

import math

from behaviours.motion import wrap_angle

#: Below this rate (rad/s) a turn would crawl to its last degree: the least rate asked for.
MIN_RATE = 0.1
#: Rate per radian still to turn: the turn slows over its last ~0.6 rad at the delivery rate.
GAIN = 2.5


class TurnedAngle:
    """The angle (rad, counter-clockwise) turned since :meth:`start`, from successive headings."""

    def __init__(self) -> None:
        self.turned = 0.0
        self._last = 0.0

    def start(self, theta: float) -> None:
        self.turned, self._last = 0.0, theta

    def add(self, theta: float) -> float:
        """Count the heading ``theta`` read now; the angle turned so far."""
        self.turned += wrap_angle(theta - self._last)
        self._last = theta
        return self.turned


def turn_rate(error: float, rate: float) -> float:
    """The angular speed towards ``error`` radians still to turn, at most ``rate``."""
    return math.copysign(min(rate, max(MIN_RATE, GAIN * abs(error))), error)
