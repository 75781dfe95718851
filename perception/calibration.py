"""Fit a colour calibration from one lap: patches found, labelled by the map, modelled, scored.

The input is what the camera read on each frame of a lap (band mean RGB) together with the
floor and tape colours followed at the time. The steps, all pure:

1. normalise every reading against its floor and tape (:mod:`perception.normalise`);
2. patch episodes are the runs of frames far from floor and tape (light-independent);
3. labels come from the map: the patches of a lap come in map order, so the cyclic shift of
   the map that best groups similar patches labels them all; a lap whose patches do not
   group by the map's colours is reported, patch by patch, as not matching the map (a patch
   reading between two colours' patches is the map's colour: drift, within the lap's spread);
4. per-colour Gaussians from the middle of each patch; a reject gate from their spread;
5. the classifier replayed on the lap gives the measurement model p(z | x): the smoothed
   confusion matrix of the runner's double-checked reading (never a zero entry), and the
   detection statistics the patch tracker and double-check depend on.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from perception.calibrated import (
    CalibratedClassification,
    ClassModel,
    ColourDecider,
    ColourModel,
    FlickerMeter,
)
from perception.colour import NOTHING
from perception.normalise import MIN_SPAN, PRESENCE_THRESHOLD, normalise, presence

#: Added to every class's standard deviation (normalised units): runs meet light and wear
#: one lap does not show (5% of the floor-to-tape contrast, about 5 RGB units in the lab).
SPREAD = 0.05
#: The reject gate is at least this many standard deviations (0.25 normalised units, about
#: half the distance between the closest two washed-out lab colours) ...
MIN_GATE = 5.0
#: ... and this much beyond the farthest (99th percentile) reading of the lap's own patches.
GATE_FACTOR = 1.5
#: The best explanation must beat the best one without the chosen colour by this (std devs).
MARGIN = 1.5
#: Frame-to-frame brightness change allowed on a patch (relative): mains flicker and
#: exposure jitter, which the floor followed between patches cannot normalise away.
BRIGHTNESS = 0.02
#: Share of each patch episode, at both ends, left out of the class models (edges).
TRIM = 0.2
#: Episodes shorter than this are specks; gaps up to MAX_GAP frames inside one are bridged.
MIN_EPISODE_FRAMES = 3
MAX_GAP_FRAMES = 2
#: A longer dropout of the patch detector, up to this many frames, is bridged too when every reading in
#: it stays as far from grey as the patch's own: mains flicker beating with the frame rate can hide a
#: pale patch (random lab 69's blue, 10.5 RGB units from the floor) for several frames running while the
#: band still reads the patch, and a patch split in two no longer fits the map ...
MAX_DROPOUT_FRAMES = 6
#: ... as far from grey: at least this share of the median presence of the detected frames on either side
#: (floor between two patches reads at or near 0), over at most this many frames each side.
DROPOUT_PRESENCE = 0.75
DROPOUT_CONTEXT_FRAMES = 15
#: Laplace pseudo-count of the confusion matrix: no reading is ever impossible.
ALPHA = 1.0
#: A patch is labelled consistently when it is this much nearer its own colour's other
#: patches than any other colour's ...
CLEAR_RATIO = 0.6
#: ... or, when it reads between its own colour's patches and another's (pale orange and yellow
#: drift over a lap, with exposure, light changes, vignetting and tilt, by about as much as they
#: differ), when it is at most this many of the lap's spreads (:func:`lap_spread`) nearer the
#: other colour's patches than its own's: the map says which colour it is ...
BETWEEN_SPREADS = 1.5
#: ... and at most this many spreads from its own colour's other patches (else it reads unlike
#: them, wherever the other colours are).
OUTLIER_SPREADS = 6.0
#: The spread is at least this (grouping units, about 0.5% of a reading): a lap without drift.
MIN_SPREAD = 0.005
#: Only a lap whose structure fits the map decisively has a spread beyond MIN_SPREAD: every
#: shift of the map that groups its patches another way scatters them this many times more
#: (the random labs' laps: 7 to 200 times).
DECISIVE_RATIO = 3.0


@dataclass(frozen=True)
class LapFrame:
    """One camera frame of the lap: the colour band's mean and the floor and tape followed then."""

    t: float
    rgb: np.ndarray
    floor: np.ndarray
    line: np.ndarray
    true_office: int | None = None  # the simulator's ground truth, when there is one
    patch: bool | None = None  # the patch detector's verdict (None: judge by the reading's presence)
    clean: bool | None = None  # nothing but floor and tape in view: the floor was followed (None: not known)
    covered: bool = False  # the patch detector saw the patch over the band and beyond (no edge in the band)


