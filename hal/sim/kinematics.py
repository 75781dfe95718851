"""Differential drive of a TurtleBot3 Waffle Pi: limits, motor lag, acceleration, wheel slip.

Why the imperfections: a controller tuned on a perfect unicycle overshoots on the real robot,
and odometry-based turns only look exact when odometry equals truth. So the true pose
integrates slipping wheels while odometry integrates what the encoders see, and its heading what
the gyro sees when there is one (hal/sim/gyro.py: the TurtleBot3's odometry heading is the IMU's).

Pure-Python floats on purpose: a few scalars per 5 ms substep are far cheaper than numpy.
"""

from __future__ import annotations

import math

import numpy as np

from hal.sim.config import SimDrive
from hal.sim.gyro import Gyro

WHEEL_SEPARATION_M = 0.287
WHEEL_RADIUS_M = 0.033
MAX_WHEEL_ACCEL = 1.0  # m/s^2 at each wheel rim (TurtleBot3 Gazebo wheelAcceleration)
SLIP_CORRELATION_S = 1.0  # slip varies slowly, like a changing floor surface
MAX_SUBSTEP_S = 0.005

PoseTuple = tuple[float, float, float]


def wrap_angle(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _integrate_arc(x: float, y: float, th: float, v: float, w: float, h: float) -> PoseTuple:
    """Exact unicycle motion for constant (v, w) over h seconds."""
    dth = w * h
    if abs(dth) < 1e-9:
        return x + v * h * math.cos(th), y + v * h * math.sin(th), th + dth
    r = v / w
    return x + r * (math.sin(th + dth) - math.sin(th)), y - r * (math.cos(th + dth) - math.cos(th)), th + dth


class DifferentialDrive:
    """Body-velocity commands in, true pose and odometry out (the heading from ``gyro``, or the wheels if None)."""

    def __init__(self, drive: SimDrive, rng: np.random.Generator, start_pose: PoseTuple,
                 gyro: Gyro | None = None) -> None:
        self.max_linear = drive.max_linear
        self.max_angular = drive.max_angular
        self.tau = drive.motor_tau_s
        self.wheel_noise = drive.wheel_noise
        self._rng = rng
        self._normals: list[float] = []
        self._x, self._y, self._th = (float(c) for c in start_pose)
        self._ox = self._oy = self._oth = 0.0
        self._gyro = gyro
        self._distance = 0.0
        self._cmd_left = self._cmd_right = 0.0
        self._left = self._right = 0.0  # rim speeds the encoders see, m/s
        sigma = self.wheel_noise
        self._slip_left = sigma * self._normal() if sigma > 0 else 0.0
        self._slip_right = sigma * self._normal() if sigma > 0 else 0.0
        self._h_cached = -1.0
        self._lag_keep = self._slip_keep = self._slip_kick = 0.0
        #: Extra relative slip of (left, right) on top of the random slip: an injected fault.
        self.slip_burst: tuple[float, float] = (0.0, 0.0)
        #: Lifted off the floor (a kidnap in progress): the wheels turn, the body does not move.
        self.airborne = False

    def place(self, pose: PoseTuple) -> None:
        """Move the robot (lifted and put down elsewhere); the encoders do not notice, a gyro sees the turn."""
        x, y, th = (float(c) for c in pose)
        if self._gyro is not None:  # carried from one heading to the other, the gyro integrates the turn
            self._oth += wrap_angle(th - self._th) * self._gyro.scale
        self._x, self._y, self._th = x, y, th

    # ------------------------------------------------------------------ inputs

    def command(self, linear: float, angular: float) -> tuple[float, float]:
        """Set the target body velocity (clamped to the drive limits); returns what was kept."""
        v = max(-self.max_linear, min(self.max_linear, float(linear)))
        w = max(-self.max_angular, min(self.max_angular, float(angular)))
        half = w * WHEEL_SEPARATION_M / 2.0
        self._cmd_left, self._cmd_right = v - half, v + half
        return v, w

    def step(self, dt: float) -> None:
        """Integrate ``dt`` seconds in equal substeps of at most 5 ms."""
        if dt <= 0.0:
            return
        n = max(1, math.ceil(dt / MAX_SUBSTEP_S - 1e-9))
        h = dt / n
        self._prepare(h)
        for _ in range(n):
            self._substep(h)

    # ----------------------------------------------------------------- outputs

    @property
    def true_pose(self) -> PoseTuple:
        return self._x, self._y, wrap_angle(self._th)

    @property
    def odometry_pose(self) -> PoseTuple:
        """Encoder dead reckoning from (0, 0, 0) at reset, in the start frame."""
        return self._ox, self._oy, wrap_angle(self._oth)

    @property
    def body_velocity(self) -> tuple[float, float]:
        """(v, w) as the encoders measure it."""
        return (self._left + self._right) / 2.0, (self._right - self._left) / WHEEL_SEPARATION_M

    @property
    def wheel_rates(self) -> tuple[float, float]:
        """Left and right wheel angular speeds, rad/s (what the Dynamixels report)."""
        return self._left / WHEEL_RADIUS_M, self._right / WHEEL_RADIUS_M

    @property
    def distance_travelled_m(self) -> float:
        """Path length of the true axle centre."""
        return self._distance

    # ---------------------------------------------------------------- internals

    def _normal(self) -> float:
        if not self._normals:
            self._normals = self._rng.standard_normal(1024).tolist()[::-1]
        return self._normals.pop()

    def _prepare(self, h: float) -> None:
        """Exact discretisation factors for a substep of h seconds (cached: h rarely changes)."""
        if h == self._h_cached:
            return
        self._h_cached = h
        self._lag_keep = math.exp(-h / self.tau) if self.tau > 0 else 0.0
        a = math.exp(-h / SLIP_CORRELATION_S)
        self._slip_keep = a
        self._slip_kick = self.wheel_noise * math.sqrt(1.0 - a * a)

    def _substep(self, h: float) -> None:
        if self.wheel_noise > 0:
            self._slip_left = self._slip_left * self._slip_keep + self._slip_kick * self._normal()
            self._slip_right = self._slip_right * self._slip_keep + self._slip_kick * self._normal()
        dv_max = MAX_WHEEL_ACCEL * h
        old_l, old_r = self._left, self._right
        lag = self._lag_keep
        want_l = self._cmd_left + (old_l - self._cmd_left) * lag
        want_r = self._cmd_right + (old_r - self._cmd_right) * lag
        new_l = old_l + max(-dv_max, min(dv_max, want_l - old_l))
        new_r = old_r + max(-dv_max, min(dv_max, want_r - old_r))
        self._left, self._right = new_l, new_r
        enc_l, enc_r = (old_l + new_l) / 2.0, (old_r + new_r) / 2.0  # mean rim speed over the substep
        v = (enc_l + enc_r) / 2.0
        burst_l, burst_r = self.slip_burst
        true_l = enc_l * (1.0 + self._slip_left + burst_l)
        true_r = enc_r * (1.0 + self._slip_right + burst_r)
        tv = (true_l + true_r) / 2.0
        tw = (true_r - true_l) / WHEEL_SEPARATION_M
        if self._gyro is None:
            w = (enc_r - enc_l) / WHEEL_SEPARATION_M
        else:  # wheels in the air spin, the body does not turn
            w = self._gyro.rate(0.0 if self.airborne else tw, h)
        self._ox, self._oy, self._oth = _integrate_arc(self._ox, self._oy, self._oth, v, w, h)
        if self.airborne:
            return  # wheels in the air: the encoders count, the robot goes nowhere
        self._x, self._y, self._th = _integrate_arc(self._x, self._y, self._th, tv, tw, h)
        self._distance += abs(tv) * h
