"""Colour readings relative to the floor and the line seen now: the light-robust space.

A camera reading x (band mean RGB) is mapped, per channel, to

    y = (x - line) / (floor - line)

so the floor reads (1, 1, 1) and the tape (0, 0, 0) whatever the light. This is a two-point
(black and white point) white balance: it undoes any per-channel gain (light level,
exposure, colour cast) *and* any per-channel offset (veiling glare, black level), which a
floor-only ratio would not. The floor and line are those the camera sees *now*, followed
between patches by :class:`Background` (on a patch no floor is in view).

Pure functions and a small stateful tracker over numpy arrays; no I/O.
"""

from __future__ import annotations

import math

import numpy as np

from perception.colour import STEP_RATE, is_light_step, read_floor
from perception.config import ColourReading, LineDetector
from perception.line import LineObservation, sampled_rows

#: Floor and line must differ by at least this much (grey levels) in a channel, else the
#: channel's span is clamped here so that noise is not blown up.
MIN_SPAN = 8.0
#: When no pixel looks like the tracked floor, a new floor is taken only after this many
#: frames in a row agree: a light step stays, a patch edge sweeping through the band does not.
#: They agree when the mean of the newer half is within STEP_STEADY (relative) of the older
#: half's (no trend), and no reading is more than STEP_SPREAD from another: mains flicker makes
#: frames alternate by up to 2 x MAX_FLICKER (perception/calibrated.py), which no 3% spread allows,
#: so under fluorescent tubes a light step was never followed (lab_calibrated.yaml, a 0.64 step).
STEP_FRAMES = 8
STEP_STEADY = 0.03
STEP_SPREAD = 0.3
#: Floor pixels: grey level within this factor of the tracked floor's (vignetting, drift) ...
FLOOR_GREY_RANGE = (0.75, 1.5)
#: ... and chromaticity (R/G and B/G) within this of the tracked floor's (patches differ).
FLOOR_CHROMA_TOLERANCE = 0.07
#: Fewer floor pixels than this share of the band: the light changed, use the plain reading.
MIN_FLOOR_SHARE = 0.15
#: Fewer clean tape pixels than this share of the line's middle: no tape reading.
MIN_TAPE_SHARE = 0.3
#: Reference readings use at most this many rows of a band and every SAMPLE_STEP-th
#: column: a few thousand pixels average the noise away, more only cost time.
SAMPLE_ROWS = 12
SAMPLE_STEP = 2