@dataclass
class Episode:
    """A run of patch-like frames [start, end) and what it was matched to."""

    start: int
    end: int
    t0: float
    t1: float
    colour: np.ndarray  # median normalised reading of its middle
    label: str = ""
    office: int = -1
    true_office: int | None = None

    @property
    def interior(self) -> range:
        n = self.end - self.start
        cut = int(math.floor(TRIM * n))
        return range(self.start + cut, self.end - cut)


class LapMismatch(ValueError):
    """The patches seen on the lap do not match the map; ``problems`` says where, ``patches`` which
    patches of the lap (0 the first) do not fit their offices' colours, when it is that."""

    def __init__(self, problems: list[str], patches: frozenset[int] = frozenset()) -> None:
        self.problems = problems
        self.patches = patches
        super().__init__("; ".join(problems))


@dataclass(frozen=True)
class Calibration:
    """The result: the classifier's model, the measurement model and how well it all did."""

    model: ColourModel
    episodes: list[Episode]
    first_office: int
    measurement: dict[str, dict[str, float]]
    counts: dict[str, dict[str, int]]
    detection: dict[str, Any]
    accuracy: dict[str, Any]
    notes: list[str] = field(default_factory=list)


def normalised_readings(frames: Sequence[LapFrame]) -> np.ndarray:
    """(N, 3) readings, each normalised against the floor and tape followed at its time."""
    return np.array([normalise(f.rgb, f.floor, f.line) for f in frames]).reshape(-1, 3)


def find_episodes(y: np.ndarray, times: Sequence[float], detected: Sequence[bool | None] | None = None) -> list[Episode]:
    """Runs of patch-like readings (specks dropped, short dropouts bridged).

    ``detected``: the patch detector's verdict per frame (:mod:`perception.patches`); where it
    is None, a reading far from floor and tape is patch-like.
    """
    far = np.asarray(presence(y), dtype=np.float64).reshape(-1)
    patchy = far >= PRESENCE_THRESHOLD
    if detected is not None:
        patchy = np.array([p if d is None else bool(d) for p, d in zip(patchy, detected)], dtype=bool)
    runs: list[list[int]] = []
    for i in np.flatnonzero(patchy):
        if runs and i - runs[-1][1] <= MAX_GAP_FRAMES + 1:
            runs[-1][1] = int(i)
        elif runs and i - runs[-1][1] <= MAX_DROPOUT_FRAMES + 1 and _still_on_patch(far, patchy, runs[-1], int(i)):
            runs[-1][1] = int(i)
        else:
            runs.append([int(i), int(i)])
    episodes = []
    for a, b in runs:
        if b - a + 1 < MIN_EPISODE_FRAMES:
            continue
        ep = Episode(a, b + 1, float(times[a]), float(times[b]), np.zeros(3))
        ep.colour = np.median(y[list(ep.interior)], axis=0)
        episodes.append(ep)
    return episodes


def lap_episodes(frames: Sequence[LapFrame], y: np.ndarray | None = None) -> list[Episode]:
    """The lap's patches as the fit finds them (``y``: the frames' :func:`normalised_readings`, if made)."""
    y = normalised_readings(frames) if y is None else y
    return find_episodes(y, [f.t for f in frames], [f.patch for f in frames])


def _still_on_patch(far: np.ndarray, patchy: np.ndarray, run: list[int], nxt: int) -> bool:
    """Whether the frames between ``run`` and the next patch-like frame ``nxt`` read as far from grey as the
    patch-like frames on both sides (the run's last and those from ``nxt`` on, DROPOUT_CONTEXT_FRAMES each)."""
    a, b = run
    before = slice(max(a, b + 1 - DROPOUT_CONTEXT_FRAMES), b + 1)
    after = slice(nxt, nxt + DROPOUT_CONTEXT_FRAMES)
    near_before, near_after = far[before][patchy[before]], far[after][patchy[after]]
    if near_before.size == 0 or near_after.size == 0:
        return False
    level = min(float(np.median(near_before)), float(np.median(near_after)))
    return level > 0.0 and bool(np.all(far[b + 1 : nxt] >= DROPOUT_PRESENCE * level))


