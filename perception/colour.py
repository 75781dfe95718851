"""What office colour is under the camera?

``read_colour`` averages a band of rows (the course's colour sensor); a classifier turns
that mean into a colour name or :data:`NOTHING`:

- :class:`ThresholdClassifier`: the report's Table 1, inclusive RGB boxes tried in the
  listed order (the boxes overlap, so order decides; kept faithful as the baseline);
- :class:`NearestClassifier`: nearest calibrated reference after a per-channel gain that
  maps the floor seen now back onto the calibration floor (follows dimming and casts),
  with a reject distance, a margin against straddling two colours, and the whole
  floor-to-line segment as a "nothing" candidate (a floor reading with some tape in it);
- :class:`perception.calibrated.CalibratedClassifier`: models learned by `mission calibrate`
  (:func:`perception.classifiers.make_classifier` picks one by ``colours.method``).

Pure functions and small stateful classes over numpy arrays; no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.config import (
    ColourReading,
    LineDetector,
    NearestColours,
    ThresholdColours,
)
from perception.line import (
    LineObservation,
    balance_on_floor,
    band_rows,
    chroma,
    grey_percentile,
    mean_rgb,
    sampled_rows,
)

NOTHING = "nothing"

#: ``read_floor``: floor pixels must be at least this fraction of the band's bright level.
FLOOR_BRIGHTNESS = 0.75
#: ``read_floor``: fewer floor pixels than this fraction of the band gives None.
MIN_FLOOR_FRACTION = 0.2
#: ``read_floor(tight=True)``: keep pixels down to this many noise sigmas below the floor's 90th percentile.
TIGHT_SIGMAS = 2.5
#: Guard against a dark (or zero) floor reading blowing up the gains.
_MIN_FLOOR_LEVEL = 1.0
#: A floor reading this far (relative) from the tracked floor is a light step: follow fast ...
STEP_CHANGE = 0.12
#: ... at this tracking rate (per reading) ...
STEP_RATE = 0.5
#: ... for this many readings from the step (the nearest classifier: its last 12% not at the slow rate).
STEP_READINGS = 8
#: A band reading this bright in a channel is clipped by the camera: the patch is at least that bright
#: there (a 1.38 bright, warm step puts orange's red at 289: read 254, it was 21 from orange and "nothing").
SATURATED_LEVEL = 250.0


def is_light_step(rgb: np.ndarray, tracked: np.ndarray) -> bool:
    """Whether a floor reading lies more than STEP_CHANGE (relative, in some channel) off the tracked floor."""
    return float(np.max(np.abs(rgb - tracked) / np.maximum(tracked, _MIN_FLOOR_LEVEL))) > STEP_CHANGE


def read_colour(image: np.ndarray, reading: ColourReading) -> np.ndarray:
    """Mean RGB (3,) float64 over the band's rows, all columns."""
    band = image[band_rows(image.shape[0], reading.band)]
    return np.array(cv2.mean(band)[:3], dtype=np.float64)


def read_floor(image: np.ndarray, reading: ColourReading, max_chroma: float = 45.0, *,
               tight: bool = False, balance: bool = False) -> np.ndarray | None:
    """Mean RGB of the band's bright, unsaturated pixels (the floor), None if too few.

    Used between patches to follow lighting drift; on a washed-out light patch it would
    return the patch, so call it only while no patch is being read. ``tight``: only pixels
    within the sensor noise of the floor's level, so the tape's blurred edges do not darken
    the reading when the tape fills much of the band (a narrow lens looking straight down).
    ``balance``: where too few pixels are unsaturated, look again with the band's colours
    balanced on its brighter half (:func:`~perception.line.balance_on_floor`): a warm, bright
    light makes the grey floor itself "saturated" (240, 211, 183 is 57 from grey), and a floor
    that is never read again is never followed (soak lighting_steps seed 38). A band that is all
    patch balances to grey too, so only callers that know the tape is in view pass it.
    """
    band = sampled_rows(image, reading.band)
    grey = cv2.cvtColor(band, cv2.COLOR_RGB2GRAY)
    mask = _bright_unsaturated(band, grey, max_chroma)
    if mask is None and balance:
        balanced = balance_on_floor(band)
        if balanced is not None:
            mask = _bright_unsaturated(balanced, grey, max_chroma)
    if mask is None:
        return None
    if tight:
        # the floor is the brightest large mode: its noise from the spread at the top of the candidates
        p75, p90 = grey_percentile(grey, mask, 75.0), grey_percentile(grey, mask, 90.0)
        noise = max(1.0, (p90 - p75) / 0.61)  # p90 - p75 of a normal distribution is 0.61 sigma
        near = cv2.threshold(grey, p90 - TIGHT_SIGMAS * noise, 1, cv2.THRESH_BINARY)[1]
        close = cv2.bitwise_and(mask, near)
        if cv2.countNonZero(close) >= MIN_FLOOR_FRACTION / 2 * grey.size:
            mask = close
    return mean_rgb(band, mask)  # cv2.mean(band, mask)[:3], bit for bit


