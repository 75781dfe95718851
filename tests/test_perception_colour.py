"""Colour readings and classifiers: the report's Table 1 and the floor-referenced nearest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.classifiers import make_classifier
from perception.colour import (
    NOTHING,
    NearestClassifier,
    ThresholdClassifier,
    read_colour,
    read_floor,
)
from perception.config import Band, ColourReading, NearestColours, ThresholdColours

H, W = 480, 640
READING = ColourReading(band=Band(rows=[0.4, 0.6]))  # rows 192..288

# The report's Table 1, in its order (blue, orange, yellow, green).
TABLE_1 = {
    "blue": {"r": [0, 60], "g": [50, 170], "b": [155, 255]},
    "orange": {"r": [215, 255], "g": [15, 165], "b": [0, 5]},
    "yellow": {"r": [180, 255], "g": [140, 255], "b": [0, 5]},
    "green": {"r": [0, 180], "g": [140, 255], "b": [0, 5]},
}


def table(order: list[str] | None = None) -> ThresholdClassifier:
    names = order or list(TABLE_1)
    return ThresholdClassifier(ThresholdColours(method="thresholds", classes={n: TABLE_1[n] for n in names}))


def get_color(rgb: np.ndarray) -> str:
    """The report's get_color, verbatim apart from returning names (strict inequalities)."""
    if rgb[0] < 60 and rgb[1] < 170 and rgb[1] > 50 and rgb[2] > 155:
        return "blue"
    elif rgb[0] > 215 and rgb[1] < 165 and rgb[1] > 15 and rgb[2] < 5:
        return "orange"
    elif rgb[0] > 180 and rgb[1] > 140 and rgb[2] < 5:
        return "yellow"
    elif rgb[0] < 180 and rgb[1] > 140 and rgb[2] < 5:
        return "green"
    return NOTHING


# ------------------------------------------------------------------ thresholds


@pytest.mark.parametrize(
    ("rgb", "expected"),
    [
        ((220, 150, 2), "orange"),  # also inside the yellow box: order decides
        ((200, 200, 2), "yellow"),
        ((100, 200, 2), "green"),
        ((30, 100, 200), "blue"),
        ((200, 200, 200), NOTHING),  # floor grey
        ((40, 40, 40), NOTHING),  # tape
        ((60, 50, 155), "blue"),  # inclusive corners
        ((60, 170, 255), "blue"),
        ((61, 100, 200), NOTHING),
        ((30, 171, 200), NOTHING),
        ((215, 165, 5), "orange"),  # orange corner, also in yellow
        ((214, 150, 2), "yellow"),
        ((215, 14, 0), NOTHING),
        ((180, 140, 5), "yellow"),  # in both yellow and green: yellow listed first
        ((179, 140, 5), "green"),
        ((100, 139, 2), NOTHING),
        ((100, 200, 6), NOTHING),
        ((100, 200, 5.2), NOTHING),  # a mean just above the bound
    ],
)
def test_table_1_decisions(rgb: tuple[float, float, float], expected: str) -> None:
    assert table().classify(np.array(rgb, dtype=float)) == expected


def test_table_1_order_is_the_listed_order() -> None:
    reversed_order = table(["green", "yellow", "orange", "blue"])
    assert reversed_order.classify(np.array([220.0, 150.0, 2.0])) == "yellow"
    assert reversed_order.classify(np.array([180.0, 150.0, 2.0])) == "green"


def test_table_1_agrees_with_the_report_get_color_off_the_boundaries() -> None:
    bounds = [{0, 60, 180, 215}, {15, 50, 140, 165, 170}, {5, 155}]
    rng = np.random.default_rng(7)
    # Sample near the boxes (low blue for three of them) as well as uniformly.
    points = np.vstack(
        [rng.integers(0, 256, (3000, 3)), np.c_[rng.integers(0, 256, (3000, 2)), rng.integers(0, 9, 3000)]]
    )
    clf = table()
    checked = 0
    for p in points:
        if any(int(v) in b for v, b in zip(p, bounds)):
            continue  # the report is strict, Table 1 inclusive: they differ only on bounds
        assert clf.classify(p.astype(float)) == get_color(p), p
        checked += 1
    assert checked > 4000


