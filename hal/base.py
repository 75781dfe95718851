"""The hardware abstraction layer: the one interface behaviours use to reach a robot.

A backend must implement every abstract method. Behaviours see only this interface;
only the composition root (the CLI) constructs a concrete backend.

Conventions (all backends):
- camera images are RGB ``uint8`` arrays of shape (height, width, 3); the top of the
  image looks ahead of the robot, its left column is on the robot's left;
- velocities are SI: m/s forward, rad/s counter-clockwise (positive = turn left);
- time comes from :meth:`Backend.now` (simulated seconds in the simulator), never
  from ``time.time()`` inside behaviours.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

#: Standard gravity, m/s^2: what an IMU's accelerometer reads standing still (its ``accel`` norm).
GRAVITY = 9.80665


@dataclass(frozen=True)
class Frame:
    """One camera image with the HAL-clock time it was captured and a sequence number."""

    image: np.ndarray
    stamp: float
    seq: int


@dataclass(frozen=True)
class Odometry:
    """Pose integrated from the wheels (drifts; good for short manoeuvres)."""

    x: float
    y: float
    theta: float
    stamp: float


@dataclass(frozen=True)
class Imu:
    """Body tilt and specific force from the IMU: how a lift (kidnap) shows on a robot.

    ``tilt`` is the angle between the body's up axis and the vertical (radians, from the
    orientation estimate); ``accel`` the accelerometer's x, y, z in m/s^2 (body frame, z up:
    about (0, 0, 9.81) standing still on a level floor).
    """

    tilt: float
    accel: tuple[float, float, float]
    stamp: float


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulator knows: the true pose and the office under the camera."""

    pose: Pose
    office_under_camera: int | None
    distance_travelled_m: float


class Backend(abc.ABC):
    """A robot: camera, differential drive, clock.

    Must override: ``start``, ``close``, ``now``, ``latest_frame``, ``_send``, ``advance``.
    May override: ``odometry`` (None when the robot has no wheel encoders),
    ``ground_truth`` (simulators only), ``limits``.
    """

    #: Platform limits (TurtleBot3 Waffle Pi by default); commands are clamped to these.
    max_linear: float = 0.26
    max_angular: float = 1.82

    @abc.abstractmethod
    def start(self) -> None:
        """Acquire devices (open ports, enable torque, start the camera)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Command zero velocity and release devices. Idempotent."""

    @abc.abstractmethod
    def now(self) -> float:
        """Seconds on this backend's clock (simulated time in the simulator)."""

    @abc.abstractmethod
    def latest_frame(self) -> Frame | None:
        """The newest camera frame, or None before the first one arrives. Never blocks."""

    #: The last command that reached the wheels (after clamping), or None before any.
    last_command: tuple[float, float] | None = None

    def command(self, linear: float, angular: float) -> None:
        """Set the body velocity. Values outside the platform limits are clamped here, for every backend."""
        v, w = self.clamp(linear, angular)
        self._send(v, w)
        self.last_command = (v, w)

    @abc.abstractmethod
    def _send(self, linear: float, angular: float) -> None:
        """Deliver an already clamped command to the wheels."""

    @abc.abstractmethod
    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of backend time pass (the runner calls this between ticks).

        The simulator integrates its physics; a real robot sleeps until the next tick.
        Behaviours never call it.
        """

    def stop(self) -> None:
        """Command zero velocity."""
        self.command(0.0, 0.0)

    def odometry(self) -> Odometry | None:
        return None

    def imu(self) -> Imu | None:
        """The newest IMU sample, or None for a backend without one (then no lift detection)."""
        return None

    def ground_truth(self) -> GroundTruth | None:
        return None

    def clamp(self, linear: float, angular: float) -> tuple[float, float]:
        """Clamp a command to the platform limits (NaN becomes 0)."""
        lin = 0.0 if linear != linear else max(-self.max_linear, min(self.max_linear, linear))
        ang = 0.0 if angular != angular else max(-self.max_angular, min(self.max_angular, angular))
        return lin, ang

    def __enter__(self) -> "Backend":
        self.start()
        return self

    def __exit__(self, *exc: object) -> bool:
        self.close()
        return False
