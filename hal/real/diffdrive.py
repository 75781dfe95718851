"""Waffle Pi wheel kinematics: body velocity <-> wheel speeds, the per-wheel limit, odometry.

Pure arithmetic shared by both real backends. Numbers from the TurtleBot3 sources
(see ../shared/reference/turtlebot3-hardware.md, section 2): wheel radius 0.033 m,
separation 0.287 m, 4096 encoder ticks per turn, 0.229 rev/min per velocity LSB, and
an XM430-W210 Velocity Limit of 330 LSB. A motor *rejects* a goal above its limit rather
than clamping it (turtlebot3 #765), so v and w are scaled down together until both
wheels fit: the robot then keeps its curvature, only slower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hal.base import Odometry

WHEEL_RADIUS_M = 0.033
WHEEL_SEPARATION_M = 0.287
TICKS_PER_REV = 4096
VELOCITY_LSB_RPM = 0.229
#: Velocity LSB per m/s of wheel surface speed (the firmware's VELOCITY_CONSTANT_VALUE).
LSB_PER_MPS = 60.0 / (VELOCITY_LSB_RPM * 2.0 * math.pi * WHEEL_RADIUS_M)
#: XM430-W210 default Velocity Limit (address 44).
XM430_VELOCITY_LIMIT = 330
METRES_PER_TICK = 2.0 * math.pi * WHEEL_RADIUS_M / TICKS_PER_REV


def wheel_speeds(linear: float, angular: float, separation: float = WHEEL_SEPARATION_M) -> tuple[float, float]:
    """(left, right) wheel surface speeds in m/s."""
    half = angular * separation / 2.0
    return linear - half, linear + half


def body_velocity(left: float, right: float, separation: float = WHEEL_SEPARATION_M) -> tuple[float, float]:
    """(linear m/s, angular rad/s) from wheel surface speeds."""
    return (left + right) / 2.0, (right - left) / separation


def limit_wheels(linear: float, angular: float, max_wheel_mps: float,
                 separation: float = WHEEL_SEPARATION_M) -> tuple[float, float]:
    """Scale ``linear`` and ``angular`` together so neither wheel exceeds ``max_wheel_mps``."""
    left, right = wheel_speeds(linear, angular, separation)
    worst = max(abs(left), abs(right))
    if worst <= max_wheel_mps or worst == 0.0:
        return linear, angular
    scale = max_wheel_mps / worst
    return linear * scale, angular * scale


@dataclass(frozen=True)
class WheelSample:
    """Cumulative wheel encoder positions (ticks, forward positive) and an optional heading."""

    left_ticks: int
    right_ticks: int
    stamp: float
    heading: float | None = None  # absolute yaw from an IMU, radians


class WheelOdometry:
    """Integrates wheel encoder samples into a pose (midpoint heading, as turtlebot3_node).

    With an IMU heading the heading comes from the IMU (less drift than wheel slip allows);
    otherwise from the wheel difference. The first sample after :meth:`rebase` only sets
    the baseline, so an encoder reset (reconnect, torque change) never makes the pose jump.
    """

    def __init__(self, separation: float = WHEEL_SEPARATION_M) -> None:
        self.separation = separation
        self.x = 0.0
        self.y = 0.0
        self.theta = 0.0
        self.stamp = 0.0
        self._last: WheelSample | None = None
        self._heading_offset: float | None = None

    def rebase(self) -> None:
        self._last = None
        self._heading_offset = None

    def update(self, sample: WheelSample) -> Odometry:
        last, self._last = self._last, sample
        self.stamp = sample.stamp
        if sample.heading is not None and self._heading_offset is None:
            self._heading_offset = self.theta - sample.heading
        if last is None:
            return self.pose()
        d_left = (sample.left_ticks - last.left_ticks) * METRES_PER_TICK
        d_right = (sample.right_ticks - last.right_ticks) * METRES_PER_TICK
        d_s = (d_left + d_right) / 2.0
        if sample.heading is not None and self._heading_offset is not None:
            new_theta = sample.heading + self._heading_offset
            d_theta = math.remainder(new_theta - self.theta, math.tau)
        else:
            d_theta = (d_right - d_left) / self.separation
        mid = self.theta + d_theta / 2.0
        self.x += d_s * math.cos(mid)
        self.y += d_s * math.sin(mid)
        self.theta += d_theta
        return self.pose()

    def pose(self) -> Odometry:
        return Odometry(self.x, self.y, self.theta, self.stamp)
