"""Is a patch in view? A colour-agnostic detector from the image's spatial structure.

A patch is a region of the floor that departs from the floor followed now and hides the
tape: brighter or darker than the floor, pale or saturated, tinted or grey. No colour model
is needed, so the calibration lap and the runs use the same detector (the classifier then
only names the colour).

The image is cut into horizontal strips. In each strip:

- *tape visible*: the strip's column profile (grey) has a dip darker than its surroundings on
  both sides by at least half the floor-to-tape contrast (relative, so light level does not
  matter; two-sided, so vignetting towards the image edges is no dip);
- *departure*: the strip's mean colour, the tape columns bridged by interpolation, against
  the floor followed now as that strip sees it (each strip's own share of the floor, which
  takes vignetting out), in units of the floor-to-tape contrast.

A strip is *patch-like* when it departs and shows no tape. The colour band is on a patch when
most of its strips are patch-like. What tells a patch from a light step is structure: a patch
comes into view across part of the image (from the far, top edge when driving) and hides the
tape; a light step changes every strip at once and leaves the tape in view. So a patch is
entered only from a frame where part of the image is still plain floor or tape; a frame where
the tape is seen everywhere is never a patch. Pure numpy; :class:`PatchDetector` holds the
little state (each strip's floor share, whether a patch was entered).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:  # only a type: the band's rows are all the detector reads
    from perception.config import Band

#: Strips the image is cut into, and the pixel step of the subsampled image they are read from.
STRIPS = 16
STEP = 4
#: Tape: a dip at least this share of the floor-to-tape contrast (relative to the strip's level).
TAPE_SHARE = 0.5
#: Without a tape reference yet: a dip of this relative depth is tape.
DEFAULT_TAPE_CONTRAST = 0.35
#: The widest tape, as a share of the image width (the dip's surroundings are looked for this far).
MAX_TAPE_WIDTH = 0.5
#: A strip departs from the floor when its mean is this far from it (share of the floor-tape contrast).
DEPART = 0.08
#: The colour band is on a patch when at least this share of its strips is patch-like.
BAND_SHARE = 0.5
#: Rate at which each strip's floor share is followed on plain floor frames.
SHARE_RATE = 0.05
#: On a patch, a strip is still on it only while it departs at least this share of the patch's own
#: departure: the least of the band's (median) departures on the first LEVEL_FRAMES frames the whole view
#: was on the patch (the least: a flickering light makes it alternate, 0.17 and 0.5 on a pale patch; the
#: first: as the patch leaves the view the band's departure falls to the floor's). Bare floor with no
#: tape in view departs a little from the floor followed before the patch (drift, texture, vignetting
#: off the tape's line) and hides no tape, but departs far less than the patch did (0.2 after 1.5).
END_SHARE = 0.25
#: On the calibration lap, this many frames in a row below BAND_SHARE with the tape still hidden in the band
#: are held on the patch: a pale patch under mains flicker departs less than DEPART every other frame (its
#: blue 10 RGB units from the floor, flicker 10%), and one such frame ended the patch, which the whole view on
#: it could then not enter again (held-out drawing 910060 and random lab 900509: the lap lost the line). Not
#: in runs: there the calibrated classifier reads the pale colour itself, and holding moved random lab
#: 900533's office 4 a lap later.
HOLD_FRAMES = 1
LEVEL_FRAMES = 4
#: Grey weights (Rec. 601).
LUMA = np.array([0.299, 0.587, 0.114])
_LUMA32 = LUMA.astype(np.float32)


@dataclass(frozen=True)
class StripView:
    """What each strip (top to bottom) shows: the pure per-frame evidence."""

    mean: np.ndarray  # (S, 3) strip colour with the tape bridged
    tape: np.ndarray  # (S,) bool: a tape dip is in view
    departure: np.ndarray  # (S,) distance from the strip's floor, floor-tape contrast units (NaN: no reference)

    @property
    def patch_like(self) -> np.ndarray:
        return ~self.tape & (self.departure >= DEPART)

    @property
    def plain(self) -> np.ndarray:
        """Floor with the tape in view, not departing."""
        return self.tape & ~(self.departure >= DEPART)


@dataclass(frozen=True)
class PatchReading:
    """The detector's verdict on one frame."""

    patch: bool  # the colour band is on a patch
    band_share: float  # share of the colour band's strips that are patch-like
    in_view: bool  # some strip is patch-like (a patch entering or leaving, or the band on one)
    step: bool  # every strip departs with the tape in view: the light changed, no patch
    strips: StripView | None = None
    covered: bool = False  # on a patch that covers the band and a strip beyond it on both sides: no edge in the band


