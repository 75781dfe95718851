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

import numpy as np

SAMPLE_STEP = 8  # every 8th row and column for the frozen test
GARBLED_ROW_STEP = 16  # every 16th row for the garbled test: a garbled band of 1/30 of the height is seen
GARBLED_DIFF = 30.0  # mean |difference| of pixels two columns apart above which a row is garbage


def signature(image: np.ndarray) -> np.ndarray:
    """A sparse sample of the image's pixels (a copy) to compare the next frame with."""
    return image[::SAMPLE_STEP, ::SAMPLE_STEP].copy()


def same_image(image: np.ndarray, previous: np.ndarray | None) -> bool:
    """Whether ``image`` repeats the frame whose :func:`signature` is ``previous``."""
    if previous is None:
        return False
    sample = image[::SAMPLE_STEP, ::SAMPLE_STEP]
    return sample.shape == previous.shape and bool(np.array_equal(sample, previous))


def garbled_rows(image: np.ndarray) -> float:
    """Share of sampled rows (every 16th, green channel) that look like random bytes, not a floor."""
    rows = image[::GARBLED_ROW_STEP, :, 1]
    a = rows[:, :-2:2].astype(np.int16)
    b = rows[:, 2::2].astype(np.int16)
    n = min(a.shape[1], b.shape[1])
    if n == 0:
        return 0.0
    roughness = np.abs(a[:, :n] - b[:, :n]).mean(axis=1)
    return float(np.mean(roughness > GARBLED_DIFF))