def label_episodes(episodes: list[Episode], offices: Sequence[str], start_before: int, *,
                   tape_ratio: np.ndarray | None = None, skipped: int = 0) -> tuple[int, list[str]]:
    """Give each episode its office and colour from the map; returns (first office, notes).

    By structure first: the patches of a lap come in map order, so each cyclic shift of the
    map says which patches are the same colour; the shift kept is the one whose grouping is
    tightest (:func:`structure_fits`). Colour names only break ties between shifts that group
    the patches equally well (a map whose colours are all different groups every shift the
    same way): then the shift whose names fit the patches' hues best wins, and when the hues
    cannot tell either, map.start_before does, with a note naming the patches that would tell
    the assignments apart. So a lap whose structure fits the map is accepted even when a
    camera's white balance makes its "blue" look purple (noted, not refused).

    ``tape_ratio`` (tape / (floor - tape) per channel, the lap's) lets the grouping discount
    a patch's overall brightness (flicker beating with the frame rate, exposure): patches are
    compared by :func:`grouping_features`.

    A patch fits its colour when it is clearly nearer that colour's other patches than any
    other colour's, or, reading between two colours (pale colours drift over a lap by about as
    much as they differ), when it is at most BETWEEN_SPREADS of the lap's spread
    (:func:`lap_spread`) nearer the other's: then the map's order says which colour it is.

    The first ``skipped`` episodes are not judged: they take their offices from the map's order
    (a lap's first patch read before the floor had settled, :func:`unsettled_first_patch`).

    Raises :class:`LapMismatch` naming the patches that do not fit: one that looks unlike the
    other patches given its colour; when only names could choose the shift, one whose hue is
    plainly another of the map's colours; or a tie the names cannot break and start_before
    does not settle.
    """
    n = len(offices)
    everyone, episodes = episodes, episodes[skipped:]
    start_before = (start_before + skipped) % n  # the office of the first judged patch, if the lap began as planned
    m = len(episodes)
    if m < n:
        raise LapMismatch([f"saw {m} patches on the lap but the map has {n} offices; expected at least one full lap "
                           "(is a patch too faint, or did the lap end early?)"])
    seen = np.array([e.colour for e in episodes])
    colours = seen if tape_ratio is None else grouping_features(seen, tape_ratio)
    names = list(dict.fromkeys(offices))
    fits = structure_fits(colours, offices)
    spread = lap_spread(colours, offices, fits)
    # a shift fits when no patch reads like another colour's patches rather than its own's
    misfits = [len(_misfits(colours, _labels(offices, o, m), names, spread)) for o in range(n)]
    fewest = min(misfits)
    if fewest == 0:
        best = min(fits[o] for o in range(n) if misfits[o] == 0)
        tied = [o for o in range(n) if misfits[o] == 0 and fits[o] <= best * (1.0 + TIE_RATIO) + TIE_SCATTER]
    else:  # no shift fits: structure cannot choose, the names then say which patches are wrong
        tied = list(range(n))
    notes: list[str] = []
    problems: list[str] = []
    misfit: set[int] = set()  # the patches the problems name
    by_name = False  # did names (or start_before), not structure, choose the shift?
    if len(tied) == 1:
        offset = tied[0]
    else:
        by_name = True
        # fewest patches plainly another map colour first, then the summed hue distance
        wrong = {o: sum(_hue_contradiction(y, c, names) is not None for y, c in zip(seen, _labels(offices, o, m)))
                 for o in tied}
        hue_costs = {o: _hue_cost(seen, _labels(offices, o, m), names) for o in tied}
        least = min(wrong.values())
        low = min(hue_costs[o] for o in tied if wrong[o] == least)
        still = [o for o in tied if wrong[o] == least and hue_costs[o] <= low + HUE_TIE_DEG]
        if len(still) == 1:
            offset = still[0]
        elif start_before in still:
            offset = start_before
            if fewest == 0:
                notes.append(_tie_text(still, offset, offices, m, episodes, skipped)
                             + f"; took map.start_before ({(start_before - skipped) % n})")
        elif fewest == 0:
            planned = (start_before - skipped) % n
            raise LapMismatch([_tie_text(still, None, offices, m, episodes, skipped) + " and map.start_before "
                               f"({planned}) is not one of them; start the lap just before office "
                               f"{planned}, or make those patches' colours tell the offices apart"])
        else:
            offset = min(still, key=lambda o: (misfits[o], hue_costs[o]))
    labels = _labels(offices, offset, m)
    for j, ep in enumerate(episodes):
        ep.label, ep.office = labels[j], (offset + j) % n
        number = j + 1 + skipped
        contradiction = _hue_contradiction(seen[j], labels[j], names)
        if contradiction is not None and by_name:
            problems.append(f"patch {number} (at {ep.t0:.1f} s) looks {contradiction}, but the map has {labels[j]} "
                            f"at office {ep.office}")
            misfit.add(number - 1)
            continue
        nearest = _misfit(colours, labels, j, names, spread)
        if nearest is not None:
            problems.append(f"patch {number} (at {ep.t0:.1f} s) reads like the patches taken for {nearest}, but the "
                            f"map has {labels[j]} at office {ep.office}")
            misfit.add(number - 1)
            continue
        looks = _hue_mismatch(seen[j], labels[j])
        if looks is not None:
            notes.append(f"patch {number} looks {looks}, but the map has {labels[j]} at office {ep.office}; "
                         "accepted: the lap's structure fits the map")
    for j, ep in enumerate(everyone[:skipped]):  # their offices by the map's order, before the judged ones
        ep.office = (offset - skipped + j) % n
        ep.label = offices[ep.office]
    offset, start_before = (offset - skipped) % n, (start_before - skipped) % n
    for a in names if not problems else []:  # only when the patches fit: else it is their mismatch
        for b in names:
            if a < b:
                ca, cb = _centroid(seen, labels, a), _centroid(seen, labels, b)
                if ca is not None and cb is not None and np.linalg.norm(ca - cb) < SAME_COLOUR:
                    problems.append(f"{a} and {b} look the same to the camera (normalised colours "
                                    f"{_fmt(ca)} and {_fmt(cb)}); they cannot be told apart")
    if problems:
        raise LapMismatch(problems, frozenset(misfit))
    if offset != start_before:
        notes.insert(0, f"the lap's first patch matched office {offset}, not map.start_before ({start_before})")
    return offset, notes