def strip_profiles(image: np.ndarray, strips: int = STRIPS, step: int = STEP) -> np.ndarray:
    """(S, W', 3) mean colour of each strip's columns, on the image subsampled by ``step``.

    The float32 mean over a strip's ``k`` rows of uint8 values depends only on their integer sum
    (every partial sum is an integer below 2**24, so exact in float32): the sums are taken in
    integers and looked up in :func:`_strip_means`, a table of what ``mean(axis=1)`` of the float32
    subsample returns for each sum, bit for bit, at a fraction of the cost.
    """
    if image.dtype != np.uint8:
        small = image[::step, ::step].astype(np.float32)
        rows = small.shape[0] - small.shape[0] % strips
        return small[:rows].reshape(strips, rows // strips, small.shape[1], 3).mean(axis=1)
    h, w = image.shape[:2]
    rows = -(-h // step)
    rows -= rows % strips
    k = rows // strips
    # whole rows summed (contiguous, fast), then every step-th column: the subsample's sums
    lines = image[:rows * step:step].reshape(strips, k, w * 3)
    sums = lines.sum(axis=1, dtype=np.uint16 if 255 * k < 1 << 16 else np.uint32).reshape(strips, w, 3)[:, ::step]
    return np.take(_strip_means(k), sums)


_MEAN_TABLES: dict[int, np.ndarray] = {}


def _strip_means(k: int) -> np.ndarray:
    """(255 k + 1,) float32: numpy's float32 mean of ``k`` uint8 values, by their sum."""
    table = _MEAN_TABLES.get(k)
    if table is None:
        total = np.arange(255 * k + 1)
        values = np.empty((k, total.size), np.float32)  # k values per column that add up to its sum
        base, extra = np.divmod(total, k)
        for j in range(k):
            values[j] = base + (j < extra)
        table = _MEAN_TABLES[k] = values[None, :, :, None].mean(axis=1)[0, :, 0]
    return table


def tape_dips(grey: np.ndarray, max_width: int) -> np.ndarray:
    """(S, W) depth of each column below the brightest column within ``max_width`` on *both* sides."""
    k = max(1, int(max_width))
    left = cv2.dilate(grey, np.ones((1, k + 1), np.uint8), anchor=(k, 0), borderType=cv2.BORDER_CONSTANT,
                      borderValue=-1.0)
    right = cv2.dilate(grey, np.ones((1, k + 1), np.uint8), anchor=(0, 0), borderType=cv2.BORDER_CONSTANT,
                       borderValue=-1.0)
    return np.minimum(left, right) - grey


_RAMPS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _ramp(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``t = np.linspace(0, 1, n)[:, None]`` and ``1 - t``, made once per length."""
    ramp = _RAMPS.get(n)
    if ramp is None:
        t = np.linspace(0.0, 1.0, n)[:, None]
        ramp = _RAMPS[n] = (t, 1 - t)
        for a in ramp:
            a.flags.writeable = False
    return ramp


def view_strips(image: np.ndarray, floor: np.ndarray, tape: np.ndarray, shares: np.ndarray | None) -> StripView:
    """Per strip: tape in view, colour with the tape bridged, departure from that strip's floor.

    ``floor`` and ``tape`` are the colours followed now (NaN before the first reading);
    ``shares`` (S, 3) each strip's floor relative to ``floor`` (None before it is known).
    """
    prof = strip_profiles(image)
    s, w, _ = prof.shape
    grey = cv2.blur(np.ascontiguousarray(prof @ _LUMA32), (3, 1))
    dips = tape_dips(grey, int(MAX_TAPE_WIDTH * w))
    known = all(math.isfinite(v) for v in (*floor.tolist(), *tape.tolist()))
    contrast = DEFAULT_TAPE_CONTRAST
    if known:
        fg, tg = float(floor @ LUMA), float(tape @ LUMA)
        contrast = max(0.1, (fg - tg) / max(fg, 1.0))
    peak = np.argmax(dips, axis=1)
    depth = dips[np.arange(s), peak]
    level = grey[np.arange(s), peak] + depth
    seen = depth >= TAPE_SHARE * contrast * np.maximum(level, 1.0)
    # the tape's columns in each strip that shows it, bridged by a straight line between its sides
    inside = dips >= (0.25 * depth)[:, None]
    first = np.argmax(inside, axis=1).tolist()
    last = (w - 1 - np.argmax(inside[:, ::-1], axis=1)).tolist()
    bridged = prof
    for i in np.flatnonzero(seen).tolist():
        a, b = max(0, first[i] - 1), min(w - 1, last[i] + 1)
        if a > 0 or b < w - 1:  # some columns are left outside the tape
            if bridged is prof:
                bridged = prof.copy()
            t, one_minus_t = _ramp(b - a + 1)
            bridged[i, a:b + 1] = one_minus_t * prof[i, a] + t * prof[i, b]
    # each strip's mean over its columns, added column after column as prof[i].mean(axis=0) does
    means = np.ascontiguousarray(bridged.transpose(1, 0, 2)).mean(axis=0).astype(np.float64)
    departure = np.full(s, np.nan)
    if known and shares is not None:
        span = max(float((floor - tape) @ LUMA), 8.0)
        departure = np.linalg.norm(means - shares * floor, axis=1) / span
    return StripView(means, seen, departure)


class PatchDetector:
    """The per-frame patch decision over the floor and tape a :class:`~perception.normalise.Background` follows."""

    def __init__(self, background: object, band: Band, *, hold_frames: int = 0) -> None:
        self.background = background  # anything with .floor and .line (raw RGB, NaN until read)
        self.band = band
        self.hold_frames = hold_frames  # the calibration lap's HOLD_FRAMES; a run's classifier knows its pale colours
        self.shares: np.ndarray | None = None  # (S, 3): each strip's floor / the band's floor
        self.active = False  # a patch was entered and the band is still on it
        self._held = 0  # frames in a row below the band share but held on the patch
        self.level: float | None = None  # on a patch: the band's departure on it (floor-tape contrast units)
        self._levels: list[float] = []  # the band's departure on the first frames all on the patch
        self.last: PatchReading | None = None
        self._bands: dict[tuple[int, tuple[float, float]], tuple[np.ndarray, int, slice]] = {}

    def band_strips(self, strips: int = STRIPS) -> np.ndarray:
        """(S,) bool: the strips whose middle lies in the colour band."""
        return self._band(strips)[0]

    def _band(self, strips: int) -> tuple[np.ndarray, int, slice]:
        """The band's strips, how many, and the strips from one above it to one below (made once per size)."""
        key = (strips, tuple(self.band.rows))
        made = self._bands.get(key)
        if made is None:
            inside = self._band_strips(strips)
            inside.flags.writeable = False
            where = np.flatnonzero(inside)
            made = self._bands[key] = (inside, int(where.size), slice(max(0, int(where[0]) - 1), int(where[-1]) + 2))
        return made

    def _band_strips(self, strips: int) -> np.ndarray:
        centres = (np.arange(strips) + 0.5) / strips
        top, bottom = sorted(self.band.rows)
        inside = (centres >= top) & (centres < bottom)
        if not inside.any():
            inside[int(np.argmin(np.abs(centres - (top + bottom) / 2)))] = True
        return inside

    def observe(self, image: np.ndarray) -> PatchReading:
        floor = np.asarray(self.background.floor, dtype=np.float64)
        tape = np.asarray(self.background.line, dtype=np.float64)
        view = view_strips(image, floor, tape, self.shares)
        like = plain = view.patch_like
        band, in_band, around_band = self._band(len(like))
        if self.active and self.level is not None:
            like = like & (view.departure >= END_SHARE * self.level)  # far less than the patch: off it
        share = int(np.count_nonzero(like & band)) / in_band  # like[band].mean(), the same float
        step = bool((view.departure >= DEPART).all() and view.tape.all())
        held = False
        if share < BAND_SHARE:
            # below the share with the tape still hidden in the band: not yet the patch's end (HOLD_FRAMES)
            held = self.active and self._held < self.hold_frames and not bool(view.tape[band].any())
            self.active = held
        elif not self.active and not like.all():
            self.active = True  # entered: part of the view is still not patch (a light step changes it all)
        self._held = self._held + 1 if held else 0
        if not self.active:
            self._levels.clear()
        elif plain.all() and len(self._levels) < LEVEL_FRAMES:  # the whole view on the patch
            self._levels.append(float(np.median(view.departure[band])))
        self.level = min(self._levels) if len(self._levels) == LEVEL_FRAMES else None
        around = like[around_band]
        self.last = PatchReading(self.active, share, bool(like.any()) or held, step, view,
                                 covered=self.active and bool(around.all()))
        return self.last

    def learn_floor(self) -> None:
        """The last frame showed no patch: follow each strip's share of the floor (where it shows tape)."""
        view = self.last.strips if self.last is not None else None
        floor = np.asarray(self.background.floor, dtype=np.float64)
        if view is None or not np.all(np.isfinite(floor)):
            return
        seen = view.tape & ~(view.departure >= DEPART) if self.shares is not None else view.tape
        if not seen.any():
            return
        shares = view.mean / np.maximum(floor, 1.0)
        if self.shares is None:
            self.shares = np.where(seen[:, None], shares, shares[seen].mean(axis=0))
        else:
            self.shares[seen] += SHARE_RATE * (shares[seen] - self.shares[seen])
