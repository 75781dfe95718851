"""Reading a calibration lap frame by frame, before any colour is known.

A patch is anything far from floor and tape once readings are normalised against the floor
and tape seen now (:func:`perception.normalise.presence`): that needs no colour model and
holds under any light. Between patches the floor and tape colours are followed exactly as
the calibrated classifier will follow them in a run, so the lap's readings are normalised
the same way the run's will be. Pure: frames in, :class:`LapFrame` records out.
"""

from __future__ import annotations

import numpy as np

from missions.schema import ColourReading, LineDetector
from perception.calibration import LapFrame
from perception.colour import NOTHING, read_colour
from perception.line import LineObservation, detect_line
from perception.normalise import PRESENCE_THRESHOLD, Background, presence

#: What the patch tracker is told on a patch-like frame (the colour is not known yet).
PATCH = "patch"


class LapReader:
    """Turns frames into :class:`LapFrame` records and patch/no-patch decisions."""

    def __init__(self, line_cfg: LineDetector, colour_cfg: ColourReading, *, rate: float = 0.05) -> None:
        self.line_cfg = line_cfg
        self.colour_cfg = colour_cfg
        self.background = Background(np.full(3, np.nan), np.full(3, np.nan), rate)
        self.frames: list[LapFrame] = []
        self.line: LineObservation | None = None

    def read(self, image: np.ndarray, stamp: float, *, on_patch: bool = False,
             true_office: int | None = None) -> str:
        """Record one frame; PATCH or NOTHING. ``on_patch``: the tracker's state (no tracking then)."""
        self.line = detect_line(image, self.line_cfg)
        rgb = read_colour(image, self.colour_cfg)
        bg = self.background
        primed = bg.floor_readings > 0 and bg.line_readings > 0
        patchy = primed and presence(bg.normalise(rgb)) >= PRESENCE_THRESHOLD
        if primed:
            self.frames.append(LapFrame(stamp, rgb, bg.floor.copy(), bg.line.copy(), true_office))
        if not patchy and not on_patch and self.line.found:
            bg.observe(image, self.colour_cfg, self.line_cfg, self.line)
        else:
            bg.interrupt()
        return PATCH if patchy else NOTHING