#: Shifts whose grouping scatter is within this ratio (plus TIE_SCATTER, normalised units
#: squared) of the tightest group the patches equally well: structure cannot choose.
TIE_RATIO = 0.25
TIE_SCATTER = 0.002
#: Among those, names choose only if one shift's hues fit better by this much (degrees, summed).
HUE_TIE_DEG = 20.0
#: A patch's hue contradicts its name when another of the map's colours is nearer by this much.
HUE_CONTRADICTION_DEG = 30.0
#: Two colours whose lap means are closer than this (normalised units) cannot be told apart.
SAME_COLOUR = 0.08


#: Weight of a patch's overall brightness against its colour when patches are grouped.
BRIGHTNESS_WEIGHT = 0.35


def grouping_features(y: np.ndarray, tape_ratio: np.ndarray) -> np.ndarray:
    """Normalised colours (N, 3) -> a space where a change of overall brightness counts less.

    y + tape_ratio is the raw reading over the floor-tape span, so a brightness change of the
    reading is a shift of its log along (1, 1, 1): that component is weighted by
    BRIGHTNESS_WEIGHT, the colour (the rest) fully.
    """
    z = np.log(np.maximum(np.asarray(y, dtype=np.float64) + np.asarray(tape_ratio, dtype=np.float64), 0.02))
    grey = z.mean(axis=1, keepdims=True)
    return (z - grey) + BRIGHTNESS_WEIGHT * grey


def _misfit(colours: np.ndarray, labels: Sequence[str], j: int, names: Sequence[str],
            spread: float = MIN_SPREAD) -> str | None:
    """The colour patch j reads like if its own colour (``labels[j]``) does not fit it, else None.

    It fits when it is clearly nearer its own colour's other patches than any other colour's
    (CLEAR_RATIO); or, reading between two colours, when it is no more than BETWEEN_SPREADS
    ``spread`` nearer the other colour's patches and no more than OUTLIER_SPREADS from its own's.
    """
    own = _loo_distance(colours, labels, j, labels[j])
    if own is None:
        return None
    nearest = min((c for c in names if c != labels[j]), key=lambda c: _centroid_distance(colours, labels, j, c),
                  default=None)
    if nearest is None:
        return None
    other = _centroid_distance(colours, labels, j, nearest)
    if own < CLEAR_RATIO * other:
        return None
    if own - other <= BETWEEN_SPREADS * spread and own <= OUTLIER_SPREADS * spread:
        return None
    return nearest


def _misfits(colours: np.ndarray, labels: Sequence[str], names: Sequence[str],
             spread: float = MIN_SPREAD) -> list[int]:
    return [j for j in range(len(colours)) if _misfit(colours, labels, j, names, spread) is not None]


