"""Faster forms of numpy reductions in perception must give the same bits as the plain forms they
stand in for: the simulator's runs (and a replay of a robot's log) depend on every last digit."""

from __future__ import annotations

import cv2
import numpy as np

from hal.sim.synthetic import straight_world
from perception.colour import SATURATED_LEVEL, NearestClassifier, _segment_distance
from perception.config import NearestColours
from perception.frame_health import (
    GARBLED_DIFF,
    GARBLED_ROW_STEP,
    garbled_rows,
    same_image,
    same_signature,
    signature,
)
from perception.line import grey_percentile, smooth
from perception.normalise import (
    _EXACT_FLOAT32_PIXELS,
    _chroma_off,
    column_median,
    masked_mean,
)


def test_masked_mean_is_numpys_float32_mean_bit_for_bit() -> None:
    """read_floor_like's mean of the floor-like pixels: float32 band of uint8 values, any mask."""
    rng = np.random.default_rng(11)
    rounded_differs = 0
    for trial in range(400):
        h, w = [(12, 320), (1, 1), (3, 17), (12, 641), (12, 4)][trial % 5]
        u8 = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        if trial % 2:  # a floor: a narrow range of values, where a float32 running sum would round
            u8 = np.clip(rng.integers(180, 256, 3) + rng.integers(-6, 7, (h, w, 3)), 0, 255).astype(np.uint8)
        band = u8.astype(np.float32)
        mask = rng.random((h, w)) < rng.uniform(0.01, 1.0)
        count = int(np.count_nonzero(mask))
        if count == 0:
            continue
        expected = band[mask].mean(axis=0).astype(np.float64)
        got = masked_mean(band, mask, count)
        assert got.dtype == np.float64 and np.array_equal(got, expected), (trial, got, expected)
        sums = u8[mask].sum(axis=0)
        rounded_differs += any(float(np.float32(s / count)) != s / count for s in sums)
    assert rounded_differs > 0  # the data tells a float32 mean from a float64 one


def test_masked_mean_keeps_numpys_own_path_where_float32_sums_would_round() -> None:
    band = np.full((1, _EXACT_FLOAT32_PIXELS + 10, 3), 255.0, np.float32)
    band[0, ::3] = 254.0
    mask = np.ones(band.shape[:2], bool)
    count = int(mask.sum())
    assert np.array_equal(masked_mean(band, mask, count), band[mask].mean(axis=0).astype(np.float64))


def test_column_median_is_numpys_median_bit_for_bit() -> None:
    """read_line_colour's median of the tape's pixels (odd and even counts, ties, one pixel)."""
    rng = np.random.default_rng(12)
    for trial in range(600):
        n = [1, 2, 3, 150, 151, int(rng.integers(1, 900))][trial % 6]
        pixels = rng.integers(0, 256, (n, 3)).astype(np.float64)
        if trial % 3 == 0:  # tape: few distinct values, many ties
            pixels = np.clip(40 + rng.integers(-3, 4, (n, 3)), 0, 255).astype(np.float64)
        expected = np.median(pixels, axis=0)
        got = column_median(pixels)
        assert got.dtype == expected.dtype and got.shape == expected.shape and np.array_equal(got, expected)


def _garbled_by_mean(image: np.ndarray) -> float:
    """frame_health.garbled_rows as first written: each sampled row's mean absolute difference."""
    rows = image[::GARBLED_ROW_STEP, :, 1]
    a, b = rows[:, :-2:2].astype(np.int16), rows[:, 2::2].astype(np.int16)
    n = min(a.shape[1], b.shape[1])
    if n == 0:
        return 0.0
    return float(np.mean(np.abs(a[:, :n] - b[:, :n]).mean(axis=1) > GARBLED_DIFF))


def test_garbled_rows_by_integer_sums_gives_the_means_verdicts() -> None:
    """Torn rows of random bytes among floor rows, any size, and rows exactly at the threshold."""
    rng = np.random.default_rng(13)
    for trial in range(700):
        h, w = [(480, 640), (7, 5), (33, 3), (16, 2), (100, 641), (1, 1), (20, 4)][trial % 7]
        image = np.clip(128 + rng.integers(-40, 41, (h, w, 3)), 0, 255).astype(np.uint8)
        torn = rng.random(h) < 0.3
        image[torn] = rng.integers(0, 256, (int(torn.sum()), w, 3), dtype=np.uint8)
        assert garbled_rows(image) == _garbled_by_mean(image)
    edge = np.zeros((32, 640, 3), np.uint8)
    edge[:, 0::4, 1], edge[:, 2::4, 1] = 100, 100 + int(GARBLED_DIFF)  # every difference exactly at the threshold
    assert garbled_rows(edge) == _garbled_by_mean(edge) == 0.0
    edge[16, 2, 1] += 1  # one grey level more in one sampled row: that row is garbled
    assert garbled_rows(edge) == _garbled_by_mean(edge) == 0.5


def test_a_frozen_frame_is_told_by_its_kept_sample() -> None:
    rng = np.random.default_rng(14)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    kept = signature(frame)
    assert same_signature(signature(frame.copy()), kept) and same_image(frame, kept)
    other = frame.copy()
    other[8, 8, 0] ^= 1  # one sampled byte
    assert not same_signature(signature(other), kept) and not same_image(other, kept)
    assert not same_signature(kept, None) and not same_signature(signature(frame[:240]), kept)


