"""Is a camera frame usable? Cheap checks for a frozen and for a garbled camera.

- Frozen: a stuck camera driver keeps publishing its last image with new stamps. A live
  sensor's noise makes two real frames differ almost everywhere, so equality of a sparse
  sample of pixels (1 in 64) is enough to tell, at a few microseconds per frame.
- Garbled: a torn or corrupted transfer puts random bytes into rows of the image.
  Neighbouring pixels of a real floor image differ by a few grey levels (sensor noise,
  blurred edges); random bytes differ by 85 on average. One garbled sampled row condemns
  the frame: nothing in it can be trusted. Both tests cost tens of microseconds.

Pure functions over RGB ``uint8`` (H, W, 3) arrays; no I/O.
"""

from __future__ import annotations

import cv2
import numpy as np

SAMPLE_STEP = 8  # every 8th row and column for the frozen test
GARBLED_ROW_STEP = 16  # every 16th row for the garbled test: a garbled band of 1/30 of the height is seen
GARBLED_DIFF = 30.0  # mean |difference| of pixels two columns apart above which a row is garbage


def signature(image: np.ndarray) -> np.ndarray:
    """A sparse sample of the image's pixels (a copy) to compare the next frame with."""
    return image[::SAMPLE_STEP, ::SAMPLE_STEP].copy()


def same_image(image: np.ndarray, previous: np.ndarray | None) -> bool:
    """Whether ``image`` repeats the frame whose :func:`signature` is ``previous``."""
    return same_signature(image[::SAMPLE_STEP, ::SAMPLE_STEP], previous)


def same_signature(sample: np.ndarray, previous: np.ndarray | None) -> bool:
    """Whether two :func:`signature` samples are the same (a caller that keeps the new frame's sample
    as the next signature takes it once: the sparse gather costs as much as the comparison)."""
    return previous is not None and sample.shape == previous.shape and bool(np.array_equal(sample, previous))


def garbled_rows(image: np.ndarray) -> float:
    """Share of sampled rows (every 16th, green channel) that look like random bytes, not a floor.

    A row's roughness is the mean absolute difference of pixels two columns apart, compared as its
    exact integer sum against GARBLED_DIFF times their count (uint8 frames; the same verdicts as
    the mean, about half the time).
    """
    rows = image[::GARBLED_ROW_STEP, :, 1]
    a, b = rows[:, :-2:2], rows[:, 2::2]
    n = min(a.shape[1], b.shape[1])
    if n == 0:
        return 0.0
    if image.dtype != np.uint8:
        roughness = np.abs(a[:, :n].astype(np.int16) - b[:, :n].astype(np.int16)).mean(axis=1)
        return float(np.mean(roughness > GARBLED_DIFF))
    diff = cv2.absdiff(np.ascontiguousarray(a[:, :n]), np.ascontiguousarray(b[:, :n]))
    sums = cv2.reduce(diff, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    return np.count_nonzero(sums > GARBLED_DIFF * n) / sums.size
