"""Odometry in the Bayes filter: the distance driven between patch readings, against a spacing map.

Colours alone cannot tell a missed patch from a misread one, nor a stain from an office: on
lab.yaml's map, office 2 missed in the first lap makes green, orange, yellow, blue read exactly
like offices 5 to 8. The distance driven since the last accepted reading can: with the along-loop
distance from each office to the next (the spacing map), a reading ``d`` metres on is

- office x + k, for each offset k of the state model, with likelihood N(d; S_k(x), sigma(S_k(x))),
  S_k(x) the distance from office x to office x + k (0 for k = 0, negative backwards) and
  sigma(s) = sqrt(floor^2 + (fraction * s)^2) the odometry error (wheel slip, where on the patch
  the reading was taken, the axle cutting corners the camera follows);
- or not an office at all (a stain, a reflection) anywhere between office x and the next, with
  prior ``not_an_office_prior``, a uniform density 1 / S_1(x) over that gap and a colour read as
  any office colour is on average.

A reading whose posterior says "not an office" is not used: the belief and the distance origin
stay where the last office left them, so the next patch is measured from that office. A missed
patch is predicted (d fits k = 2), not misread. Where the spacing is uneven, the distance also
says which gap was driven, so the belief sharpens in fewer readings than colours alone allow.

Pure numpy, no I/O, no clock. :class:`Odometer` integrates the wheel odometry the HAL gives
(x, y, heading) into a signed distance along the way the robot faces.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: Odometry is integrated at the run log's precision (pose rounded to 5 decimals), so a replay of
#: the log integrates exactly the numbers the run did.
ODOMETRY_DIGITS = 5
#: No hypothesis within this many standard deviations: the distance says nothing usable (the robot
#: was carried, or the odometry slipped far); the step falls back to colours alone.
MAX_SIGMAS = 5.0


class Odometer:
    """Signed distance driven along the robot's heading, from successive odometry poses.

    Turning in place adds nothing; backing up subtracts. Samples with the stamp of the previous
    one are ignored, so two callers on the same tick count it once.
    """

    def __init__(self) -> None:
        self.distance = 0.0
        self._last: tuple[float, float, float] | None = None
        self._stamp: float | None = None

    def observe(self, x: float, y: float, theta: float, stamp: float) -> float:
        if self._stamp is not None and stamp == self._stamp:
            return self.distance
        pose = (round(x, ODOMETRY_DIGITS), round(y, ODOMETRY_DIGITS), round(theta, ODOMETRY_DIGITS))
        if self._last is not None:
            (x0, y0, t0), (x1, y1, t1) = self._last, pose
            heading = t0 + 0.5 * math.remainder(t1 - t0, 2 * math.pi)
            self.distance += (x1 - x0) * math.cos(heading) + (y1 - y0) * math.sin(heading)
        self._last, self._stamp = pose, stamp
        return self.distance


@dataclass(frozen=True)
class DistanceStep:
    """What the distance said about one reading."""

    distance: float
    informative: bool  # some hypothesis (an office offset, or not an office) fits it
    not_an_office: float  # posterior probability that the reading was not an office
    passed: dict[int, float]  # posterior p(k offices on since the last accepted reading | office)
    #: How much of the belief the distance fits: the belief on offices from which some offset k of the
    #: state model (a skip included) lies within ``fit_sigmas`` standard deviations of it. 1 when it fits
    #: wherever the belief is, near 0 when it fits nowhere the belief is (the mismatch test's counterpart
    #: for the distance: a confident belief that drove a gap it says is not there, as after a teleport).
    #: A count, not a density: the few per cent the belief keeps everywhere (``uniform_mix``) stay a few
    #: per cent, and a patch entered a little off (2-3 sigmas) still fits.
    agreement: float = 1.0
    #: p(distance, reading | belief), up to a constant: how well the belief explains this reading at this
    #: distance, office or stain (0 when nothing fits). Two beliefs' evidences for the same reading compare.
    evidence: float = 0.0


def spacing_from_lap(patch_starts_m: Sequence[float], n_offices: int, first_office: int) -> list[float] | None:
    """The spacing map from a calibration lap: the odometer where each patch began, in the order met,
    from ``first_office`` once round and onto it again (``n_offices + 1`` patches). Patch start to patch
    start is what the runs measure too: a reading is taken a fixed way into its patch. None if the
    lap met another number of patches, or the distances do not grow (the odometry was not running)."""
    d = np.asarray(patch_starts_m, dtype=float)
    if len(d) != n_offices + 1 or not np.all(np.isfinite(d)):
        return None
    gaps = np.diff(d)
    if not np.all(gaps > 0):
        return None
    spacing = [0.0] * n_offices
    for i, gap in enumerate(gaps):
        spacing[(first_office + i) % n_offices] = round(float(gap), 4)
    return spacing


class SpacingModel:
    """The spacing map and the odometry error model of :func:`distance_step`."""

    def __init__(self, spacing_m: Sequence[float], *, sigma_floor_m: float, sigma_fraction: float,
                 not_an_office_prior: float) -> None:
        s = np.asarray(spacing_m, dtype=float)
        if s.ndim != 1 or len(s) < 1 or not np.all(np.isfinite(s)) or not np.all(s > 0):
            raise ValueError(f"spacing must be positive distances, one per office, got {list(spacing_m)}")
        self.spacing = s
        self.n = len(s)
        self.loop_m = float(s.sum())
        self.sigma_floor_m = float(sigma_floor_m)
        self.sigma_fraction = float(sigma_fraction)
        self.not_an_office_prior = float(not_an_office_prior)
        self._cum = np.concatenate([[0.0], np.cumsum(s)])
        self._offsets: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def ahead(self, k: int) -> np.ndarray:
        """S_k(x) for every office x: the signed along-loop distance from office x to office x + k."""
        x = np.arange(self.n)
        return self._at(x + k) - self._at(x)

    def offset(self, k: int, extra_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(S_k, its sigma, (x - k) mod N: ``v[source]`` is ``np.roll(v, k)``) for :func:`distance_step`,
        made once per k when there is no extra error (read-only): every reading weighs the same few offsets,
        the direction test 20 times over."""
        made = self._offsets.get(k) if extra_m == 0.0 else None
        if made is None:
            mean = self.ahead(k)
            made = (mean, self.sigma(np.abs(mean), extra_m), (np.arange(self.n) - k) % self.n)
            for a in made:
                a.flags.writeable = False
            if extra_m == 0.0:
                self._offsets[k] = made
        return made

    def _at(self, i: np.ndarray) -> np.ndarray:
        laps, r = np.divmod(i, self.n)
        return laps * self.loop_m + self._cum[r]

    def sigma(self, mean: np.ndarray, extra_m: float = 0.0) -> np.ndarray:
        return np.sqrt(self.sigma_floor_m ** 2 + (self.sigma_fraction * mean) ** 2 + extra_m ** 2)

    def mirrored(self) -> SpacingModel:
        """The same loop driven the other way round (localization/direction.py): from office x the robot
        drives spacing[x - 1] to office x - 1, so S_k(x) is the distance forward of office x - k to x."""
        return _Mirrored(self)