def lap_spread(colours: np.ndarray, offices: Sequence[str], fits: Sequence[float] | None = None) -> float:
    """How far apart one colour's patches read on this lap: the median distance from a patch to
    the nearest other patch of its colour, grouped by the map's tightest shift (at least MIN_SPREAD).

    Measured once for the lap, not per shift: a shift that mixes the colours must not widen its
    own tolerance. The median, and the nearest patch rather than the colour's mean, so that a
    patch the map gives the wrong colour does not widen it either. MIN_SPREAD unless the
    tightest shift is decisive (DECISIVE_RATIO): else its grouping is no measure of drift.
    """
    m = len(colours)
    fits = structure_fits(colours, offices) if fits is None else fits
    best = min(fits)
    others = [f for f in fits if f > best * (1.0 + TIE_RATIO) + TIE_SCATTER]  # shifts that group otherwise
    if not others or min(others) < DECISIVE_RATIO * best:
        return MIN_SPREAD
    labels = _labels(offices, int(np.argmin(fits)), m)
    nearest = [min(float(np.linalg.norm(colours[j] - colours[k])) for k in range(m) if k != j and labels[k] == labels[j])
               for j in range(m) if labels.count(labels[j]) > 1]
    return max(MIN_SPREAD, float(np.median(nearest))) if nearest else MIN_SPREAD


def _labels(offices: Sequence[str], offset: int, m: int) -> list[str]:
    return [offices[(offset + j) % len(offices)] for j in range(m)]


def structure_fits(colours: np.ndarray, offices: Sequence[str]) -> list[float]:
    """For each cyclic shift of the map: how loosely its grouping of the patches holds together.

    The within-group scatter (sum of squared distances to each group's mean, normalised units)
    of the grouping the shift implies: which patches are the same colour. Shifts that group
    the patches the same way (a map with every colour different) score the same.
    """
    m = len(colours)
    return [round(_scatter(colours, _labels(offices, o, m)), 9) for o in range(len(offices))]