def test_threshold_observe_floor_changes_nothing() -> None:
    clf = table()
    dim_yellow = np.array([200.0, 200.0, 2.0]) * 0.8
    before = clf.classify(dim_yellow)
    for _ in range(100):
        clf.observe_floor(np.array([160.0, 160.0, 160.0]))
    assert clf.classify(dim_yellow) == before == "green"  # dimmed yellow reads as green
    detail = clf.classify_detail(np.array([200.0, 200.0, 2.0]))
    assert detail.colour == "yellow" and math.isnan(detail.distance)


# --------------------------------------------------------------------- nearest

FLOOR = [190.0, 185.0, 175.0]
LINE = [60.0, 60.0, 65.0]
REFS = {
    "blue": [80.0, 120.0, 160.0],
    "green": [95.0, 150.0, 110.0],
    "yellow": [175.0, 165.0, 130.0],
    "orange": [210.0, 120.0, 80.0],
}


def nearest(**kw: object) -> NearestClassifier:
    spec = NearestColours(
        method="nearest", floor=FLOOR, line=LINE, classes={k: {"rgb": v} for k, v in REFS.items()}, **kw
    )
    return NearestClassifier(spec)


@pytest.mark.parametrize("name", sorted(REFS))
def test_nearest_under_reference_light(name: str) -> None:
    clf = nearest(margin=10.0)
    jitter = np.random.default_rng(len(name)).normal(0.0, 2.0, (20, 3))
    for j in jitter:
        assert clf.classify(np.array(REFS[name]) + j) == name


@pytest.mark.parametrize(
    ("gain", "cast"), [(0.6, (1.0, 1.0, 1.0)), (1.0, (1.2, 1.0, 0.8)), (0.7, (0.8, 1.0, 1.2))]
)
def test_nearest_follows_dimming_and_casts_after_observing_the_floor(gain: float, cast: tuple) -> None:
    light = gain * np.array(cast)
    clf = nearest(margin=10.0)
    untracked = [clf.classify(np.array(v) * light) for v in REFS.values()]
    for _ in range(300):  # EMA at 0.05 per reading: converged
        clf.observe_floor(np.array(FLOOR) * light)
    assert np.allclose(clf.floor_seen, np.array(FLOOR) * light, rtol=1e-3)
    assert [clf.classify(np.array(v) * light) for v in REFS.values()] == list(REFS)
    if gain == 0.6:
        assert untracked != list(REFS)  # without the floor reference the dim light breaks it


def test_nearest_does_not_track_when_disabled() -> None:
    clf = nearest(track_floor=False)
    clf.observe_floor(np.array(FLOOR) * 0.5)
    clf.observe_floor(None)
    assert np.array_equal(clf.floor_seen, np.array(FLOOR))


def test_nearest_ignores_a_missing_floor_reading() -> None:
    clf = nearest()
    clf.observe_floor(None)
    assert np.array_equal(clf.floor_seen, np.array(FLOOR))


def test_nearest_margin_rejects_a_reading_straddling_two_colours() -> None:
    mix = 0.5 * np.array(REFS["blue"]) + 0.5 * np.array(REFS["green"])
    assert nearest(margin=0.0).classify(mix) in {"blue", "green"}  # a confident wrong answer
    detail = nearest(margin=10.0).classify_detail(mix)
    assert detail.colour == NOTHING
    assert detail.nearest in {"blue", "green"}
    assert detail.second_distance - detail.distance < 10.0


@pytest.mark.parametrize("tape", [0.1, 0.3, 0.5])
def test_nearest_floor_with_some_tape_is_nothing(tape: float) -> None:
    mix = (1 - tape) * np.array(FLOOR) + tape * np.array(LINE)
    detail = nearest().classify_detail(mix)
    assert detail.colour == NOTHING
    assert detail.nearest == NOTHING and detail.distance == pytest.approx(0.0, abs=1e-9)


def test_nearest_segment_matters_for_a_30_percent_tape_mix() -> None:
    # Yellow is within max_distance of this mixture and both endpoints are farther: only
    # the floor-to-line segment stops it from reading as yellow.
    mix = 0.7 * np.array(FLOOR) + 0.3 * np.array(LINE)
    d_yellow = np.linalg.norm(mix - np.array(REFS["yellow"]))
    assert d_yellow < 40.0
    assert d_yellow < min(np.linalg.norm(mix - np.array(FLOOR)), np.linalg.norm(mix - np.array(LINE)))
    assert nearest().classify(mix) == NOTHING


def test_nearest_far_colour_is_nothing() -> None:
    clf = nearest()
    detail = clf.classify_detail(np.array([255.0, 0.0, 255.0]))
    assert detail.colour == NOTHING and detail.distance > 40.0
    assert clf.last == detail


