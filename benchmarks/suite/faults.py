"""Random fault scenarios for the soak: one fault per run, its time and size drawn per seed.

Times scale with how long the mission normally takes (lab ~72 s, the report's method ~370 s),
so a fault lands anywhere in the run: on a straight, in a curve, at a patch or mid-delivery.
"""

from __future__ import annotations

from typing import Any

import numpy as np

FAULTS = ["camera_dropouts", "frozen_frames", "corrupted_frames", "lighting_steps", "missed_patches",
          "false_patches", "kidnaps", "wheel_slips", "line_gaps"]
COLOURS = ["green", "orange", "yellow", "blue"]


def scenario(fault: str, seed: int, mission_s: float) -> dict[str, Any]:
    """The fault spec (a sim.faults list entry) of soak run ``seed``."""
    rng = np.random.default_rng([seed, FAULTS.index(fault)])
    at = round(float(rng.uniform(0.05, 0.7) * mission_s), 2)
    u = lambda a, b: round(float(rng.uniform(a, b)), 3)  # noqa: E731
    office = int(rng.integers(0, 12))
    if fault in ("camera_dropouts", "frozen_frames"):
        return {"at_s": at, "duration_s": u(0.5, 3.0)}
    if fault == "corrupted_frames":
        return {"at_s": at, "duration_s": u(0.5, 3.0), "rows": u(0.1, 1.0)}
    if fault == "lighting_steps":
        return {"at_s": at, "gain": u(0.5, 1.5), "cast": [u(0.9, 1.1), u(0.9, 1.1), u(0.9, 1.1)]}
    if fault == "missed_patches":
        return {"office": office, "passes": [1]}
    if fault == "false_patches":
        return {"after_office": office, "at": u(0.3, 0.7), "colour": COLOURS[int(rng.integers(0, 4))]}
    if fault == "kidnaps":
        return {"at_s": max(at, 0.1 * mission_s), "to_office": office}
    if fault == "wheel_slips":
        return {"at_s": at, "duration_s": u(1.0, 4.0), "left": u(-0.5, 0.5), "right": u(-0.5, 0.5)}
    if fault == "line_gaps":
        return {"after_office": office, "at": u(0.3, 0.7), "length_m": u(0.05, 0.4)}
    raise ValueError(f"unknown fault {fault!r}")
