"""Pale labs for tests: sim overrides of missions/lab_calibrated.yaml with floor-close patch colours.

Camera readings like those published for the real course lab: patches pale and close to the
floor (10-60 RGB units away), some *brighter* than a slightly tinted floor and nearly grey,
with hues moved by the camera's white balance (blue reads lavender, yellow beige, orange
salmon). :data:`COURSE_LAB` is a hand-drawn one; :func:`random_pale_lab` draws one from that
envelope (floor grey to beige, tape 19-48 mm of varying darkness, a 62 or 86 degree lens
tilted 60-90 degrees).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: A slightly warm floor; a lavender-grey "blue", a near-grey green and a beige "yellow" all
#: brighter than it, and a salmon "orange".
COURSE_LAB: dict[str, list[int]] = {
    "floor": [170, 166, 156],
    "line": [66, 64, 62],
    "blue": [190, 174, 198],
    "green": [176, 184, 168],
    "yellow": [192, 184, 150],
    "orange": [204, 160, 142],
}
#: The same patches on a neutral floor (then the "blue" reads purple: hue near 280 degrees).
COURSE_LAB_NEUTRAL_FLOOR = {**COURSE_LAB, "floor": [168, 168, 168]}

#: The map's colour names and the hue (degrees) each is drawn around.
HUES = {"green": 125.0, "orange": 25.0, "yellow": 55.0, "blue": 220.0}


def chroma_rgb(magnitude: float, hue_deg: float) -> np.ndarray:
    """An RGB offset of zero mean, ``magnitude`` long, in the direction of ``hue_deg`` (HSV hues)."""
    h = math.radians(hue_deg)
    red = np.array([2.0, -1.0, -1.0]) / math.sqrt(6.0)
    green_blue = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
    return magnitude * (math.cos(h) * red + math.sin(h) * green_blue)


def random_pale_lab(rng: np.random.Generator) -> dict[str, Any]:
    """A ``sim`` override: floor, tape, pale patches 10-60 units from the floor, lens and tilt."""
    while True:
        grey = rng.uniform(140.0, 200.0)
        floor = grey + chroma_rgb(rng.uniform(0.0, 12.0), rng.uniform(20.0, 70.0))  # grey to beige
        line = np.full(3, rng.uniform(35.0, grey - 70.0)) + rng.normal(0.0, 2.0, 3)
        colours = {}
        for name, hue in HUES.items():
            while True:
                offset = np.ones(3) * rng.uniform(-30.0, 30.0) + chroma_rgb(rng.uniform(8.0, 45.0),
                                                                            hue + rng.uniform(-30.0, 30.0))
                if 10.0 <= np.linalg.norm(offset) <= 60.0:
                    break
            colours[name] = floor + offset
        rgb = {"floor": floor, "line": line, **colours}
        values = list(colours.values())
        apart = min(np.linalg.norm(a - b) for i, a in enumerate(values) for b in values[i + 1:])
        if apart >= 18.0 and all(np.all((v >= 5) & (v <= 250)) for v in rgb.values()):
            break
    camera = {"hfov_deg": float(rng.choice([62.2, 86.0])), "pitch_deg": float(rng.uniform(60.0, 90.0)),
              "vignetting": float(rng.uniform(0.0, 0.3))}
    return {
        "palette": {k: [int(round(c)) for c in v] for k, v in rgb.items()},
        "world": {"line_width_m": float(rng.uniform(0.019, 0.048))},
        "camera": camera,
    }
