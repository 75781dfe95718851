"""The robot's camera as a pinhole looking at the floor: pixels <-> floor metres in the robot frame.

Pure math (numpy), built from ``robot.camera`` (hal/config.py). The simulator renders through
it (hal/sim/camera.py adds world poses) and the behaviours read the line through it, so one set
of line-following gains holds across lenses and mounts (behaviours/motion.py).

Why it lives in hal: the camera is a device of the robot, declared in the robot's settings, and
the simulator (hal) must not import perception. Perception stays in pixels (image processing);
the behaviours layer, which may import both, turns a line position in pixels into metres here.

Frames: robot x forward, y left, z up; camera optical frame x right, y down, z forward. The
camera sits ``x_m`` ahead of the wheel axle, ``z_m`` above the floor, pitched ``pitch_deg``
below horizontal (90 = straight down): the top of the image looks ahead and the image's left
is the robot's left. Derivation: sim-perception-telemetry.md section 2.1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hal.config import CameraDevice

#: Robot axes (x fwd, y left, z up) -> level camera axes (x right, y down, z fwd).
LEVEL_CAMERA = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def focal_px(width: int, hfov_deg: float) -> float:
    """Focal length in pixels from the horizontal field of view: f = (width/2) / tan(hfov/2)."""
    return (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)


def vfov_deg(width: int, height: int, hfov_deg: float) -> float:
    """Vertical field of view of square pixels."""
    return math.degrees(2.0 * math.atan((height / 2.0) / focal_px(width, hfov_deg)))


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics plus mount; every projection between image and floor derives from these."""

    width: int
    height: int
    f: float  # focal length, pixels
    x_m: float = 0.13
    z_m: float = 0.09
    pitch_deg: float = 90.0

    @classmethod
    def from_device(cls, device: "CameraDevice") -> "CameraModel":
        m = device.mount
        return cls(device.width, device.height, focal_px(device.width, device.hfov_deg), m.x_m, m.z_m, m.pitch_deg)

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @cached_property
    def intrinsics(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    @cached_property
    def rotation(self) -> np.ndarray:
        """Robot frame -> camera frame: level camera, then pitched down about camera x."""
        p = math.radians(self.pitch_deg)
        c, s = math.cos(p), math.sin(p)
        pitch = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        return pitch @ LEVEL_CAMERA

    @cached_property
    def centre_in_robot(self) -> np.ndarray:
        return np.array([self.x_m, 0.0, self.z_m])

    @cached_property
    def robot_homography(self) -> np.ndarray:
        """Robot-frame floor metres (X fwd, Y left) -> image pixels: H = K [r1 r2 t]."""
        r = self.rotation
        t = -r @ self.centre_in_robot
        return self.intrinsics @ np.column_stack([r[:, 0], r[:, 1], t])

    @property
    def horizon_row(self) -> float:
        """Image row of the horizon, v_h = cy - f tan(pitch); rows at or above it see no floor."""
        if self.pitch_deg >= 90.0:
            return -math.inf
        return self.cy - self.f * math.tan(math.radians(self.pitch_deg))

    @property
    def sky_rows(self) -> int:
        """How many top rows see no floor (0 unless the camera is tilted far up)."""
        vh = self.horizon_row
        if vh < 0.0:
            return 0
        return min(self.height, int(math.floor(vh)) + 1)

    def image_to_robot(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) -> robot-frame floor points (..., 2) = (ahead, left) metres; NaN above the horizon."""
        uv = np.asarray(uv, dtype=float)
        rays_cam = np.stack(
            [(uv[..., 0] - self.cx) / self.f, (uv[..., 1] - self.cy) / self.f, np.ones(uv.shape[:-1])], axis=-1
        )
        rays = rays_cam @ self.rotation  # R^T applied to each ray: camera -> robot frame
        down = rays[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(down < 0.0, -self.z_m / down, np.nan)
        return np.stack([self.x_m + lam * rays[..., 0], lam * rays[..., 1]], axis=-1)

    def floor_point(self, u: float, v: float) -> tuple[float, float]:
        """One pixel's floor point (ahead, left) in metres from the axle centre; NaN above the horizon.

        :meth:`image_to_robot` for one pixel in Python floats (the line follower calls it every tick):
        the same products summed in the same order, so the same bits, at a fifteenth of the cost.
        """
        x, y = (u - self.cx) / self.f, (v - self.cy) / self.f
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rotation_rows
        down = x * r02 + y * r12 + r22
        if not down < 0.0:
            return math.nan, math.nan
        lam = -self.z_m / down
        return self.x_m + lam * (x * r00 + y * r10 + r20), lam * (x * r01 + y * r11 + r21)

    @cached_property
    def _rotation_rows(self) -> tuple[tuple[float, ...], ...]:
        return tuple(tuple(float(c) for c in row) for row in self.rotation)

    def robot_to_image(self, points: np.ndarray) -> np.ndarray:
        """Robot-frame floor points (..., 2) -> pixels (..., 2); NaN behind the camera."""
        pts = np.asarray(points, dtype=float)
        homog = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1)
        img = homog @ self.robot_homography.T
        w = img[..., 2:3]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = img[..., :2] / w
        return np.where(w > 0.0, uv, np.nan)

    @property
    def centre_ahead_m(self) -> float:
        """How far ahead of the axle the optical axis meets the floor."""
        return self.x_m + (0.0 if self.pitch_deg >= 90.0 else self.z_m / math.tan(math.radians(self.pitch_deg)))