def _bright_unsaturated(band: np.ndarray, grey: np.ndarray, max_chroma: float) -> np.ndarray | None:
    """1 on the band's unsaturated pixels near the brightest of them (the floor), None if too few."""
    unsaturated = cv2.threshold(chroma(band), max_chroma, 1, cv2.THRESH_BINARY_INV)[1]
    if cv2.countNonZero(unsaturated) < MIN_FLOOR_FRACTION * grey.size:
        return None
    bright = grey_percentile(grey, unsaturated, 90.0)
    dim = cv2.threshold(grey, FLOOR_BRIGHTNESS * bright, 1, cv2.THRESH_BINARY)[1]  # 1 if bright enough
    mask = cv2.bitwise_and(unsaturated, dim)
    if cv2.countNonZero(mask) < MIN_FLOOR_FRACTION * grey.size:
        return None
    return mask


@dataclass(frozen=True)
class Classification:
    """A decision with its fit: distances are RGB units after normalisation (NaN if n/a).

    ``nearest`` is the nearest candidate (a class, or NOTHING for the floor-line segment),
    even when the decision is NOTHING.
    """

    colour: str
    distance: float
    second_distance: float
    nearest: str


class ThresholdClassifier:
    """The report's Table 1: inclusive boxes in listed order, first match wins."""

    fit = None  # no calibration to fit

    def __init__(self, spec: ThresholdColours) -> None:
        self._boxes = [
            (name, np.array([box.r, box.g, box.b], dtype=np.float64)) for name, box in spec.classes.items()
        ]

    def classify_detail(self, rgb: np.ndarray) -> Classification:
        x = np.asarray(rgb, dtype=np.float64)
        for name, box in self._boxes:
            if bool(np.all((box[:, 0] <= x) & (x <= box[:, 1]))):
                return Classification(name, math.nan, math.nan, name)
        return Classification(NOTHING, math.nan, math.nan, NOTHING)

    def classify(self, rgb: np.ndarray) -> str:
        return self.classify_detail(rgb).colour

    def observe_floor(self, rgb: np.ndarray | None) -> None:
        """Fixed thresholds do not follow the light (that is their weakness)."""

    def adapt(self, image: np.ndarray, reading: ColourReading, line_cfg: LineDetector, line: LineObservation) -> None:
        """Fixed thresholds do not follow the light."""


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance from point x to the segment [a, b]."""
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((x - a) @ ab) / denom))
    return float(np.linalg.norm(x - (a + t * ab)))


class NearestClassifier:
    """Nearest reference colour after floor-referenced white balance, with rejection."""

    fit = None  # hand-measured references, no calibration to fit

    def __init__(self, spec: NearestColours) -> None:
        self.spec = spec
        self._floor_ref = np.array(spec.floor, dtype=np.float64)
        self._line_ref = np.array(spec.line, dtype=np.float64)
        self._names = list(spec.classes)
        self._candidates = [*self._names, NOTHING]  # the floor-to-line segment is the last candidate
        self._refs = np.array([ref.rgb for ref in spec.classes.values()], dtype=np.float64)
        self.floor_seen = self._floor_ref.copy()
        self._fast = 0  # readings still to follow at STEP_RATE after a light step
        self.last: Classification | None = None

    def observe_floor(self, rgb: np.ndarray | None) -> None:
        """Move the tracked floor colour towards a floor reading (EMA); None is ignored. A reading
        STEP_CHANGE or more from the tracked floor is a light step, followed at STEP_RATE for STEP_READINGS
        readings (to within 0.5%, not just to within STEP_CHANGE): at the slow
        rate, halved light took 3 s to follow, and an orange patch met 2.9 s after the step read 8%
        too dark, beyond max_distance (lighting-step soak seed 11: delivered a lap late)."""
        if rgb is None or not self.spec.track_floor:
            return
        rgb = np.asarray(rgb, dtype=np.float64)
        rate = self.spec.floor_tracking_rate
        if is_light_step(rgb, self.floor_seen):
            self._fast = STEP_READINGS
        if self._fast > 0:
            self._fast -= 1
            rate = max(rate, STEP_RATE)
        self.floor_seen = (1.0 - rate) * self.floor_seen + rate * rgb

    def adapt(self, image: np.ndarray, reading: ColourReading, line_cfg: LineDetector, line: LineObservation) -> None:
        """A frame with no patch in view: follow the floor colour (the band's bright grey pixels;
        balanced first under a colour cast when the tape shows, so the band is floor and tape)."""
        self.observe_floor(read_floor(image, reading, tight=True, balance=line.found))

    def gains(self) -> np.ndarray:
        """Per-channel gains that map the floor seen now onto the calibration floor."""
        return self._floor_ref / np.maximum(self.floor_seen, _MIN_FLOOR_LEVEL)

    def classify_detail(self, rgb: np.ndarray) -> Classification:
        raw = np.asarray(rgb, dtype=np.float64)
        x = raw * self.gains()
        names = self._candidates
        dists = np.empty(len(names))
        diff = self._refs - x
        clipped = raw >= SATURATED_LEVEL
        if clipped.any():  # the camera clipped it: only "at least this bright", no penalty where the class is brighter
            diff[:, clipped] = np.minimum(diff[:, clipped], 0.0)
        dists[:-1] = np.linalg.norm(diff, axis=1)
        dists[-1] = _segment_distance(x, self._floor_ref, self._line_ref)
        order = np.argsort(dists, kind="stable")
        best, second = float(dists[order[0]]), float(dists[order[1]])
        nearest = names[order[0]]
        ok = nearest != NOTHING and best <= self.spec.max_distance and second - best >= self.spec.margin
        self.last = Classification(nearest if ok else NOTHING, best, second, nearest)
        return self.last

    def classify(self, rgb: np.ndarray) -> str:
        return self.classify_detail(rgb).colour
