"""A simulated floor: an RGB image in metres, the tape's centreline and the office patches.

World builders (:mod:`hal.sim.world_generated`, :mod:`hal.sim.world_image`) produce a
:class:`World`; the renderer only needs ``floor``, ``metres_per_px`` and ``origin_px``; the
ground truth uses ``office_label`` and ``path``.

Coordinates: world metres with x to the right and y up, origin at the floor image centre.
Floor-image pixel (u, v): u = cx + x / mpp, v = cy - y / mpp.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Patch:
    """One office patch: its index on the map, its colour and where it lies along the loop."""

    office: int
    colour: str
    centre_s: float
    centre_xy: tuple[float, float]


@dataclass
class World:
    floor: np.ndarray  # (H, W, 3) uint8 RGB, palette colours, edges already mixed
    metres_per_px: float
    path: np.ndarray  # (N, 2) closed tape centreline in driving order, metres
    patches: list[Patch]  # in office (map) order
    start_pose: tuple[float, float, float]  # x, y, heading (rad)
    office_label: np.ndarray  # (H, W) int16: office index under that floor pixel, -1 for none
    path_s: np.ndarray = field(init=False)  # cumulative arc length at each path vertex

    def __post_init__(self) -> None:
        closed = np.vstack([self.path, self.path[:1]])
        seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
        self.path_s = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def origin_px(self) -> tuple[float, float]:
        h, w = self.floor.shape[:2]
        return (w - 1) / 2.0, (h - 1) / 2.0

    @property
    def loop_length_m(self) -> float:
        return float(self.path_s[-1])

    @property
    def size_m(self) -> tuple[float, float]:
        h, w = self.floor.shape[:2]
        return w * self.metres_per_px, h * self.metres_per_px

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World metres (..., 2) to floor-image pixel coordinates (..., 2)."""
        cx, cy = self.origin_px
        xy = np.asarray(xy, dtype=float)
        return np.stack([cx + xy[..., 0] / self.metres_per_px, cy - xy[..., 1] / self.metres_per_px], axis=-1)

    def office_at(self, x: float, y: float) -> int | None:
        """The office whose patch covers the world point (x, y), or None."""
        # to_px's arithmetic on Python floats (the same IEEE operations, without building arrays)
        cx, cy = self.origin_px
        u, v = float(cx + float(x) / self.metres_per_px), float(cy - float(y) / self.metres_per_px)
        iu, iv = int(round(u)), int(round(v))
        h, w = self.office_label.shape
        if 0 <= iv < h and 0 <= iu < w:
            label = int(self.office_label[iv, iu])
            return label if label >= 0 else None
        return None

    def distance_to_line(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the tape centreline."""
        p = np.array([x, y])
        a = self.path
        b = np.roll(self.path, -1, axis=0)
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        closest = a + ab * t[:, None]
        return float(np.min(np.linalg.norm(closest - p, axis=1)))
