"""The calibrated colour classifier: per-class Gaussians in the floor/line-normalised space.

Each reading is first normalised against the floor and line the camera sees now
(:mod:`perception.normalise`), so light level, colour cast and glare drop out. Then it is
explained by the nearest of:

- a patch class c (its calibrated mean);
- an *edge* of c: any mixture of c, floor and tape (the triangle spanned by the three),
  which is what the band mean reads while it straddles the patch's edge;
- background: floor and tape only (grey, also somewhat brighter or darker than followed).

A reading becomes colour c only if c (or an edge of c) explains it best, the pure class is
within the reject ``gate`` of c's own Gaussian (Mahalanobis distance), and the best
explanation that does *not* involve c is at least ``margin`` farther away. So an edge
mixture is either c or "nothing", never a confident wrong colour, and a reading that fits no
class ("unknown": a stain, a shadow, light the calibration never saw) is "nothing".

Distances for the decision are in one pooled metric (Mahalanobis with the classes' mean
covariance), so explanations are comparable; the gate uses each class's own covariance.
Pure numpy, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missions.schema import ColourReading, LineDetector
from perception.colour import NOTHING, Classification
from perception.fit import CalibrationFit
from perception.line import LineObservation
from perception.normalise import GREY_RANGE, Background, presence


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
    and patches a run meets vary more than one lap shows. ``gate`` and ``margin`` are in
    units of that metric (standard deviations). ``read_share`` is the share of patch-like
    frames the classifier read as a colour on the lap (the run's fit is judged against it).
    """

    classes: dict[str, ClassModel]
    floor_rgb: np.ndarray
    line_rgb: np.ndarray
    spread: float
    gate: float
    margin: float
    read_share: float = 1.0


@dataclass(frozen=True)
class CalibratedClassification(Classification):
    """A decision with what the fit monitor needs: patch-likeness and the class fit."""

    presence: float = 0.0  # distance from floor/tape, normalised units (light-independent)
    fit_distance: float = float("nan")  # own-class Mahalanobis distance of the nearest class
    fits: bool = False  # within the gate of some class


class ColourDecider:
    """The decision rule on normalised readings (no tracking state)."""

    def __init__(self, model: ColourModel, *, gate: float | None = None, margin: float | None = None) -> None:
        self.model = model
        self.names = list(model.classes)
        self.gate = float(model.gate if gate is None else gate)
        self.margin = float(model.margin if margin is None else margin)
        extra = model.spread**2 * np.eye(3)
        covs = [c.cov + extra for c in model.classes.values()]
        self._own_inv = [np.linalg.inv(c) for c in covs]
        pooled = np.mean(covs, axis=0)
        vals, vecs = np.linalg.eigh(pooled)
        self.whiten = vecs @ np.diag(1.0 / np.sqrt(vals)) @ vecs.T
        self._means = np.array([c.mean for c in model.classes.values()])
        self._w_means = self._means @ self.whiten.T
        self._w_floor = self.whiten @ np.ones(3)
        self._w_line = np.zeros(3)
        self._w_grey = (self.whiten @ np.full(3, GREY_RANGE[0]), self.whiten @ np.full(3, GREY_RANGE[1]))

    def own_distance(self, y: np.ndarray, i: int) -> float:
        d = y - self._means[i]
        return float(np.sqrt(max(d @ self._own_inv[i] @ d, 0.0)))

    def decide(self, y: np.ndarray) -> CalibratedClassification:
        y = np.asarray(y, dtype=np.float64)
        w = self.whiten @ y
        pure = np.linalg.norm(self._w_means - w, axis=1)
        edge = np.array([_triangle_distance(w, m, self._w_floor, self._w_line) for m in self._w_means])
        background = _segment_distance(w, *self._w_grey)
        patchiness = presence(y)
        nearest_class = int(np.argmin(pure))
        fit = self.own_distance(y, nearest_class)
        owner = int(np.argmin(edge))
        if not edge[owner] < background - 1e-9:  # floor and tape alone explain it as well
            return CalibratedClassification(NOTHING, fit, float(edge[owner]), NOTHING, patchiness, fit,
                                            fit <= self.gate)
        own = self.own_distance(y, owner)
        others = np.delete(edge, owner)
        alternative = min(background, float(others.min())) if others.size else background
        name = self.names[owner]
        ok = own <= self.gate and alternative - pure[owner] >= self.margin
        return CalibratedClassification(name if ok else NOTHING, own, alternative, name, patchiness, fit,
                                        fit <= self.gate)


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
        self.last: CalibratedClassification | None = None
        self._unadapted = False  # classified since the last adapt() without adapting

    def classify_detail(self, rgb: np.ndarray) -> CalibratedClassification:
        if self._unadapted:
            self.background.interrupt()  # the previous frame was not background
        self._unadapted = True
        self.last = self.decider.decide(self.background.normalise(rgb))
        return self.last

    def classify(self, rgb: np.ndarray) -> str:
        return self.classify_detail(rgb).colour

    def adapt(self, image: np.ndarray, reading: ColourReading, line_cfg: LineDetector, line: LineObservation) -> None:
        """A frame with no patch in view: follow the floor and tape colours."""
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
