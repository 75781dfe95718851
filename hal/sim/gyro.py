"""The yaw-rate gyro the TurtleBot3's odometry takes its heading from (``robot.heading: imu``).

Why it is simulated: the OpenCR firmware integrates its IMU's gyro for the heading, so a wheel that
slips turns the robot and the heading shows it, while the encoders do not. A simulator whose heading
came from the wheels alone would make a slip on a patch look unrecoverable (the robot believes it is
still pointing along the tape) where the robot itself would not be fooled.

What is modelled: the rate the gyro reports is the true yaw rate times (1 + a scale error), plus a
constant zero-rate offset, plus white noise; each run draws its scale error and offset once
(a calibrated gyro's offset changes little over a few minutes).
"""

from __future__ import annotations

import math

import numpy as np

from hal.sim.config import SimGyro


class Gyro:
    """Measured yaw rate from the true one, for substeps of any length."""

    def __init__(self, spec: SimGyro, rng: np.random.Generator) -> None:
        self.scale = 1.0 + spec.scale_error * float(rng.standard_normal())
        self.bias = math.radians(spec.bias) * float(rng.standard_normal())  # rad/s
        self._density = math.radians(spec.noise_density)  # rad/s per sqrt(Hz)
        self._rng = rng
        self._normals: list[float] = []

    def rate(self, true_rate: float, h: float) -> float:
        """The mean rate the gyro reports over a substep of ``h`` seconds (rad/s)."""
        measured = true_rate * self.scale + self.bias
        if self._density > 0.0:
            if not self._normals:
                self._normals = self._rng.standard_normal(1024).tolist()
            measured += self._density / math.sqrt(h) * self._normals.pop()
        return measured
