"""The calibrated colour classifier: per-class Gaussians in the floor/line-normalised space.

Each reading is first normalised against the floor and line the camera sees now
(:mod:`perception.normalise`), so light level, colour cast and glare drop out. A reading
becomes colour c only if

1. it is within the reject ``gate`` of c's Gaussian (Mahalanobis distance), and
2. in c's own metric, pure c explains it at least ``margin`` better than anything that does
   not involve c: background (floor and tape: grey, also somewhat brighter or darker than
   followed) and the *edges* of every other colour q (any mixture of q with the floor as the
   band sees it, tape included: what the band mean reads while it straddles q's edge; none
   when the patch detector sees the patch over the band and beyond it).

So an edge mixture is either its own colour or "nothing", never a confident wrong colour,
and a reading that fits no colour ("unknown": a stain, a shadow, light the calibration never
saw) is "nothing". Each colour's Gaussian also allows a brightness change along its own
brightness direction: the model's small allowance (exposure drift since the floor was last
seen) plus the frame-to-frame flicker the floor shows now (:class:`FlickerMeter`): on a patch
no floor is in view, so such changes are not normalised away. Pure numpy, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.colour import NOTHING, Classification
from perception.config import ColourReading, LineDetector
from perception.fit import CalibrationFit
from perception.line import LineObservation
from perception.normalise import GREY_RANGE, MIN_SPAN, Background, presence


@dataclass(frozen=True)
class ClassModel:
    """One colour as calibrated: mean and covariance of its normalised readings."""

    mean: np.ndarray  # (3,)
    cov: np.ndarray  # (3, 3) sample covariance on the lap (before the spread is added)
    samples: int
    episodes: int


@dataclass(frozen=True)
class ColourModel:
    """Everything the classifier needs from a calibration file.

    ``spread`` (normalised units) is added to every class's standard deviation: the light
    and patches a run meets vary more than one lap shows; ``brightness`` is the relative
    frame-to-frame brightness change allowed on a patch. ``gate`` and ``margin`` are in
    standard deviations of each class's Gaussian. ``read_share`` is the share of patch-like
    frames the classifier read as a colour on the lap (the run's fit is judged against it).
    """

    classes: dict[str, ClassModel]
    floor_rgb: np.ndarray
    line_rgb: np.ndarray
    spread: float
    gate: float
    margin: float
    read_share: float = 1.0
    brightness: float = 0.06


@dataclass(frozen=True)
class CalibratedClassification(Classification):
    """A decision with what the fit monitor needs: patch-likeness and the class fit."""

    presence: float = 0.0  # distance from floor/tape, normalised units (light-independent)
    fit_distance: float = float("nan")  # own-class Mahalanobis distance of the nearest class
    fits: bool = False  # within the gate of some class


#: Frame-to-frame brightness changes are followed on clean floor frames at this rate (per frame).
FLICKER_RATE = 0.1
#: A patch's brightness is allowed to differ from what the floor followed before it predicts by
#: the model's ``brightness`` (slow exposure and light drift, always) plus what the floor shows
#: now from frame to frame (mains flicker beating with the frame rate): the latter rounded up to
#: this step, so the decider's metrics are computed for a few levels only.
FLICKER_STEP = 0.005
#: The flicker allowance never exceeds this (relative): beyond it nothing pale can be read anyway.
MAX_FLICKER = 0.15
#: Between the patch's edge and the band's far side the band reads the patch mixed with the floor
#: as the band sees it: floor with the tape in it, which darkens the band's plain reading by the
#: tape's share of the band (at most this, a wide tape under a narrow view).
MAX_BAND_TAPE_SHARE = 0.5


class FlickerMeter:
    """How much the picture's brightness jumps from frame to frame now, measured on clean floor frames.

    Mains flicker under fluorescent tubes beats with the frame rate, so consecutive frames differ
    in brightness by up to twice the flicker's amplitude; on a patch no floor is in view to
    normalise that away. The meter follows the mean square of the relative change of the colour
    band's plain reading between consecutive clean frames (no patch anywhere in view); the
    allowance is its frame-to-frame standard deviation over sqrt(2), the brightness's own.
    Pure: readings in, an allowance out. The calibration lap and the runs use the same meter.
    """

    def __init__(self, rate: float = FLICKER_RATE) -> None:
        self.rate = float(rate)
        self.mean_square = 0.0
        self.readings = 0
        self.plain = 1.0  # the band's clean reading, normalised grey (floor 1, less the tape's share)
        self._plain_readings = 0
        self._previous: float | None = None

    def observe(self, rgb: np.ndarray, y: np.ndarray | None = None) -> None:
        """A clean floor frame's colour band reading (raw RGB; ``y`` normalised, if known)."""
        if y is not None and np.all(np.isfinite(y)):
            g = min(1.0, max(1.0 - MAX_BAND_TAPE_SHARE, float(np.mean(y))))
            self.plain = g if self._plain_readings == 0 else self.plain + self.rate * (g - self.plain)
            self._plain_readings += 1
        level = float(np.mean(rgb))
        if self._previous is not None and self._previous > 1.0 and level > 1.0:
            change = (level / self._previous - 1.0) ** 2
            if self.readings == 0:
                self.mean_square = change
            else:
                self.mean_square += self.rate * (change - self.mean_square)
            self.readings += 1
        self._previous = level

    def interrupt(self) -> None:
        """A frame that was not clean floor: the next clean one has no predecessor to compare with."""
        self._previous = None

    @property
    def flicker(self) -> float:
        """The brightness's frame-to-frame standard deviation (relative), rounded up to FLICKER_STEP."""
        sd = min(MAX_FLICKER, math.sqrt(max(self.mean_square, 0.0) / 2.0))
        return math.ceil(sd / FLICKER_STEP - 1e-9) * FLICKER_STEP


class ColourDecider:
    """The decision rule on normalised readings (no tracking state)."""

    def __init__(self, model: ColourModel, *, gate: float | None = None, margin: float | None = None) -> None:
        self.model = model
        self.names = list(model.classes)
        self.gate = float(model.gate if gate is None else gate)
        self.margin = float(model.margin if margin is None else margin)
        means = np.array([c.mean for c in model.classes.values()]).reshape(-1, 3)
        # a patch reading x scaled by (1 + e) moves by e * x / (floor - line) = e * (y + line / (floor - line))
        tape = np.asarray(model.line_rgb, dtype=np.float64)
        lam = tape / np.maximum(np.asarray(model.floor_rgb, dtype=np.float64) - tape, MIN_SPAN)
        self._lam = np.where(np.isfinite(lam), lam, 0.0)
        self._means = means
        self._metrics: dict[float, tuple[np.ndarray, ...]] = {}
        self._zero = np.zeros(3)
        self._use(0.0)

    def _use(self, flicker: float) -> None:
        """Every class's metric with ``flicker`` (relative brightness sd) on top of the model's allowance."""
        key = round(float(flicker), 6)
        if key not in self._metrics:
            model, means = self.model, self._means
            brightness2 = model.brightness**2 + key**2
            whitens = []
            for c, m in zip(model.classes.values(), means):
                d = m + self._lam
                cov = c.cov + model.spread**2 * np.eye(3) + brightness2 * np.outer(d, d)
                vals, vecs = np.linalg.eigh((cov + cov.T) / 2.0)
                whitens.append(vecs @ np.diag(1.0 / np.sqrt(np.maximum(vals, 1e-12))) @ vecs.T)
            whiten = np.array(whitens).reshape(-1, 3, 3)  # (K, 3, 3): y -> class k's standard units
            # every class's metric applied to every mean, the floor, the band's darkest plain reading
            # and the grey line's ends
            self._metrics[key] = (whiten, np.einsum("kij,qj->kqi", whiten, means), whiten @ np.ones(3),
                                  whiten @ np.full(3, 1.0 - MAX_BAND_TAPE_SHARE),
                                  whiten @ np.full(3, GREY_RANGE[0]), whiten @ np.full(3, GREY_RANGE[1]))
        (self._whiten, self._w_means, self._w_floor, self._w_band, self._w_dark,
         self._w_bright) = self._metrics[key]

    def own_distances(self, y: np.ndarray) -> np.ndarray:
        """Mahalanobis distance of ``y`` to every class, in that class's metric."""
        return np.linalg.norm(np.einsum("kij,kj->ki", self._whiten, y - self._means), axis=1)

    def own_distance(self, y: np.ndarray, i: int) -> float:
        return float(np.linalg.norm(self._whiten[i] @ (np.asarray(y, dtype=np.float64) - self._means[i])))

    def alternative(self, y: np.ndarray, k: int, *, on_patch: bool = False, covered: bool = False,
                    plain: float = 1.0 - MAX_BAND_TAPE_SHARE) -> float:
        """In class k's metric: the distance to the nearest explanation without k.

        ``on_patch``: the patch detector saw a patch, so grey brighter than the floor or darker
        than the tape is no explanation (a pale near-grey patch); floor-tape mixtures still are.
        Another colour q explains the reading by itself or, while the band straddles q's edge, as
        q mixed with what the band reads off the patch: floor with the tape in it (``plain``,
        normalised grey, the band's clean reading now). ``covered``: the patch detector saw the
        patch over the band and beyond it, so no edge is in the band and only q itself counts.
        """
        w = self._whiten[k] @ y
        if covered:  # the band is all patch: neither floor nor tape is in it
            best = float("inf")
        elif on_patch:
            best = _segment_distance(w, self._zero, self._w_floor[k])
        else:
            best = _segment_distance(w, self._w_dark[k], self._w_bright[k])
        for q in range(len(self.names)):
            if q != k:
                if covered:  # the band is all patch: no edge in it, only the other colour itself
                    best = min(best, float(np.linalg.norm(w - self._w_means[k, q])))
                else:
                    best = min(best, _triangle_distance(w, self._w_means[k, q], self._w_floor[k],
                                                        plain * self._w_floor[k]))
        return best

    def decide(self, y: np.ndarray, *, on_patch: bool | None = None, flicker: float = 0.0, covered: bool = False,
               plain: float = 1.0 - MAX_BAND_TAPE_SHARE) -> CalibratedClassification:
        """The colour of normalised reading ``y``. ``on_patch``: the patch detector's verdict
        (False: nothing, whatever the reading; None: no detector, judge by the reading alone);
        ``flicker``: the frame-to-frame brightness change the floor shows now (:class:`FlickerMeter`);
        ``covered`` and ``plain``: see :meth:`alternative`."""
        self._use(flicker)
        y = np.asarray(y, dtype=np.float64)
        own = self.own_distances(y)
        patchiness = presence(y)
        if on_patch is False:
            nearest = int(np.argmin(own))
            return CalibratedClassification(NOTHING, float(own[nearest]), float("nan"), self.names[nearest],
                                            patchiness, float(own[nearest]), False)
        nearest = int(np.argmin(own))
        fit = float(own[nearest])
        alt = float("nan")
        for k in np.argsort(own):
            if own[k] > self.gate:
                break
            alt = self.alternative(y, int(k), on_patch=bool(on_patch), covered=bool(on_patch) and covered,
                                   plain=plain)
            if alt - own[k] >= self.margin:
                return CalibratedClassification(self.names[k], float(own[k]), alt, self.names[k], patchiness,
                                                fit, True)
        return CalibratedClassification(NOTHING, fit, alt, self.names[nearest], patchiness, fit, fit <= self.gate)


class CalibratedClassifier:
    """:class:`ColourDecider` on readings normalised by the floor and line seen now.

    ``adapt`` follows the light between patches; ``fit`` watches whether the run's
    readings still fit the calibration.
    """

    def __init__(self, model: ColourModel, *, rate: float = 0.05, track: bool = True,
                 gate: float | None = None, margin: float | None = None, source: str = "") -> None:
        self.decider = ColourDecider(model, gate=gate, margin=margin)
        self.background = Background(model.floor_rgb, model.line_rgb, rate, track=track)
        self.fit = CalibrationFit(model.read_share, self.background, source=source)
        self.flicker = FlickerMeter()
        self.last: CalibratedClassification | None = None
        self._unadapted = False  # classified since the last adapt() without adapting
        self._rgb: np.ndarray | None = None  # the last reading classified
        self._covered = False  # the last frame classified was deep on a patch (covered)

    def classify_detail(self, rgb: np.ndarray, *, on_patch: bool | None = None,
                        covered: bool = False) -> CalibratedClassification:
        """``on_patch``: the patch detector's verdict (:mod:`perception.patches`), None without one;
        ``covered``: the detector saw the patch over the whole band and beyond (no edge in it)."""
        if self._unadapted:
            self.background.interrupt()  # the previous frame was not background
            self.flicker.interrupt()
        rgb = np.asarray(rgb, dtype=np.float64)
        pair = covered and self._unadapted and self._covered and self._rgb is not None
        self._unadapted, self._covered = True, covered
        previous, self._rgb = self._rgb, rgb
        self.last = self._decide(rgb, on_patch, covered)
        if pair and self.last.colour == NOTHING:
            # Deep on a patch, a frame that names nothing is read again as its mean with the last one:
            # mains flicker beating with the frame rate makes consecutive frames alternate in brightness,
            # and a pale patch normalised against the floor swings by ~3x that, every other frame
            # between two colours (random labs 6, 60, 80); the pair's mean does not swing.
            both = self._decide((rgb + previous) / 2.0, on_patch, covered)  # type: ignore[operator]
            if both.colour != NOTHING:
                self.last = both
        return self.last

    def _decide(self, rgb: np.ndarray, on_patch: bool | None, covered: bool) -> CalibratedClassification:
        return self.decider.decide(self.background.normalise(rgb), on_patch=on_patch, flicker=self.flicker.flicker,
                                   covered=covered, plain=self.flicker.plain)

    def classify(self, rgb: np.ndarray, *, on_patch: bool | None = None, covered: bool = False) -> str:
        return self.classify_detail(rgb, on_patch=on_patch, covered=covered).colour

    def adapt(self, image: np.ndarray, reading: ColourReading, line_cfg: LineDetector, line: LineObservation) -> None:
        """A frame with no patch in view: follow the floor and tape colours."""
        if self._unadapted and self._rgb is not None:
            self.flicker.observe(self._rgb, self.background.normalise(self._rgb))  # this frame's reading: clean floor
        else:
            self.flicker.interrupt()
        self._unadapted = False
        self.background.observe(image, reading, line_cfg, line)

    def observe_floor(self, rgb: np.ndarray | None) -> None:
        if rgb is not None:
            self.background.observe_floor(rgb)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.linalg.norm(p - (a + t * ab)))


def _triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance from p to the triangle abc (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = float(ab @ ap), float(ac @ ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return float(np.linalg.norm(ap))
    bp = p - b
    d3, d4 = float(ab @ bp), float(ac @ bp)
    if d3 >= 0.0 and d4 <= d3:
        return float(np.linalg.norm(bp))
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return float(np.linalg.norm(p - (a + d1 / (d1 - d3) * ab)))
    cp = p - c
    d5, d6 = float(ab @ cp), float(ac @ cp)
    if d6 >= 0.0 and d5 <= d6:
        return float(np.linalg.norm(cp))
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return float(np.linalg.norm(p - (a + d2 / (d2 - d6) * ac)))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return float(np.linalg.norm(p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))))
    total = va + vb + vc
    if total <= 0.0:  # degenerate (the colour lies on the floor-tape line): nearest edge
        return min(_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, a, c))
    v, w = vb / total, vc / total
    return float(np.linalg.norm(p - (a + ab * v + ac * w)))
