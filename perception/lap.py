"""Reading a calibration lap frame by frame, before any colour is known.

A patch is what the colour-agnostic detector (:mod:`perception.patches`) says: a region that
departs from the floor followed now and hides the tape, whatever its colour; the runs use the
same detector. Between patches the floor and tape colours are followed exactly as
the calibrated classifier will follow them in a run, so the lap's readings are normalised
the same way the run's will be. Pure: frames in, :class:`LapFrame` records out.
"""

from __future__ import annotations

import numpy as np

from perception.calibration import LapFrame, lap_episodes
from perception.colour import NOTHING, read_colour
from perception.config import ColourReading, LineDetector
from perception.line import LineObservation, detect_line
from perception.normalise import Background
from perception import patches
from perception.patches import PatchDetector

#: What the patch tracker is told on a patch-like frame (the colour is not known yet).
PATCH = "patch"


class LapReader:
    """Turns frames into :class:`LapFrame` records and patch/no-patch decisions."""

    def __init__(self, line_cfg: LineDetector, colour_cfg: ColourReading, *, rate: float = 0.05) -> None:
        self.line_cfg = line_cfg
        self.colour_cfg = colour_cfg
        self.background = Background(np.full(3, np.nan), np.full(3, np.nan), rate)
        self.patches = PatchDetector(self.background, colour_cfg.band, hold_frames=patches.HOLD_FRAMES)
        self.frames: list[LapFrame] = []
        self.line: LineObservation | None = None

    def read(self, image: np.ndarray, stamp: float, *, on_patch: bool = False,
             true_office: int | None = None) -> str:
        """Record one frame; PATCH or NOTHING. ``on_patch``: the tracker's state (no tracking then)."""
        self.line = detect_line(image, self.line_cfg)
        rgb = read_colour(image, self.colour_cfg)
        bg = self.background
        primed = bg.floor_readings > 0 and bg.line_readings > 0
        seen = self.patches.observe(image)
        patchy = primed and seen.patch
        clean = not seen.in_view and not on_patch and self.line.found  # floor and tape only: followed
        if primed:
            self.frames.append(LapFrame(stamp, rgb, bg.floor.copy(), bg.line.copy(), true_office, patchy, clean,
                                        patchy and seen.covered))
        if clean:
            bg.observe(image, self.colour_cfg, self.line_cfg, self.line)
            self.patches.learn_floor()
        else:
            bg.interrupt()
        return PATCH if patchy else NOTHING

    def patches_seen(self) -> int:
        """How many patches the fit will find in the frames so far (:func:`perception.calibration.lap_episodes`):
        a pale patch under flicker can end and start the tracker's episode again mid-patch, which the fit bridges."""
        return len(lap_episodes(self.frames)) if self.frames else 0
