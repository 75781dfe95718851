"""Line detectors on synthetic frames: light floor, dark vertical tape, coloured patches."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.config import Band, LineDetector
from perception.line import (
    LineObservation,
    band_rows,
    detect_line,
    find_line_column,
    find_line_robust,
    smooth,
)

H, W = 480, 640
FLOOR = (200, 200, 200)
TAPE = (40, 40, 40)
BAND = Band(rows=[0.85, 1.0])


def frame(
    centre: float | None = 320.0,
    width: float = 40.0,
    *,
    floor: tuple[float, float, float] = FLOOR,
    tape: tuple[float, float, float] = TAPE,
    sigma: float = 3.0,
    seed: int = 0,
) -> np.ndarray:
    """A floor with a vertical tape; edge columns get the tape's exact area coverage."""
    x = np.arange(W, dtype=np.float64)
    if centre is None:
        cover = np.zeros(W)
    else:
        lo, hi = centre - width / 2, centre + width / 2
        cover = np.clip(np.minimum(x + 0.5, hi) - np.maximum(x - 0.5, lo), 0, 1)
    row = np.asarray(floor, float) + np.outer(cover, np.subtract(tape, floor))  # (W, 3)
    img = np.broadcast_to(row, (H, W, 3)).copy()
    img += np.random.default_rng(seed).normal(0.0, sigma, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def with_patch(img: np.ndarray, columns: slice, rgb: tuple[int, int, int], seed: int = 1) -> np.ndarray:
    """Cover ``columns`` (all rows) with a noisy patch colour."""
    out = img.astype(np.float64)
    region = out[:, columns]
    region[...] = np.asarray(rgb, float) + np.random.default_rng(seed).normal(0.0, 3.0, region.shape)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


PATCHES = {
    "blue": (30, 60, 160),
    "dark_blue": (20, 40, 150),
    "orange": (230, 120, 20),
    "yellow": (220, 200, 20),
    "green": (60, 170, 60),
}
RIGHT_40 = slice(int(0.6 * W), W)


# ---------------------------------------------------------------------- helpers


def test_band_rows_converts_fractions_and_is_never_empty() -> None:
    assert band_rows(480, Band(rows=[0.85, 1.0])) == slice(408, 480)
    thin = band_rows(480, Band(rows=[1.0, 1.0]))
    assert thin.stop - thin.start == 1 and thin.stop == 480


def test_smooth_is_edge_aware_and_symmetric() -> None:
    flat = np.full(50, 7.0)
    assert np.allclose(smooth(flat, 10), 7.0)  # zero padding would sag at the ends
    spike = np.zeros(41)
    spike[20] = 1.0
    out = smooth(spike, 10)  # even width: still centred on the spike
    assert out.shape == spike.shape
    assert np.allclose(out, out[::-1])
    assert np.dot(np.arange(41), out) / out.sum() == pytest.approx(20.0)


# ----------------------------------------------------------------- column method


def test_column_returns_integer_darkest_column_of_a_narrow_tape() -> None:
    obs = find_line_column(frame(250.0, 5.0, sigma=0.0), BAND, 5)
    assert obs == LineObservation(True, 250.0, obs.contrast, obs.width_px)
    assert obs.contrast > 100


@pytest.mark.parametrize("centre", [123.4, 250.5, 333.77])
def test_column_is_integer_and_near_a_narrow_noisy_tape(centre: float) -> None:
    obs = find_line_column(frame(centre, 6.0), BAND, 10)
    assert obs.found and obs.position_px is not None
    assert float(obs.position_px).is_integer()
    assert abs(obs.position_px - centre) <= 1.0


def test_column_matches_argmin_of_band_mean_moving_average() -> None:
    img = frame(410.2, 12.0, seed=3)
    mean = cv2.cvtColor(img[band_rows(H, BAND)], cv2.COLOR_RGB2GRAY).mean(axis=0)
    k = np.ones(11)
    expected = np.argmin(np.convolve(mean, k, "same") / np.convolve(np.ones(W), k, "same"))
    assert find_line_column(img, BAND, 11).position_px == float(expected)


def test_column_always_finds_something_even_on_bare_floor() -> None:
    obs = find_line_column(frame(None), BAND, 10)
    assert obs.found is True
    assert obs.position_px is not None and 0 <= obs.position_px < W


def test_column_smoothing_does_not_invent_dark_image_edges() -> None:
    # A faint tape on a noise-free floor: zero-padded smoothing would make column 0 darkest.
    obs = find_line_column(frame(400.0, 8.0, tape=(180, 180, 180), sigma=0.0), BAND, 10)
    assert obs.position_px == 400.0


def test_column_is_pulled_into_a_patch_darker_than_the_tape() -> None:
    img = frame(200.3, 40.0, tape=(90, 90, 90))
    patched = with_patch(img, RIGHT_40, PATCHES["dark_blue"])  # grey ~47 < tape 90
    assert abs(find_line_column(img, BAND, 10).position_px - 200.3) < 20
    assert find_line_column(patched, BAND, 10).position_px >= RIGHT_40.start


# ----------------------------------------------------------------- robust method


@pytest.mark.parametrize("width", [8.0, 40.0, 190.0])
@pytest.mark.parametrize("centre", [100.3, 250.5, 320.0, 333.77, 480.25])
def test_robust_is_sub_pixel_with_noise(centre: float, width: float) -> None:
    obs = find_line_robust(frame(centre, width, sigma=3.0, seed=int(centre)), LineDetector())
    assert obs.found and obs.position_px is not None
    assert abs(obs.position_px - centre) < 0.5
    assert abs(obs.width_px - width) <= 2.0


def test_robust_beats_integer_quantisation_on_half_pixel_centres() -> None:
    errors = [
        abs(find_line_robust(frame(c + 0.5, 30.0, seed=i), LineDetector()).position_px - (c + 0.5))
        for i, c in enumerate(range(150, 500, 50))
    ]
    assert max(errors) < 0.25  # an integer answer would be off by 0.5 every time


def test_robust_reports_lost_on_bare_floor() -> None:
    obs = find_line_robust(frame(None), LineDetector())
    assert obs.found is False and obs.position_px is None
    assert obs.contrast < LineDetector().min_contrast


@pytest.mark.parametrize("name", sorted(PATCHES))
def test_robust_reports_lost_when_a_patch_covers_the_band(name: str) -> None:
    img = with_patch(frame(320.0), slice(0, W), PATCHES[name])
    obs = find_line_robust(img, LineDetector())
    assert obs.found is False and obs.position_px is None


def test_robust_reports_lost_when_the_band_is_mostly_patch() -> None:
    img = with_patch(frame(30.0, 20.0), slice(64, W), PATCHES["blue"])  # 90 % patch
    assert find_line_robust(img, LineDetector()).found is False


@pytest.mark.parametrize("name", sorted(PATCHES))
# 370.4 with width 20: the tape ends 4 px from the patch edge
@pytest.mark.parametrize(("centre", "width"), [(200.3, 40.0), (150.6, 190.0), (370.4, 20.0)])
def test_robust_ignores_a_patch_on_the_right_40_percent(name: str, centre: float, width: float) -> None:
    cfg = LineDetector()
    img = frame(centre, width, seed=5)
    before = find_line_robust(img, cfg)
    after = find_line_robust(with_patch(img, RIGHT_40, PATCHES[name]), cfg)
    assert after.found and after.position_px is not None
    assert abs(after.position_px - before.position_px) < 1.0
    assert abs(after.position_px - centre) < 0.5


def test_robust_ignores_a_saturated_patch_darker_than_the_tape() -> None:
    img = with_patch(frame(200.3, 40.0, tape=(90, 90, 90)), RIGHT_40, PATCHES["dark_blue"])
    obs = find_line_robust(img, LineDetector())
    assert obs.found and abs(obs.position_px - 200.3) < 0.5


def test_robust_uses_only_the_band_rows() -> None:
    img = frame(200.0, 30.0)
    img[:300, 500:540] = 0  # a black object ahead, outside the band
    assert abs(find_line_robust(img, LineDetector()).position_px - 200.0) < 0.5


def test_robust_follows_the_floor_when_the_light_dims() -> None:
    dim = tuple(0.6 * c for c in FLOOR)
    obs = find_line_robust(frame(300.7, 40.0, floor=dim, tape=(24, 24, 24)), LineDetector())
    assert obs.found and abs(obs.position_px - 300.7) < 0.5


def test_robust_min_contrast_decides_lost() -> None:
    faint = frame(300.0, 40.0, tape=(185, 185, 185))  # ~15 grey levels darker than the floor
    assert find_line_robust(faint, LineDetector(min_contrast=25.0)).found is False
    assert find_line_robust(faint, LineDetector(min_contrast=8.0)).found is True


def test_detect_line_dispatches_on_method() -> None:
    img = frame(333.77, 40.0)
    column = LineDetector(method="column")
    robust = LineDetector(method="robust")
    assert detect_line(img, column) == find_line_column(img, column.band, column.smoothing_px)
    assert detect_line(img, robust) == find_line_robust(img, robust)


def test_mean_and_channel_scaling_shortcuts_are_opencvs_bit_for_bit() -> None:
    """mean_rgb and scale_channels stand in for cv2.mean and cv2.multiply in the white-balance look
    (and read_floor): the same floats and bytes on row-strided bands of every size, or runs change."""
    from perception.line import mean_rgb, scale_channels

    rng = np.random.default_rng(7)
    reciprocal_differs = 0
    for trial in range(300):
        h, w = [(24, 640), (1, 1), (3, 17), (24, 641), (144, 640)][trial % 5]
        band = rng.integers(0, 256, (2 * h, w, 3), dtype=np.uint8)[::2]  # like sampled_rows: a strided view
        mask = (rng.random((h, w)) < rng.uniform(0.0, 1.0)).astype(np.uint8)
        assert tuple(mean_rgb(band, mask)) == cv2.mean(band, mask=mask)[:3]
        assert tuple(mean_rgb(band)) == cv2.mean(band)[:3]
        n = cv2.countNonZero(mask)
        sums = cv2.sumElems(cv2.bitwise_and(band, band, mask=mask))
        reciprocal_differs += any(n and s * (1.0 / n) != s / n for s in sums[:3])
        gains = tuple(float(g) for g in rng.uniform(0.5, 2.0, 3))
        assert np.array_equal(scale_channels(band, gains), cv2.multiply(band, gains + (0.0,), dtype=cv2.CV_8U))
    assert reciprocal_differs > 0  # the data tells sum * (1 / n) from sum / n


def test_a_vignetted_patch_balanced_to_grey_shows_no_line_at_the_image_edge() -> None:
    """A band all on a brightly lit yellow patch (a 1.34x warm step, calibrated lighting seed 28) is
    too saturated for the first look; the look balanced on the "floor" turns the patch grey, and the
    lens's vignetting (0.3) then darkens both image edges by ~45 levels: a dark run cut by the edge.
    Taken as the line, it sent the robot into a U-turn and round the loop backwards. A tape cut by one
    edge leaves floor at the other edge, so the balanced look takes a one-sided run only then."""
    from hal.sim.lighting import vignette_map

    fall_off = vignette_map(W, H, 0.3)[..., None]
    noise = np.random.default_rng(0).normal(0.0, 3.0, (H, W, 3))
    patch = np.clip(np.array([255.0, 241.0, 165.0]) * fall_off + noise, 0, 255).astype(np.uint8)
    assert not find_line_robust(patch, LineDetector()).found
    # the same lens over a warm-cast grey floor with the tape a little off centre: still found
    floor = np.clip(frame(400.0, floor=(196, 170, 140), tape=(80, 68, 56)).astype(float)
                    * fall_off, 0, 255).astype(np.uint8)
    seen = find_line_robust(floor, LineDetector())
    assert seen.found and seen.position_px == pytest.approx(400.0, abs=2.0)
    # and a tape cut by the image's edge (leaving a patch in a bend, the image world's office 10) is the
    # line: the other edge is floor, not as dark
    cut = find_line_robust(frame(8.0, floor=(196, 170, 140), tape=(80, 68, 56)), LineDetector())
    assert cut.found and cut.position_px < 20.0