def normalise(rgb: np.ndarray, floor: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(3,) or (N, 3) camera RGB -> floor/line-normalised values (floor 1, line 0)."""
    span = np.maximum(np.asarray(floor, dtype=np.float64) - line, MIN_SPAN)
    return (np.asarray(rgb, dtype=np.float64) - line) / span


def denormalise(y: np.ndarray, floor: np.ndarray, line: np.ndarray) -> np.ndarray:
    """The inverse of :func:`normalise`: what the camera would read."""
    span = np.maximum(np.asarray(floor, dtype=np.float64) - line, MIN_SPAN)
    return np.asarray(y, dtype=np.float64) * span + line


#: A normalised reading this far (normalised units) from the floor-line grey segment is not
#: floor or tape: a patch, an edge of one, or something unknown. Light-independent.
PRESENCE_THRESHOLD = 0.10
GREY_RANGE = (-1.0, 2.0)


def presence(y: np.ndarray) -> np.ndarray | float:
    """Distance of normalised readings (..., 3) from grey: the line from tape (0) through floor (1).

    Grey brighter than the followed floor (a patch of sunlight, floor seen without the tape)
    or darker than the followed tape is still grey, so the line runs from GREY_RANGE[0] to
    GREY_RANGE[1] (and the tape tracker can follow the tape getting darker).
    """
    y = np.asarray(y, dtype=np.float64)
    t = np.clip(y.mean(axis=-1, keepdims=True), *GREY_RANGE)
    d = np.linalg.norm(y - t, axis=-1)
    return float(d) if d.ndim == 0 else d


def read_line_colour(image: np.ndarray, cfg: LineDetector, line: LineObservation,
                     floor: np.ndarray, tape: np.ndarray) -> np.ndarray | None:
    """Median RGB of the tape's middle half in the line band, None if no clean tape is seen.

    Only pixels that, normalised against the tracked ``floor`` and ``tape``, lie near the
    floor-tape grey line and darker than halfway count: where the band still overlaps a
    patch (leaving one, the line band is the last to clear it) those pixels are patch or a
    patch-tape mixture and are left out. Before the first reading (NaN references) all the
    middle columns' pixels count.
    """
    if not line.found or line.position_px is None or line.width_px < 4:
        return None
    band = sampled_rows(image, cfg.band, SAMPLE_ROWS)
    half = max(1.0, line.width_px / 4.0)
    c0 = max(0, int(round(line.position_px - half)))
    c1 = min(band.shape[1], int(round(line.position_px + half)) + 1)
    if c1 <= c0:
        return None
    pixels = band[:, c0:c1:SAMPLE_STEP].reshape(-1, 3).astype(np.float64)
    if all(math.isfinite(v) for v in (*floor, *tape)):
        y = normalise(pixels, floor, tape)
        # np.add.reduce / 3 is y.mean(axis=1) without its wrapper: darker than halfway to the floor
        keep = (_chroma_off(pixels, tape, floor) <= TAPE_CHROMA_TOLERANCE) & (np.add.reduce(y, axis=1) / 3 < 0.5)
    else:
        keep = np.ones(len(pixels), dtype=bool)
    if np.count_nonzero(keep) < MIN_TAPE_SHARE * len(pixels):
        return None
    return column_median(pixels[keep]) if image.dtype == np.uint8 else np.median(pixels[keep], axis=0)


def column_median(pixels: np.ndarray) -> np.ndarray:
    """``np.median(pixels, axis=0)`` of a non-empty (N, 3) float64 array of uint8 values, bit for bit, in
    a fifth of the time: the middle value, or the mean of the middle two, of each sorted column."""
    ordered = np.sort(pixels, axis=0)
    half = len(ordered) // 2
    return ordered[half].copy() if len(ordered) % 2 else (ordered[half - 1] + ordered[half]) / 2.0


#: Tape pixels: chromaticity (R/G, B/G) within this of the tracked tape's or floor's, or of any
#: mixture of the two (a blurred narrow tape's middle is one). Chromaticity, not distance from grey
#: in the normalised space: with a faint tape (a narrow one blurred, 30 levels from the floor) a
#: light's slow colour change moves the tape's normalised reading off grey long before the
#: tracker follows it, and a tape reading refused for that is never taken again.
TAPE_CHROMA_TOLERANCE = 0.07


def _chroma_off(pixels: np.ndarray, tape: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """(N,) distance of each pixel's (R/G, B/G) from the segment between the tape's and the floor's.

    A few dozen pixels per frame: the arithmetic is that of the plain form (ratios of the channels
    floored at 1, the projection clipped to the segment, the Euclidean norm), with fewer numpy calls.
    """
    lifted = np.maximum(pixels, 1.0)
    p = lifted[:, ::2] / lifted[:, 1:2]  # (R/G, B/G)
    a, b = _ratios(tape), _ratios(floor)
    ab = b - a
    denom = float(ab @ ab)
    if denom == 0.0:
        t = np.zeros(len(p))
    else:
        t = (p - a) @ ab / denom
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)  # np.clip(t, 0, 1)
    off = p - (a + t[:, None] * ab)
    return np.sqrt(np.add.reduce(off * off, axis=1))  # np.linalg.norm(off, axis=1)


def _ratios(rgb: np.ndarray) -> np.ndarray:
    """(R/G, B/G) of one colour, each channel floored at 1."""
    r, g, b = (max(float(v), 1.0) for v in rgb)
    return np.array([r / g, b / g])


def read_floor_like(image: np.ndarray, reading: ColourReading, floor: np.ndarray) -> np.ndarray | None:
    """Mean RGB of the colour band's pixels that look like the tracked floor, None if too few.

    "Like the floor" is by chromaticity (R/G, B/G), which vignetting and slow dimming leave
    alone but every patch colour changes, and by a wide grey-level range that excludes the
    tape. So the reading covers the same band area a patch reading does (the vignetted ends
    too), and a patch edge in the band does not leak into it.
    """
    band = sampled_rows(image, reading.band, SAMPLE_ROWS)[:, ::SAMPLE_STEP].astype(np.float32)
    r, g, b = band[..., 0], band[..., 1], band[..., 2]
    fr, fg, fb = (float(c) for c in np.maximum(floor, 1.0))
    grey = 0.299 * r + 0.587 * g + 0.114 * b
    floor_grey = 0.299 * fr + 0.587 * fg + 0.114 * fb
    lo, hi = FLOOR_GREY_RANGE
    gg = np.maximum(g, 1.0)
    tol = FLOOR_CHROMA_TOLERANCE
    mask = ((grey >= lo * floor_grey) & (grey <= hi * floor_grey)
            & (np.abs(r / gg - fr / fg) <= tol) & (np.abs(b / gg - fb / fg) <= tol))
    count = int(np.count_nonzero(mask))
    if count < MIN_FLOOR_SHARE * mask.size:
        return None
    if image.dtype != np.uint8:
        return band[mask].mean(axis=0).astype(np.float64)
    return masked_mean(band, mask, count)


#: Below this many pixels a float32 sum of uint8 values is exact, whatever the order of the additions.
_EXACT_FLOAT32_PIXELS = (1 << 24) // 255


def masked_mean(band: np.ndarray, mask: np.ndarray, count: int) -> np.ndarray:
    """(3,) float64: ``band[mask].mean(axis=0)`` of a float32 band holding uint8 values, bit for bit.

    numpy adds the selected rows one after another in float32; every partial sum is an integer
    below 2**24, so exact, and any order gives the same sum: here one matrix product (about 15x
    faster than the gather and the strided mean), then numpy's own division by the count.
    """
    if count == 0 or count >= _EXACT_FLOAT32_PIXELS:
        return band[mask].mean(axis=0).astype(np.float64)
    sums = mask.reshape(1, -1).astype(np.float32) @ band.reshape(-1, 3)
    return np.true_divide(sums[0], np.intp(count), out=np.empty(3, np.float32), casting="unsafe").astype(np.float64)


class Background:
    """The floor and line colours as the camera sees them now (raw RGB), followed over a run.

    Starts from the calibration's colours; the first reading of each replaces them (the
    light at the start of a run need not be the calibration's). Then an exponential moving
    average at ``rate`` per reading follows slow drift, and a floor reading far from the
    tracked value is followed at :data:`STEP_RATE`. When the light jumps so far that no
    pixel looks like the floor any more, the band's plain bright grey pixels become the
    floor once they have agreed for :data:`STEP_FRAMES` frames.
    """

    def __init__(self, floor: np.ndarray, line: np.ndarray, rate: float, *, track: bool = True) -> None:
        self.floor = np.array(floor, dtype=np.float64)
        self.line = np.array(line, dtype=np.float64)
        self.reference_floor = self.floor.copy()
        self.reference_line = self.line.copy()
        self.rate = float(rate)
        self.track = track
        self.floor_readings = 0
        self.line_readings = 0
        self.steps = 0
        self._unmatched: list[np.ndarray] = []  # plain floor readings while nothing looked like the floor
        self._fast_line = 0  # tape readings still to follow fast after a light step

    def normalise(self, rgb: np.ndarray) -> np.ndarray:
        return normalise(rgb, self.floor, self.line)

    def observe(self, image: np.ndarray, reading: ColourReading, line_cfg: LineDetector,
                line: LineObservation) -> None:
        """Take the floor and line colours from a frame known to show no patch."""
        if not self.track:
            return
        floor = read_floor_like(image, reading, self.floor)
        if floor is not None:
            self._unmatched.clear()
            stepped = self.observe_floor(floor)
            tape = read_line_colour(image, line_cfg, line, self.floor, self.line)
            if tape is None and self.line_readings == 0:
                tape = read_line_colour(image, line_cfg, line, np.full(3, np.nan), self.line)
            if tape is not None:
                self.observe_line(tape, fast=stepped or self._fast_line > 0)
                self._fast_line = max(0, self._fast_line - 1)
            return
        # No pixel looks like the floor we follow: the light changed, or a patch is coming
        # into view. Only a change that stays put for STEP_FRAMES frames is the light.
        candidate = read_floor(image, reading, balance=line.found)  # tape in view: no patch
        step = self._steady_change(candidate)
        if step is not None and candidate is not None:
            like = read_floor_like(image, reading, step)  # the same pixels as every other floor reading ...
            # ... scaled from this frame's light to the frames' mean (mains flicker: frames alternate)
            step = None if like is None else like * step / np.maximum(candidate, 1.0)
        if step is not None:
            if self.floor_readings and self.line_readings:  # the tape dims with the floor, channel by channel
                self.line = self.line * step / np.maximum(self.floor, 1.0)
            self.floor = step
            self.steps += 1
            self.floor_readings += 1
            self._fast_line = STEP_FRAMES  # then refine the tape from its own pixels, quickly

    def interrupt(self) -> None:
        """A frame went by without a floor reading (a patch was in view): a light step must
        show on consecutive frames, so the count starts again."""
        self._unmatched.clear()

    def _steady_change(self, candidate: np.ndarray | None) -> np.ndarray | None:
        """The mean of the last STEP_FRAMES plain floor readings if they agree, else None."""
        if candidate is None:
            self._unmatched.clear()
            return None
        if self.floor_readings == 0:
            return candidate  # nothing followed yet: the first reading is the floor
        self._unmatched.append(np.asarray(candidate, dtype=np.float64))
        if len(self._unmatched) < STEP_FRAMES:
            return None
        recent = np.array(self._unmatched[-STEP_FRAMES:])
        del self._unmatched[:-STEP_FRAMES]
        mean = recent.mean(axis=0)
        level, half = np.maximum(mean, 1.0), STEP_FRAMES // 2
        trend = np.abs(recent[half:].mean(axis=0) - recent[:half].mean(axis=0)) / level
        spread = (recent.max(axis=0) - recent.min(axis=0)) / level
        if float(np.max(trend)) > STEP_STEADY or float(np.max(spread)) > STEP_SPREAD:
            return None  # still changing: a patch edge sweeping through the band
        self._unmatched.clear()
        return mean

    def observe_floor(self, rgb: np.ndarray) -> bool:
        """Follow a floor reading; True if it was a light step (followed fast)."""
        rgb = np.asarray(rgb, dtype=np.float64)
        step = False
        if self.floor_readings == 0:
            self.floor = rgb.copy()
        else:
            step = is_light_step(rgb, self.floor)
            if step:
                self.steps += 1
            self.floor += (max(self.rate, STEP_RATE) if step else self.rate) * (rgb - self.floor)
        self.floor_readings += 1
        return step

    def observe_line(self, rgb: np.ndarray, *, fast: bool = False) -> None:
        """Follow a tape reading (fast after a light step the floor showed)."""
        rgb = np.asarray(rgb, dtype=np.float64)
        if self.line_readings == 0:
            self.line = rgb.copy()
        else:
            self.line += (max(self.rate, STEP_RATE) if fast else self.rate) * (rgb - self.line)
        self.line_readings += 1
