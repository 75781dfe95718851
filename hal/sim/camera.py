"""A pinhole camera looking at the floor: homographies between floor and image.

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
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hal.sim.config import SimCamera

PoseTuple = tuple[float, float, float]

#: Robot axes (x fwd, y left, z up) -> level camera axes (x right, y down, z fwd).
_LEVEL_CAMERA = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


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


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics plus mount; every projection the simulator needs derives from these."""

    width: int
    height: int
    f: float  # focal length, pixels
    x_m: float = 0.13
    z_m: float = 0.09
    pitch_deg: float = 90.0

    @classmethod
    def from_spec(cls, spec: SimCamera) -> "PinholeCamera":
        """Focal length from the horizontal field of view: f = (width/2) / tan(hfov/2)."""
        f = (spec.width / 2.0) / math.tan(math.radians(spec.hfov_deg) / 2.0)
        return cls(spec.width, spec.height, f, spec.x_m, spec.z_m, spec.pitch_deg)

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
        return pitch @ _LEVEL_CAMERA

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
        uv = np.asarray(uv, dtype=float)
        rays_cam = np.stack(
            [(uv[..., 0] - self.cx) / self.f, (uv[..., 1] - self.cy) / self.f, np.ones(uv.shape[:-1])], axis=-1
        )
        rays = rays_cam @ self.rotation  # R^T applied to each ray: camera -> robot frame
        down = rays[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(down < 0.0, -self.z_m / down, np.nan)
        fwd = self.x_m + lam * rays[..., 0]
        left = lam * rays[..., 1]
        robot = np.stack([fwd, left, np.ones_like(fwd)], axis=-1)
        world = robot @ robot_to_world(pose).T
        return world[..., :2]

    def centre_floor_point(self, pose: PoseTuple) -> tuple[float, float]:
        """The world floor point at the image centre (where ground truth reads the office)."""
        pitch = math.radians(self.pitch_deg)
        ahead = self.x_m + (0.0 if self.pitch_deg >= 90.0 else self.z_m / math.tan(pitch))
        x, y, theta = pose
        return x + ahead * math.cos(theta), y + ahead * math.sin(theta)
