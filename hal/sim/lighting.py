"""Lighting over time and sensor noise, applied to rendered frames cheaply.

Why: colour classifiers that work under constant, noise-free light fail on the real robot
(exposure drift, white-balance casts, sensor noise), so the simulator reproduces them.
Both effects cost well under a millisecond per 640x480 frame: lighting is one diagonal colour
transform, noise is two saturating uint8 adds from a pre-generated bank.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import cv2
import numpy as np

from missions.schema import Lighting

Multipliers = tuple[float, float, float]
NEUTRAL: Multipliers = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class _Segment:
    """From ``at_s`` the light blends from ``start`` to ``end`` (gain, cast) over ``ramp_s``."""

    at_s: float
    ramp_s: float
    start: tuple[float, Multipliers]
    end: tuple[float, Multipliers]

    def value(self, t: float) -> tuple[float, Multipliers]:
        if self.ramp_s <= 0.0 or t >= self.at_s + self.ramp_s:
            return self.end
        a = max(0.0, (t - self.at_s) / self.ramp_s)
        (g0, c0), (g1, c1) = self.start, self.end
        cast = tuple(x0 + (x1 - x0) * a for x0, x1 in zip(c0, c1))
        return g0 + (g1 - g0) * a, cast  # type: ignore[return-value]


class LightingSchedule:
    """Per-channel multipliers (gain x cast) at any simulated time.

    A change starts from whatever the light is at its ``at_s`` (even mid-ramp) and blends
    linearly to its gain and cast over ``ramp_s`` (a step when 0); ``cast: None`` keeps the
    cast the previous change was heading to.
    """

    def __init__(self, lighting: Lighting) -> None:
        self._initial: tuple[float, Multipliers] = (float(lighting.gain), _cast(lighting.cast))
        self._segments: list[_Segment] = []
        self._starts: list[float] = []
        target_cast = self._initial[1]
        for change in sorted(lighting.changes, key=lambda c: c.at_s):
            start = self._state(change.at_s)
            if change.cast is not None:
                target_cast = _cast(change.cast)
            self._segments.append(_Segment(change.at_s, change.ramp_s, start, (float(change.gain), target_cast)))
            self._starts.append(change.at_s)

    def _state(self, t: float) -> tuple[float, Multipliers]:
        i = bisect.bisect_right(self._starts, t) - 1
        return self._initial if i < 0 else self._segments[i].value(t)

    def multipliers(self, t: float) -> Multipliers:
        gain, cast = self._state(t)
        return gain * cast[0], gain * cast[1], gain * cast[2]


def _cast(values: list[float] | tuple[float, ...]) -> Multipliers:
    return float(values[0]), float(values[1]), float(values[2])


def apply_lighting(image: np.ndarray, multipliers: Multipliers, dst: np.ndarray | None = None) -> np.ndarray:
    """Scale each RGB channel of a uint8 image, rounded and saturated.

    ``cv2.transform`` with a diagonal matrix: about 0.16 ms for 640x480 on two cores, against
    0.4 ms for a per-channel ``cv2.LUT`` and 1.7 ms for ``cv2.multiply`` by a scalar tuple.
    """
    return cv2.transform(image, np.diag(np.asarray(multipliers, dtype=np.float64)), dst=dst)


def lit_colour(rgb: tuple[int, int, int], multipliers: Multipliers) -> tuple[int, int, int]:
    """One colour under the given light (same rounding and saturation as :func:`apply_lighting`)."""
    return tuple(int(np.clip(np.rint(c * m), 0, 255)) for c, m in zip(rgb, multipliers))  # type: ignore[return-value]


def _mix64(z: int) -> int:
    """splitmix64 finaliser: decorrelates consecutive frame keys."""
    z = (z + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return z ^ (z >> 31)


class NoiseBank:
    """Per-pixel Gaussian noise from a few pre-generated frames, shifted per frame.

    Fresh noise per frame costs 4-13 ms; a window into one of ``frames`` padded frames at an
    offset chosen from the frame key gives a different pattern each frame for ~0.3 ms.
    Noise n is stored as uint8 parts max(n, 0) and max(-n, 0): one of them is zero per pixel,
    so add-then-subtract (both saturating) equals clip(image + n, 0, 255) exactly.
    """

    def __init__(
        self, height: int, width: int, sigma: float, rng: np.random.Generator, *, frames: int = 4, pad: int = 24
    ) -> None:
        self.shape = (height, width)
        self.sigma = float(sigma)
        self.pad = pad
        self._salt = int(rng.integers(0, 2**63))
        self._pos: list[np.ndarray] = []
        self._neg: list[np.ndarray] = []
        for _ in range(frames):
            n = rng.standard_normal((height + pad, width + pad, 3), dtype=np.float32) * np.float32(sigma)
            n = np.clip(np.rint(n), -255, 255).astype(np.int16)
            self._pos.append(np.clip(n, 0, 255).astype(np.uint8))
            self._neg.append(np.clip(-n, 0, 255).astype(np.uint8))

    def window(self, key: int) -> tuple[np.ndarray, np.ndarray]:
        """The (positive, negative) noise parts used for frame ``key`` (deterministic)."""
        z = _mix64(self._salt ^ (key & 0xFFFFFFFFFFFFFFFF))
        i = z % len(self._pos)
        dy = (z >> 8) % (self.pad + 1)
        dx = (z >> 24) % (self.pad + 1)
        h, w = self.shape
        return self._pos[i][dy : dy + h, dx : dx + w], self._neg[i][dy : dy + h, dx : dx + w]

    def add(self, image: np.ndarray, key: int, dst: np.ndarray | None = None) -> np.ndarray:
        """clip(image + noise_key, 0, 255) as uint8; a new array unless ``dst`` is given."""
        pos, neg = self.window(key)
        out = cv2.add(image, pos, dst=dst)
        return cv2.subtract(out, neg, dst=out)

    def noise(self, key: int) -> np.ndarray:
        """The signed int16 noise of frame ``key`` (for tests and analysis)."""
        pos, neg = self.window(key)
        return pos.astype(np.int16) - neg.astype(np.int16)