def test_nearest_max_distance_is_a_reject_radius() -> None:
    reading = np.array(REFS["orange"]) + np.array([0.0, 0.0, 30.0])
    assert nearest(max_distance=35.0).classify(reading) == "orange"
    assert nearest(max_distance=25.0).classify(reading) == NOTHING


def test_make_classifier_picks_the_method() -> None:
    thresholds = ThresholdColours(method="thresholds", classes=TABLE_1)
    assert isinstance(make_classifier(thresholds), ThresholdClassifier)
    spec = NearestColours(method="nearest", floor=FLOOR, line=LINE, classes={"blue": {"rgb": REFS["blue"]}})
    assert isinstance(make_classifier(spec), NearestClassifier)


# -------------------------------------------------------------------- readings


def noisy(rgb: list[float], shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    img = np.asarray(rgb, float) + np.random.default_rng(seed).normal(0.0, 3.0, (*shape, 3))
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def test_read_colour_averages_only_the_band_rows() -> None:
    img = noisy([200, 200, 200], (H, W))
    img[192:288] = noisy([230, 120, 20], (96, W), seed=1)
    rgb = read_colour(img, READING)
    assert rgb.shape == (3,) and rgb.dtype == np.float64
    assert np.allclose(rgb, [230, 120, 20], atol=0.5)


def test_read_floor_excludes_tape_and_patch() -> None:
    img = noisy(FLOOR, (H, W))
    img[:, 300:360] = noisy(LINE, (H, 60), seed=1)  # tape
    img[:, 448:] = noisy([230, 120, 20], (H, W - 448), seed=2)  # patch on the right 30 %
    floor = read_floor(img, READING)
    assert floor is not None and np.allclose(floor, FLOOR, atol=1.0)
    mean = read_colour(img, READING)
    assert not np.allclose(mean, FLOOR, atol=10.0)  # the plain mean is contaminated


def test_read_floor_follows_dim_light() -> None:
    dim = [0.6 * c for c in FLOOR]
    floor = read_floor(noisy(dim, (H, W)), READING)
    assert floor is not None and np.allclose(floor, dim, atol=1.0)


def test_read_floor_is_none_on_a_patch() -> None:
    assert read_floor(noisy([30, 60, 160], (H, W)), READING) is None


def test_nearest_follows_a_sudden_light_step_within_a_few_readings() -> None:
    """Halved light: at the slow rate (0.05 per reading) the floor took 3 s to follow and a patch met
    2.9 s after the step still read too dark for its class (lighting-step soak seed 11). A reading
    STEP_CHANGE or more off the tracked floor is a step, followed at STEP_RATE."""
    clf = nearest(floor_tracking_rate=0.05)
    light = np.array([0.50, 0.46, 0.47])
    for _ in range(8):
        clf.observe_floor(np.array(FLOOR) * light)
    assert np.allclose(clf.floor_seen, np.array(FLOOR) * light, rtol=0.01)
    assert [clf.classify(np.array(v) * light) for v in REFS.values()] == list(REFS)


def test_nearest_follows_slow_drift_at_its_own_rate() -> None:
    """A change below STEP_CHANGE is drift (or noise): one reading moves the floor by the EMA rate only."""
    clf = nearest(floor_tracking_rate=0.05)
    clf.observe_floor(np.array(FLOOR) * 0.95)
    assert np.allclose(clf.floor_seen, np.array(FLOOR) * (1.0 - 0.05 * 0.05))


def test_nearest_reads_a_patch_the_camera_clipped_in_one_channel() -> None:
    """A bright, warm light step (lighting-step soak seed 87: gain 1.38, red x 1.09) clips orange's red
    (it would be 289, reads 254) and the floor's. Floor-referenced, that read 21 from orange: "nothing".
    A clipped channel only says "at least this bright", so orange, brighter there, is not penalised."""
    clf = nearest(max_distance=18.0, margin=6.0)
    light = np.array([1.5, 1.06, 1.01])
    clf.floor_seen = np.minimum(np.array(FLOOR) * light, 255.0)  # the floor clips in red too
    seen = {name: np.minimum(np.array(v) * light, 254.0) for name, v in REFS.items()}
    assert seen["orange"][0] == 254.0 and seen["yellow"][0] == 254.0
    assert [clf.classify(v) for v in seen.values()] == list(REFS)
