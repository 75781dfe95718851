"""Does the run still fit its calibration? A monitor over patch-like readings.

Floor tracking follows light drift, but some changes it cannot undo (a light the
calibration never saw, patches that faded or were replaced). Then patches still look like
patches (far from floor and tape, whatever the light) but stop reading as any calibrated
colour. The monitor compares, over a sliding window of patch-like frames, the share read as
a colour with the share read on the calibration lap, and reports when it falls below half.
Pure; the run summary shows :meth:`CalibrationFit.summary`.
"""

from __future__ import annotations

import statistics
from collections import deque
from typing import Any, Protocol

import numpy as np

from perception.normalise import PRESENCE_THRESHOLD, Background

#: Patch-like frames judged together (about one patch crossing at lab speeds).
WINDOW = 60
#: Readings stop fitting when the window's read share is below this fraction of the lap's.
MIN_SHARE_RATIO = 0.5

NOTHING = "nothing"


class _Reading(Protocol):
    colour: str
    presence: float
    fit_distance: float


class CalibrationFit:
    """Counts patch-like frames and how many read as a colour; remembers when the fit broke."""

    def __init__(self, read_share: float, background: Background, *, source: str = "", window: int = WINDOW) -> None:
        self.expected = float(read_share)
        self.background = background
        self.source = source
        self._window: deque[bool] = deque(maxlen=window)
        self.patch_frames = 0
        self.read_frames = 0
        self._distances: list[float] = []
        self.unfit = False
        self.first_unfit_s: float | None = None
        self.unfit_periods = 0
        self.lowest_share: float | None = None

    def observe(self, reading: _Reading, t: float, *, patch: bool | None = None) -> None:
        """``patch``: the patch detector's verdict; None judges by the reading's presence."""
        if not (reading.presence >= PRESENCE_THRESHOLD if patch is None else patch):
            return
        read = reading.colour != NOTHING
        self.patch_frames += 1
        self.read_frames += read
        if np.isfinite(reading.fit_distance):
            self._distances.append(float(reading.fit_distance))
        self._window.append(read)
        if len(self._window) < (self._window.maxlen or 0):
            return
        share = sum(self._window) / len(self._window)
        self.lowest_share = share if self.lowest_share is None else min(self.lowest_share, share)
        bad = share < MIN_SHARE_RATIO * self.expected
        if bad and not self.unfit:
            self.unfit_periods += 1
            if self.first_unfit_s is None:
                self.first_unfit_s = t
        self.unfit = bad

    def summary(self) -> dict[str, Any]:
        """For the run summary: whether readings fit, since when not, and how the light moved."""
        share = self.read_frames / self.patch_frames if self.patch_frames else None
        bg = self.background
        change = bg.floor / np.maximum(bg.reference_floor, 1.0)
        if self.first_unfit_s is None:
            message = "readings fit the calibration"
        else:
            message = (f"readings stopped fitting the calibration at {self.first_unfit_s:.1f} s: fewer than "
                       f"{MIN_SHARE_RATIO * self.expected:.0%} of patch-like frames read as a colour over "
                       f"{self._window.maxlen} frames ({self.expected:.0%} on the calibration lap); "
                       "run `mission calibrate` under this light")
        return {
            "calibration": self.source,
            "fits": self.first_unfit_s is None,
            "fits_at_end": not self.unfit,
            "first_unfit_s": None if self.first_unfit_s is None else round(self.first_unfit_s, 3),
            "unfit_periods": self.unfit_periods,
            "patch_frames": self.patch_frames,
            "read_share": None if share is None else round(share, 3),
            "lowest_window_share": None if self.lowest_share is None else round(self.lowest_share, 3),
            "calibration_read_share": round(self.expected, 3),
            "median_fit_distance": round(statistics.median(self._distances), 3) if self._distances else None,
            "floor_change": [round(float(c), 3) for c in change],
            "light_steps": bg.steps,
            "message": message,
        }
