"""The robot's pinhole camera (hal/camera_model.py) in the world: homographies between floor and image.

The floor is a plane, so one 3x3 homography per pose renders the whole image with a single
``cv2.warpPerspective`` (derivation: sim-perception-telemetry.md section 2.1).

Frames: robot x forward, y left, z up; camera optical frame x right, y down, z forward.
The camera sits ``x_m`` ahead of the wheel axle, ``z_m`` above the floor, pitched
``pitch_deg`` below horizontal (90 = straight down). So the top of the image looks ahead
and the left of the image is the robot's left, as :mod:`hal.base` requires.
A pose is ``(x, y, theta)`` in world metres (x right, y up, theta counter-clockwise from +x).
"""

from __future__ import annotations

import math

import numpy as np

from hal.camera_model import CameraModel, focal_px
from hal.config import CameraDevice
from hal.sim.config import SimCamera

PoseTuple = tuple[float, float, float]


def world_to_robot(pose: PoseTuple) -> np.ndarray:
    """3x3 map of homogeneous world floor points into the robot frame at ``pose``."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, -c * x - s * y], [-s, c, s * x - c * y], [0.0, 0.0, 1.0]])


def robot_to_world(pose: PoseTuple) -> np.ndarray:
    """3x3 map of homogeneous robot-frame floor points into the world."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def floor_px_to_world(metres_per_px: float, origin_px: tuple[float, float]) -> np.ndarray:
    """3x3 map of floor-image pixels to world metres (u = cx + x/mpp, v = cy - y/mpp)."""
    cx, cy = origin_px
    m = metres_per_px
    return np.array([[m, 0.0, -cx * m], [0.0, -m, cy * m], [0.0, 0.0, 1.0]])


class PinholeCamera(CameraModel):
    """The robot's camera model (hal/camera_model.py) placed in the world at a robot pose."""

    @classmethod
    def from_spec(cls, spec: SimCamera | CameraDevice) -> "PinholeCamera":
        """From ``robot.camera``, or from a SimCamera (geometry left None: robot.camera's defaults)."""
        if isinstance(spec, CameraDevice):
            m = spec.mount
            return cls(spec.width, spec.height, focal_px(spec.width, spec.hfov_deg), m.x_m, m.z_m, m.pitch_deg)
        spec = spec.resolved()
        assert spec.width is not None and spec.hfov_deg is not None and spec.height is not None
        return cls(spec.width, spec.height, focal_px(spec.width, spec.hfov_deg), spec.x_m, spec.z_m, spec.pitch_deg)

    def world_homography(self, pose: PoseTuple) -> np.ndarray:
        """World floor metres -> image pixels for a robot at ``pose``."""
        return self.robot_homography @ world_to_robot(pose)

    def floor_image_homography(
        self, pose: PoseTuple, metres_per_px: float, origin_px: tuple[float, float]
    ) -> np.ndarray:
        """Floor-image pixels (World.to_px convention) -> camera-image pixels."""
        return self.world_homography(pose) @ floor_px_to_world(metres_per_px, origin_px)

    def project(self, points_xy: np.ndarray, pose: PoseTuple = (0.0, 0.0, 0.0)) -> np.ndarray:
        """World floor points (..., 2) -> pixels (..., 2); NaN where the point is behind the camera."""
        pts = np.asarray(points_xy, dtype=float)
        homog = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1)
        img = homog @ self.world_homography(pose).T
        w = img[..., 2:3]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = img[..., :2] / w
        return np.where(w > 0.0, uv, np.nan)

    def image_to_floor(self, uv: np.ndarray, pose: PoseTuple = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Pixels (..., 2) -> world floor points (..., 2); NaN for pixels above the horizon."""
        robot = self.image_to_robot(uv)
        homog = np.concatenate([robot, np.ones(robot.shape[:-1] + (1,))], axis=-1)
        world = homog @ robot_to_world(pose).T
        return world[..., :2]

    def centre_floor_point(self, pose: PoseTuple) -> tuple[float, float]:
        """The world floor point at the image centre (where ground truth reads the office)."""
        ahead = self.centre_ahead_m
        x, y, theta = pose
        return x + ahead * math.cos(theta), y + ahead * math.sin(theta)
