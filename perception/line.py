"""Where is the tape line in the camera image?

Two detectors over a horizontal band of rows near the bottom of the image:

- ``column``: the report's/course's method, kept faithful on purpose (it is the baseline
  the robust one is measured against): darkest column of the smoothed band mean, an
  integer, and it always "finds" a line, even on bare floor or a dark patch.
- ``robust``: darkness relative to the floor seen in the same band, saturated (patch)
  pixels excluded, a lost-line verdict, and a sub-pixel centroid.

Pure functions over RGB ``uint8`` (H, W, 3) arrays; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.config import Band, LineDetector

#: Percentile of the band's valid grey levels taken as the floor level. High, because the
#: tape can cover half of the valid pixels when a patch hides part of the band.
FLOOR_PERCENTILE = 90.0
#: A column with fewer valid (unsaturated) pixels than this fraction of the band rows is 0.
MIN_COLUMN_VALID = 0.25
#: The line is lost when fewer than this fraction of the band's pixels are valid.
MIN_BAND_VALID = 0.15
#: A dark run cut by the image's left or right edge is one-sided: the floor seen beside a pale
#: patch brighter than it (which sets the band's floor level) looks like one, 25-37 grey levels
#: deep on the pale course lab. It is the line only from this contrast (a mission's min_contrast
#: below it applies to dips with floor on both sides, e.g. a narrow blurred tape under dim light).
EDGE_MIN_CONTRAST = 40.0
#: In the look balanced on the floor, a run cut by one edge is no line when the other edge is this dark
#: too (a share of its contrast): a band all on a bright patch comes out grey, and the lens's vignetting
#: (up to 0.3) darkens both edges alike, by up to ~50 levels. A tape cut by one edge leaves the other
#: edge floor: vignetting alone darkens it, by about half a tape's contrast on this lens.
VIGNETTE_EDGE_SHARE = 0.75
#: The robust detector reads at most this many evenly spaced rows of the band: the tape
#: runs across the rows, so more rows only average noise that is already small.
MAX_BAND_ROWS = 24


@dataclass(frozen=True)
class LineObservation:
    """One line reading: column position (0 = left), darkness contrast, width in columns.

    ``contrast`` is grey levels (robust: peak smoothed darkness below the floor; column:
    median minus darkest of the smoothed band mean); ``width_px`` is the dark run's width
    at half contrast (0 when lost); ``floor_share`` tells bare floor (near 1) from a patch.
    """

    found: bool
    position_px: float | None
    contrast: float
    width_px: float
    floor_share: float = 1.0  # 'robust': share of the band that is unsaturated (floor or tape), not patch


def band_rows(height: int, band: Band) -> slice:
    """Image rows of ``band`` (fractions of the height), never empty."""
    top, bottom = sorted(band.rows)
    r0 = min(int(round(top * height)), height - 1)
    r1 = max(int(round(bottom * height)), r0 + 1)
    return slice(r0, min(r1, height))


def sampled_rows(image: np.ndarray, band: Band, max_rows: int = MAX_BAND_ROWS) -> np.ndarray:
    """The band's rows, every k-th so that at most ``max_rows`` remain (a view, no copy)."""
    rows = band_rows(image.shape[0], band)
    step = max(1, -(-(rows.stop - rows.start) // max_rows))
    return image[rows.start : rows.stop : step]


def chroma(band: np.ndarray) -> np.ndarray:
    """Per-pixel max-min of RGB (uint8): ~0 for floor and tape, large for a patch."""
    r, g, b = cv2.split(band)
    return cv2.subtract(cv2.max(cv2.max(r, g), b), cv2.min(cv2.min(r, g), b))


def grey_percentile(grey: np.ndarray, mask: np.ndarray, percentile: float) -> int:
    """Percentile of uint8 ``grey`` over nonzero ``mask`` pixels (histogram, no sort)."""
    cumulative = np.cumsum(cv2.calcHist([grey], [0], mask, [256], [0, 256]).ravel())
    # float32 counts: exact integers below 2**24, so the last cumulative count is hist.sum()
    return int(np.searchsorted(cumulative, percentile / 100.0 * cumulative[-1]))


def smooth(profile: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average of ``width`` columns, same length, edge-aware.

    An even width uses half weights at both ends so the kernel stays symmetric (no
    half-pixel shift); at the image edges the mean is over the columns that exist.
    """
    profile = np.asarray(profile, dtype=np.float64)
    if width <= 1:
        return profile.copy()
    kernel, norm = _smoothing(profile.size, width)
    return np.convolve(profile, kernel, mode="same") / norm


_SMOOTHING: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _smoothing(size: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`smooth`'s kernel and the per-column weight it adds up to, made once per profile size and width."""
    made = _SMOOTHING.get((size, width))
    if made is None:
        if width % 2:
            kernel = np.ones(width)
        else:
            kernel = np.ones(width + 1)
            kernel[0] = kernel[-1] = 0.5
        made = _SMOOTHING[(size, width)] = (kernel, np.convolve(np.ones(size), kernel, mode="same"))
        for a in made:
            a.flags.writeable = False
    return made


def _region(profile: np.ndarray, peak: int, level: float) -> tuple[int, int]:
    """Inclusive [left, right] of the contiguous run around ``peak`` with profile > level."""
    below = np.flatnonzero(profile <= level)
    k = int(np.searchsorted(below, peak))
    left = int(below[k - 1]) + 1 if k > 0 else 0
    right = int(below[k]) - 1 if k < below.size else profile.size - 1
    return left, right


def find_line_column(image: np.ndarray, band: Band, smoothing_px: int) -> LineObservation:
    """The report's line index: darkest column of the smoothed band mean (always found)."""
    grey = cv2.cvtColor(image[band_rows(image.shape[0], band)], cv2.COLOR_RGB2GRAY)
    mean = cv2.reduce(grey, 0, cv2.REDUCE_AVG, dtype=cv2.CV_32F).ravel()
    profile = smooth(mean, smoothing_px)
    darkest = int(np.argmin(profile))
    # contrast/width only describe the reading; the method itself ignores them.
    contrast = float(np.median(profile) - profile[darkest])
    width = 0.0
    if contrast > 0.0:
        left, right = _region(-profile, darkest, -(profile[darkest] + contrast / 2.0))
        width = float(right - left + 1)
    return LineObservation(True, float(darkest), contrast, width)


def _lost(contrast: float = 0.0, floor_share: float = 0.0) -> LineObservation:
    return LineObservation(False, None, contrast, 0.0, floor_share)


def find_line_robust(image: np.ndarray, cfg: LineDetector) -> LineObservation:
    """Sub-pixel line centre from floor-relative darkness of unsaturated band pixels.

    With ``cfg.white_balance``, a band where no line shows is looked at once more with its
    colours balanced on the floor: a colour cast (a warm lamp, a blue dusk) makes the grey
    floor look coloured, and the saturation test would then throw the floor away with the
    patches. Frames where the line shows are never changed by this. In the second look a dark
    run cut by one image edge counts only if the other edge is not about as dark: a band all on
    a patch comes out grey too, and the lens's vignetting then darkens both edges alike, like a
    tape beside each (calibrated lighting seed 28).
    """
    band = sampled_rows(image, cfg.band)
    found = _robust_in_band(band, cfg)
    if found.found or not cfg.white_balance:
        return found
    balanced = balance_on_floor(band)
    if balanced is None:
        return found
    again = _robust_in_band(balanced, cfg, balanced=True)
    return again if again.found else found


def balance_on_floor(band: np.ndarray) -> np.ndarray | None:
    """``band`` with each channel scaled so the floor comes out grey, or None if it already is.

    The floor is taken as the brighter half of the band's pixels (the tape is darker, and the
    band is mostly floor whenever a line can be seen at all); on a patch this balances the
    patch instead, which is harmless: a uniform patch shows no line either way.
    """
    grey = cv2.cvtColor(band, cv2.COLOR_RGB2GRAY)
    bright = (grey >= grey_percentile(grey, None, 50.0)).astype(np.uint8)
    floor = mean_rgb(band, bright)
    if floor.min() <= 0.0 or floor.max() - floor.min() < 8.0:
        return None  # no cast to speak of: the first look was the right one
    gains = np.clip(floor.mean() / floor, 0.5, 2.0)
    return scale_channels(band, tuple(float(g) for g in gains))


#: Every uint8 value in each channel: the look-up table of a per-channel operation is that operation on it.
_RAMP = np.repeat(np.arange(256, dtype=np.uint8)[None, :, None], 3, axis=2)


def mean_rgb(image: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """(3,) float64: ``cv2.mean(image, mask)[:3]``, bit for bit, several times faster on a uint8 RGB band.

    cv2.mean adds each channel's values exactly (integers) and multiplies the sums by 1 / count;
    this does the same with ``cv2.sumElems`` over the image with the pixels outside the mask set to
    0 (tests/test_perception_line.py checks it against cv2.mean, where sum * (1 / n) and sum / n differ).
    """
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        return np.array(cv2.mean(image, mask=mask)[:3], dtype=np.float64)
    if mask is None:
        n, sums = image.shape[0] * image.shape[1], cv2.sumElems(image)
    else:
        n, sums = cv2.countNonZero(mask), cv2.sumElems(cv2.bitwise_and(image, image, mask=mask))
    if n == 0:
        return np.zeros(3)
    scale = 1.0 / n
    return np.array([sums[0] * scale, sums[1] * scale, sums[2] * scale])


def scale_channels(band: np.ndarray, gains: tuple[float, float, float]) -> np.ndarray:
    """``cv2.multiply(band, gains + (0,), dtype=cv2.CV_8U)``, bit for bit, about 3x faster on a uint8 RGB band.

    Each output channel depends on that channel's value alone, so the multiply runs once on the 256
    values and is applied as a per-channel look-up table (tests/test_perception_line.py checks it).
    """
    gains4 = tuple(float(g) for g in gains) + (0.0,)
    if band.dtype != np.uint8 or band.ndim != 3 or band.shape[2] != 3:
        return cv2.multiply(band, gains4, dtype=cv2.CV_8U)
    return cv2.LUT(band, cv2.multiply(_RAMP, gains4, dtype=cv2.CV_8U))


def _robust_in_band(band: np.ndarray, cfg: LineDetector, *, balanced: bool = False) -> LineObservation:
    """The line in ``band``; ``balanced`` (the look balanced on the floor): no run cut by one edge with the
    other edge as dark."""
    rows = band.shape[0]
    grey = cv2.cvtColor(band, cv2.COLOR_RGB2GRAY)
    # 1 where chroma <= max_chroma (floor or tape), 0 where saturated (patch)
    valid = cv2.threshold(chroma(band), cfg.max_chroma, 1, cv2.THRESH_BINARY_INV)[1]
    n_valid = int(cv2.countNonZero(valid))
    share = n_valid / grey.size
    if n_valid < MIN_BAND_VALID * grey.size:
        return _lost(0.0, share)

    floor = grey_percentile(grey, valid, FLOOR_PERCENTILE)
    dark = cv2.subtract(cv2.bitwise_not(grey), 255.0 - floor)  # floor - grey, clipped at 0
    dark = cv2.multiply(dark, valid)
    sums = cv2.reduce(dark, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    counts = cv2.reduce(valid, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    enough = counts >= max(1.0, MIN_COLUMN_VALID * rows)
    raw = np.where(enough, sums / np.maximum(counts, 1), 0.0)

    profile = smooth(raw, cfg.smoothing_px)
    peak = int(np.argmax(profile))
    contrast = float(profile[peak])
    if contrast < cfg.min_contrast or contrast <= 0.0:
        return _lost(contrast, share)
    half = contrast / 2.0
    left, right = _region(profile, peak, half)
    edge_cut = left == 0 or right == profile.size - 1
    if edge_cut and contrast < max(cfg.min_contrast, EDGE_MIN_CONTRAST):
        return _lost(contrast, share)  # cut by the image's edge: one-sided, maybe floor beside a pale patch
    if edge_cut and balanced and profile[-1 if left == 0 else 0] >= VIGNETTE_EDGE_SHARE * contrast:
        return _lost(contrast, share)  # both edges as dark: the lens's fall-off on a uniform band, not a tape
    # Weight by darkness above the half level: columns at the region's rounded edges then
    # carry ~no weight, so the centroid is not biased by where the edges fall.
    weights = profile[left : right + 1] - half
    centre = left + float(np.dot(weights, np.arange(weights.size)) / weights.sum())
    # Width at half maximum of the unsmoothed profile (smoothing widens a narrow tape).
    top = left + int(np.argmax(raw[left : right + 1]))
    w_left, w_right = _region(raw, top, raw[top] / 2.0)
    return LineObservation(True, centre, contrast, float(w_right - w_left + 1), share)


def detect_line(image: np.ndarray, cfg: LineDetector) -> LineObservation:
    """Run the detector the mission asks for (``cfg.method``)."""
    if cfg.method == "column":
        return find_line_column(image, cfg.band, cfg.smoothing_px)
    if cfg.method == "robust":
        return find_line_robust(image, cfg)
    raise ValueError(f"unknown line detector method {cfg.method!r}; expected 'column' or 'robust'")