class _Mirrored(SpacingModel):
    """:meth:`SpacingModel.mirrored`: offsets count the other way, distances driven stay positive."""

    def __init__(self, base: SpacingModel) -> None:
        super().__init__(base.spacing, sigma_floor_m=base.sigma_floor_m, sigma_fraction=base.sigma_fraction,
                         not_an_office_prior=base.not_an_office_prior)
        self.spacing = np.roll(base.spacing, 1)  # the gap from office x to the next one met, x - 1

    def ahead(self, k: int) -> np.ndarray:
        return -super().ahead(k)


def distance_step(belief: np.ndarray, kernel: Mapping[int, float], model: SpacingModel, distance: float,
                  likelihood: np.ndarray, stain_likelihood: float, *, extra_sigma_m: float = 0.0,
                  allow_not_an_office: bool = True, fit_sigmas: float = 3.5) -> tuple[np.ndarray, DistanceStep]:
    """Predict with the state model's kernel and the distance driven; weigh "not an office".

    Returns the predicted belief over the office now read (assuming it is one; not yet
    multiplied by the colour likelihood) and the verdict. ``likelihood`` is p(reading | office)
    per office, ``stain_likelihood`` p(reading | not an office).
    """
    n = len(belief)
    if model.n != n:
        raise ValueError(f"the spacing map has {model.n} offices, the belief {n}")
    out = np.zeros(n)
    fit = 0.0  # how well the best hypothesis fits, exp(-z^2 / 2), anywhere the belief is not zero
    nearest = np.full(n, np.inf)  # per office, |z| of the best-fitting offset
    per_k: dict[int, np.ndarray] = {}
    for k, p in kernel.items():
        if not p:
            continue
        mean, sigma, source = model.offset(int(k), extra_sigma_m)
        z = (distance - mean) / sigma
        shape = np.exp(-0.5 * z * z)
        fit = max(fit, float(np.max(shape * (belief > 0))))
        nearest = np.minimum(nearest, np.abs(z))
        mass = p * belief * shape / (sigma * math.sqrt(2 * math.pi))
        per_k[int(k)] = mass
        out += mass[source]  # np.roll(mass, k)
    office_fits = fit >= math.exp(-0.5 * MAX_SIGMAS ** 2)
    gap = model.spacing
    in_gap = (distance > 0.0) & (distance < gap)
    stain = model.not_an_office_prior * float(np.sum(belief * in_gap / gap)) if allow_not_an_office else 0.0
    stain_fits = stain > 0.0
    if not office_fits and not stain_fits:
        return belief, DistanceStep(distance, False, 0.0, {})
    e_office = (1.0 - model.not_an_office_prior) * float(out @ likelihood)
    e_stain = stain * stain_likelihood
    total = e_office + e_stain
    p_stain = e_stain / total if total > 0 else (1.0 if stain_fits and not office_fits else 0.0)
    weights = {k: float(m.sum()) for k, m in per_k.items()}
    wsum = sum(weights.values())
    passed = {k: w / wsum for k, w in weights.items()} if wsum > 0 else {}
    agreement = float(belief @ (nearest <= fit_sigmas))
    verdict = DistanceStep(distance, True, p_stain, passed, agreement, total)
    if not out.sum() > 0:
        return belief, verdict
    return out / out.sum(), verdict