def _hue_distance(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _hue_cost(colours: np.ndarray, labels: Sequence[str], names: Sequence[str]) -> float:
    """Summed hue distance (degrees) of the patches to their names' hues (known names, clear hues)."""
    cost = 0.0
    for y, name in zip(colours, labels):
        expected, hue = NAMED_HUES.get(name.lower()), _hue(y)
        if expected is not None and hue is not None:
            cost += _hue_distance(hue, expected)
    return cost


def _hue_contradiction(y: np.ndarray, name: str, names: Sequence[str]) -> str | None:
    """'orange (hue 25 degrees)' if the patch's hue is plainly another of the map's colours, else None."""
    expected, hue = NAMED_HUES.get(name.lower()), _hue(y)
    if expected is None or hue is None:
        return None
    others = [c for c in names if c != name and c.lower() in NAMED_HUES]
    if not others:
        return None
    nearest = min(others, key=lambda c: _hue_distance(hue, NAMED_HUES[c.lower()]))
    if _hue_distance(hue, expected) - _hue_distance(hue, NAMED_HUES[nearest.lower()]) < HUE_CONTRADICTION_DEG:
        return None
    return f"{nearest} (hue {hue:.0f} degrees)"


def _tie_text(tied: Sequence[int], chosen: int | None, offices: Sequence[str], m: int,
              episodes: Sequence[Episode], skipped: int = 0) -> str:
    """'the lap fits the map equally starting at office 0 or 2: ...' naming the telling patches (``episodes``
    the judged ones, after the lap's first ``skipped``)."""
    starts = " or ".join(str((o - skipped) % len(offices)) for o in tied)
    ref = chosen if chosen is not None else tied[0]
    others = [o for o in tied if o != ref]
    telling = []
    for j in range(m):
        options = [_labels(offices, o, m)[j] for o in [ref, *others]]
        if len(set(options)) > 1:
            telling.append(f"patch {j + 1 + skipped} (at {episodes[j].t0:.1f} s) would be {' or '.join(options)}")
    return (f"the lap fits the map equally well starting at office {starts} (the patches group the same way and "
            f"their hues do not tell which); the patches that would tell them apart: {', '.join(telling)}")


#: Hues (degrees) of common colour names. A patch whose normalised colour is more than
#: HUE_TOLERANCE from its name's hue is not that colour, whatever the light was.
NAMED_HUES = {"red": 0.0, "orange": 25.0, "yellow": 55.0, "green": 125.0, "cyan": 185.0, "blue": 215.0,
              "purple": 280.0, "violet": 280.0, "magenta": 310.0, "pink": 330.0}
HUE_TOLERANCE = 60.0
#: Below this chroma (normalised units) a colour has no reliable hue.
MIN_HUE_CHROMA = 0.15


def _hue(y: np.ndarray) -> float | None:
    """Hue (degrees, HSV convention) of a normalised colour, None if nearly grey."""
    r, g, b = (float(v) for v in y)
    hi, lo = max(r, g, b), min(r, g, b)
    c = hi - lo
    if c < MIN_HUE_CHROMA:
        return None
    if hi == r:
        h = ((g - b) / c) % 6.0
    elif hi == g:
        h = (b - r) / c + 2.0
    else:
        h = (r - g) / c + 4.0
    return 60.0 * h


def _hue_mismatch(y: np.ndarray, name: str) -> str | None:
    """A description of the patch's hue if it clearly is not ``name``'s, else None."""
    expected, hue = NAMED_HUES.get(name.lower()), _hue(y)
    if expected is None or hue is None:
        return None
    if abs((hue - expected + 180.0) % 360.0 - 180.0) <= HUE_TOLERANCE:
        return None
    nearest = min(NAMED_HUES, key=lambda k: abs((hue - NAMED_HUES[k] + 180.0) % 360.0 - 180.0))
    return f"{nearest} (hue {hue:.0f} degrees)"


def fit_classes(episodes: list[Episode], y: np.ndarray, names: Sequence[str]) -> dict[str, ClassModel]:
    """Mean and covariance of each colour's normalised readings from the middle of its patches.

    The covariance is what a run's reading of the colour may differ by: how its patches differ
    from one another (the covariance of their medians: light, exposure and floor tracking from
    one patch to the next) plus how one patch's frames scatter, taken from the patch that
    scatters least but one (the median patch by trace). Not the pooled scatter of all frames: a
    patch crossed under flickering light scatters along its brightness many times more than the
    rest, and pooled it would make the colour's metric blind to brightness on every patch; the
    flicker seen now is allowed for at decision time instead (:class:`~perception.calibrated.FlickerMeter`).
    """
    out = {}
    for name in names:
        eps = [e for e in episodes if e.label == name]
        idx = [i for e in eps for i in e.interior]
        samples = y[idx]
        within = [np.cov(y[list(e.interior)], rowvar=False) for e in eps if len(e.interior) >= 3]
        if within:
            within.sort(key=lambda c: float(np.trace(c)))
            cov = within[(len(within) - 1) // 2].copy()
            if len(eps) >= 2:
                medians = np.array([np.median(y[list(e.interior)], axis=0) for e in eps if len(e.interior)])
                cov += np.cov(medians, rowvar=False) if len(medians) >= 2 else 0.0
        else:
            cov = np.cov(samples, rowvar=False) if len(samples) >= 3 else np.zeros((3, 3))
        out[name] = ClassModel(samples.mean(axis=0), np.atleast_2d(cov), len(samples), len(eps))
    return out


def flicker_per_frame(frames: Sequence[LapFrame], y: np.ndarray) -> list[tuple[float, float]]:
    """(flicker allowance, band's clean reading) each frame is decided with: the
    :class:`FlickerMeter` as the run keeps it (fed the clean floor frames before it)."""
    meter = FlickerMeter()
    out = []
    for f, v in zip(frames, y):
        out.append((meter.flicker, meter.plain))
        if f.clean:
            meter.observe(f.rgb, v)
        else:
            meter.interrupt()
    return out


#: The lap follows the floor with a moving average (0.05 a frame): after fewer clean floor frames
#: than this its first frame still weighs more than a fifth (0.95 ** 30), and under flicker that
#: frame can be 10% off. A patch met that soon after the start reads against that floor.
SETTLED_FLOOR_FRAMES = 30


def _floor_frames_before(frames: Sequence[LapFrame], episode: Episode) -> int:
    return sum(f.clean for f in frames[:episode.start])


def unsettled_first_patch(frames: Sequence[LapFrame], episodes: Sequence[Episode], n_offices: int) -> bool:
    """Was the lap's first patch met before the floor followed had settled, with the lap coming round to
    it again? If that patch alone does not fit the map, the last patch, read against a settled floor,
    stands for its office (drawings 70 and 72, held-out 910024: a pale orange met a second after the start
    read as yellow). Only then: left out of a lap that fits, it would narrow the lap's spread (drawing 66)."""
    return len(episodes) > n_offices and _floor_frames_before(frames, episodes[0]) < SETTLED_FLOOR_FRAMES


def calibrate_lap(frames: Sequence[LapFrame], offices: Sequence[str], start_before: int = 0, *,
                  readings: int = 3, enter_frames: int = 2) -> Calibration:
    """The whole fit. ``readings`` and ``enter_frames`` are the mission's double-check and
    patch-entry settings, so the confusion matrix describes the readings the runner takes."""
    y = normalised_readings(frames)
    episodes = lap_episodes(frames, y)
    floor = np.median([f.floor for f in frames], axis=0)
    line = np.median([f.line for f in frames], axis=0)
    tape_ratio = line / np.maximum(floor - line, MIN_SPAN)
    skipped = 0
    try:
        first, notes = label_episodes(episodes, offices, start_before, tape_ratio=tape_ratio)
    except LapMismatch as refused:
        if refused.patches != {0} or not unsettled_first_patch(frames, episodes, len(offices)):
            raise
        skipped = 1  # the one patch read against an unsettled floor is the one that does not fit: leave it out
        first, notes = label_episodes(episodes, offices, start_before, tape_ratio=tape_ratio, skipped=skipped)
        notes.append(f"patch 1 (at {episodes[0].t0:.1f} s), met {_floor_frames_before(frames, episodes[0])} floor "
                     f"frames after the start, before the floor followed had settled, did not fit ({refused}): "
                     "the lap's last patch, the same office, was matched and modelled instead")
    for ep in episodes:
        truths = [frames[i].true_office for i in ep.interior if frames[i].true_office is not None]
        ep.true_office = Counter(truths).most_common(1)[0][0] if truths else None
    names = list(dict.fromkeys(offices))
    classes = fit_classes(episodes[skipped:], y, names)
    provisional = ColourModel(classes, floor, line, SPREAD, math.inf, MARGIN, 1.0, BRIGHTNESS)
    decider = ColourDecider(provisional)
    meters = flicker_per_frame(frames, y)
    own = []
    for e in episodes:
        for i in e.interior:
            decider.decide(y[i], on_patch=True, flicker=meters[i][0])  # selects frame i's metric
            own.append(decider.own_distance(y[i], names.index(e.label)))
    gate = max(MIN_GATE, GATE_FACTOR * float(np.percentile(own, 99))) if own else MIN_GATE
    decider = ColourDecider(ColourModel(classes, floor, line, SPREAD, gate, MARGIN, 1.0, BRIGHTNESS))
    decisions = [decider.decide(v, on_patch=f.patch, flicker=k, covered=f.covered, plain=g)
                 for v, f, (k, g) in zip(y, frames, meters)]
    patchy = [c for c, f in zip(decisions, frames) if (c.presence >= PRESENCE_THRESHOLD if f.patch is None else f.patch)]
    read_share = sum(d.colour != NOTHING for d in patchy) / len(patchy) if patchy else 1.0
    model = ColourModel(classes, floor, line, SPREAD, gate, MARGIN, read_share, BRIGHTNESS)
    counts = confusion_counts(episodes, decisions, names, readings, enter_frames)
    measurement = smoothed(counts, names)
    detection = detection_stats(episodes, decisions, enter_frames, read_share, len(frames))
    accuracy = accuracy_summary(episodes, decisions, counts, names)
    return Calibration(model, episodes, first, measurement, counts, detection, accuracy, notes)


# ------------------------------------------------------------- the runner's readings


def double_checks(decisions: Sequence[str], readings: int, enter_frames: int) -> list[str]:
    """The readings the runner would take on one patch: after entry, majorities of ``readings`` frames.

    Entry is ``enter_frames`` equal colour decisions in a row (the patch tracker); then every
    following block of ``readings`` frames, up to the last frame read as a colour, is one
    possible double-check. A patch never entered gives one 'nothing'.
    """
    run, last, entered = 0, NOTHING, None
    for i, d in enumerate(decisions):
        run = 0 if d == NOTHING else (run + 1 if d == last else 1)
        last = d
        if run >= enter_frames:
            entered = i
            break
    if entered is None:
        return [NOTHING]
    end = max(i for i, d in enumerate(decisions) if d != NOTHING) + 1
    out = []
    j = entered + 1
    while j + readings <= end:
        out.append(Counter(decisions[j:j + readings]).most_common(1)[0][0])
        j += readings
    return out or [Counter(decisions[entered + 1:entered + 1 + readings] or [decisions[entered]]).most_common(1)[0][0]]


def confusion_counts(episodes: list[Episode], decisions: Sequence[CalibratedClassification], names: Sequence[str],
                     readings: int, enter_frames: int) -> dict[str, dict[str, int]]:
    """counts[true colour][reading] over every double-check the lap allows."""
    counts = {c: {z: 0 for z in [*names, NOTHING]} for c in names}
    for ep in episodes:
        for z in double_checks([decisions[i].colour for i in range(ep.start, ep.end)], readings, enter_frames):
            counts[ep.label][z] += 1
    return counts


def smoothed(counts: dict[str, dict[str, int]], names: Sequence[str],
             alpha: float = ALPHA) -> dict[str, dict[str, float]]:
    """p(z | x) = (count + alpha) / (total + alpha * readings): a row per colour, never a zero.

    Rounded to 6 decimals with the largest entry taking the remainder, so each row sums to
    exactly 1 as the mission checks require.
    """
    table = {}
    for c in names:
        row = counts[c]
        total = sum(row.values()) + alpha * len(row)
        probs = {z: round((k + alpha) / total, 6) for z, k in row.items()}
        top = max(probs, key=lambda z: probs[z])
        probs[top] = round(1.0 - math.fsum(v for z, v in probs.items() if z != top), 6)
        table[c] = probs
    return table


def detection_stats(episodes: list[Episode], decisions: Sequence[CalibratedClassification], enter_frames: int,
                    read_share: float, n_frames: int) -> dict[str, Any]:
    """What the patch tracker and the double-check can expect from this classifier."""
    inside = {i for e in episodes for i in range(e.start, e.end)}
    background = [d for i, d in enumerate(decisions) if i not in inside]
    false_colour = sum(d.colour != NOTHING for d in background)
    entries, detected, wrong = [], 0, 0
    for ep in episodes:
        colours = [decisions[i].colour for i in range(ep.start, ep.end)]
        wrong += sum(c not in (NOTHING, ep.label) for c in colours)
        first = next((k for k in range(len(colours)) if colours[k] != NOTHING
                      and colours[k:k + enter_frames] == [colours[k]] * enter_frames), None)
        if first is not None:
            detected += 1
            entries.append(first + enter_frames)
    q = (false_colour + 1) / (len(background) + 2)
    enter = next((k for k in range(1, 10) if len(background) * q**k < 0.01), 10)
    return {
        "patches": len(episodes),
        "patches_entered": detected,
        "frames_per_patch": float(np.median([e.end - e.start for e in episodes])) if episodes else 0.0,
        "frames_to_enter": float(np.median(entries)) if entries else None,
        "wrong_colour_frames": wrong,
        "background_frames": len(background),
        "background_read_as_colour": false_colour,
        "patch_frames_read": round(read_share, 4),
        "recommended_enter_frames": enter,
        "frames": n_frames,
    }


def accuracy_summary(episodes: list[Episode], decisions: Sequence[CalibratedClassification],
                     counts: dict[str, dict[str, int]], names: Sequence[str]) -> dict[str, Any]:
    """Per colour: frames in patch middles read right, double-checks read right; truth if known."""
    per: dict[str, Any] = {}
    tot_f = ok_f = 0
    for c in names:
        idx = [i for e in episodes if e.label == c for i in e.interior]
        ok = sum(decisions[i].colour == c for i in idx)
        checks = sum(counts[c].values())
        per[c] = {"patches": sum(e.label == c for e in episodes), "frames": len(idx),
                  "frames_right": round(ok / len(idx), 4) if idx else None,
                  "double_checks": checks,
                  "double_checks_right": round(counts[c][c] / checks, 4) if checks else None}
        tot_f += len(idx)
        ok_f += ok
    all_checks = sum(sum(r.values()) for r in counts.values())
    right_checks = sum(counts[c][c] for c in names)
    known = [e for e in episodes if e.true_office is not None]
    return {
        "frames_right": round(ok_f / tot_f, 4) if tot_f else None,
        "double_checks_right": round(right_checks / all_checks, 4) if all_checks else None,
        "labels_match_truth": f"{sum(e.true_office == e.office for e in known)}/{len(known)}" if known else None,
        "per_colour": per,
    }


# ---------------------------------------------------------------------------- helpers


def _centroid(colours: np.ndarray, labels: Sequence[str], name: str, skip: int | None = None) -> np.ndarray | None:
    idx = [k for k, lab in enumerate(labels) if lab == name and k != skip]
    return colours[idx].mean(axis=0) if idx else None


def _scatter(colours: np.ndarray, labels: Sequence[str]) -> float:
    total = 0.0
    for name in set(labels):
        idx = [k for k, lab in enumerate(labels) if lab == name]
        total += float(((colours[idx] - colours[idx].mean(axis=0)) ** 2).sum())
    return total


def _loo_distance(colours: np.ndarray, labels: Sequence[str], j: int, name: str) -> float | None:
    """Distance of patch j to the other patches of its own colour (None if it is the only one)."""
    c = _centroid(colours, labels, name, skip=j)
    return None if c is None else float(np.linalg.norm(colours[j] - c))


def _centroid_distance(colours: np.ndarray, labels: Sequence[str], j: int, name: str) -> float:
    c = _centroid(colours, labels, name, skip=j)
    return math.inf if c is None else float(np.linalg.norm(colours[j] - c))


def _fmt(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.2f}" for x in v) + "]"