def test_smoothing_with_made_once_kernels_is_the_convolution_bit_for_bit() -> None:
    rng = np.random.default_rng(15)
    for trial in range(300):
        size, width = int(rng.integers(1, 700)), int(rng.integers(2, 40))
        profile = rng.uniform(0.0, 80.0, size)
        kernel = np.ones(width) if width % 2 else np.r_[0.5, np.ones(width - 1), 0.5]
        expected = np.convolve(profile, kernel, mode="same") / np.convolve(np.ones(size), kernel, mode="same")
        assert np.array_equal(smooth(profile, width), expected)
        assert np.array_equal(smooth(profile, width), expected)  # the second time from the kept kernel


def test_grey_percentile_from_the_cumulative_count_alone() -> None:
    rng = np.random.default_rng(16)
    for trial in range(1000):
        h, w = [(24, 640), (3, 5), (144, 640), (1, 1)][trial % 4]
        grey = rng.integers(0, 256, (h, w), dtype=np.uint8)
        if trial % 3 == 0:  # a floor: every pixel within a few levels, percentiles on histogram steps
            grey = np.clip(180 + rng.integers(-3, 4, (h, w)), 0, 255).astype(np.uint8)
        mask = (rng.random((h, w)) < rng.uniform(0.0, 1.0)).astype(np.uint8) if trial % 2 else None
        hist = cv2.calcHist([grey], [0], mask, [256], [0, 256]).ravel()
        for percentile in (50.0, 75.0, 90.0, float(rng.uniform(0.0, 100.0))):
            expected = int(np.searchsorted(np.cumsum(hist), percentile / 100.0 * hist.sum()))
            assert grey_percentile(grey, mask, percentile) == expected


def test_nearest_classifier_distances_are_the_appended_forms() -> None:
    spec = NearestColours(method="nearest", floor=(200, 190, 180), line=(40, 40, 45),
                          classes={"blue": {"rgb": (40, 70, 200)}, "green": {"rgb": (60, 170, 80)},
                                   "yellow": {"rgb": (220, 200, 60)}})
    classifier = NearestClassifier(spec)
    rng = np.random.default_rng(17)
    refs = np.array([c.rgb for c in spec.classes.values()], dtype=np.float64)
    for trial in range(300):
        classifier.floor_seen = rng.uniform(120.0, 255.0, 3)
        rgb = rng.uniform(0.0, SATURATED_LEVEL, 3)  # below the camera's clip (a clipped channel is one-sided)
        got = classifier.classify_detail(rgb)
        x = rgb * classifier.gains()
        dists = np.append(np.linalg.norm(refs - x, axis=1),
                          _segment_distance(x, np.array(spec.floor, float), np.array(spec.line, float)))
        order = np.argsort(dists, kind="stable")
        assert (got.distance, got.second_distance) == (float(dists[order[0]]), float(dists[order[1]]))
        assert got.nearest == [*spec.classes, "nothing"][order[0]]



def _chroma_off_plain(pixels: np.ndarray, tape: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """normalise._chroma_off as first written."""
    def ratios(rgb: np.ndarray) -> np.ndarray:
        rgb = np.maximum(np.asarray(rgb, dtype=np.float64), 1.0)
        return np.stack([rgb[..., 0] / rgb[..., 1], rgb[..., 2] / rgb[..., 1]], axis=-1)

    p, a, b = ratios(pixels), ratios(tape), ratios(floor)
    ab = b - a
    denom = float(ab @ ab)
    t = np.zeros(len(p)) if denom == 0.0 else np.clip((p - a) @ ab / denom, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def test_tape_chromaticity_distance_is_the_plain_form_bit_for_bit() -> None:
    rng = np.random.default_rng(18)
    for trial in range(2000):
        pixels = rng.integers(0, 256, (int(rng.integers(1, 200)), 3)).astype(np.float64)
        tape, floor = rng.uniform(0.0, 120.0, 3), rng.uniform(100.0, 255.0, 3)
        if trial % 7 == 0:
            floor = tape.copy()  # no segment: the distance from the one point
        if trial % 5 == 0:
            tape, floor = np.round(tape), np.round(floor)
        assert np.array_equal(_chroma_off(pixels, tape, floor), _chroma_off_plain(pixels, tape, floor))


def test_the_tape_width_is_measured_once_per_world_and_palette() -> None:
    from hal.sim import faults

    world = straight_world(line=(30, 30, 30), floor=(200, 200, 200))
    floor, line = np.array([200.0, 200, 200], np.float32), np.array([30.0, 30, 30], np.float32)
    measured = faults._measure_tape_width(world, floor, line)
    assert faults.tape_width_m(world, floor, line) == measured == faults.tape_width_m(world, floor, line)
    wider = straight_world(line=(30, 30, 30), floor=(200, 200, 200))
    wider.floor[np.abs(np.arange(wider.floor.shape[0]) - (wider.floor.shape[0] - 1) / 2) <= 10] = 30  # 42 mm
    assert faults.tape_width_m(wider, floor, line) > 2 * measured  # another world: measured, not the kept one
    assert faults.tape_width_m(world, line, floor) > 2 * measured  # another palette (floor and tape swapped)
