"""A small picture of a simulated world for the log: floor image, tape path, patches.

Why: the report draws the trajectory over the floor without rebuilding the world (and
without importing the simulator). Duck-typed on the simulator's ``World`` fields.
"""

from __future__ import annotations

import base64
from typing import Any

import cv2
import numpy as np

MAX_SIDE_PX = 900
MAX_PATH_POINTS = 1500


def world_sketch(world: Any) -> dict[str, Any]:
    """``floor_png`` (base64), ``extent_m``, ``path``, ``patches``, ``start_pose`` of a World."""
    floor = np.asarray(world.floor)
    h, w = floor.shape[:2]
    scale = min(1.0, MAX_SIDE_PX / max(h, w))
    small = cv2.resize(floor, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    ok, png = cv2.imencode(".png", cv2.cvtColor(small, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("could not encode the floor image as PNG")
    width_m, height_m = w * world.metres_per_px, h * world.metres_per_px
    path = np.asarray(world.path, dtype=float)
    step = max(1, -(-len(path) // MAX_PATH_POINTS))
    return {
        "floor_png": base64.b64encode(png.tobytes()).decode("ascii"),
        "extent_m": [-width_m / 2, width_m / 2, -height_m / 2, height_m / 2],
        "path": np.round(path[::step], 4).tolist(),
        "patches": [{"office": p.office, "colour": p.colour, "centre_xy": [round(float(c), 4) for c in p.centre_xy]}
                    for p in world.patches],
        "start_pose": [float(v) for v in world.start_pose],
    }


def floor_image(sketch: dict[str, Any]) -> np.ndarray:
    """The sketch's floor as an RGB uint8 array."""
    from hal.image_limits import MAX_IMAGE_PIXELS
    from missions.telemetry.reader import (
        decode_frame,  # refused from its header above the floor budget
    )

    return decode_frame(sketch, "the run log's /world", 4 * MAX_IMAGE_PIXELS, key="floor_png", what="floor sketch")
