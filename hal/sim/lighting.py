"""Light over time, the camera's colour response, and sensor noise, applied to rendered frames.

Why: colour classifiers that work under constant, noise-free light fail on the real robot.
Real cameras see washed-out colours (veiling glare, low saturation), white-balance casts,
exposure steps and slow drift, mains flicker under fluorescent tubes, and motion blur when
the exposure is long; the simulator reproduces them so that calibration is tested honestly.

A :class:`Light` is one instant of all that; named presets (``sunny``, ``cloudy``,
``night``, ``fluorescent``, ``neutral``) are typical rooms, and :class:`LightingSchedule`
blends between lights over a run. Applying a light costs one ``cv2.transform`` (a 3x4
colour matrix) per frame; noise is two saturating uint8 adds from a pre-generated bank.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass, field, replace
from typing import Iterator, Sequence

import cv2
import numpy as np

from hal.sim.config import Lighting, LightingStep

Multipliers = tuple[float, float, float]
NEUTRAL: Multipliers = (1.0, 1.0, 1.0)
#: Rec. 601 luma weights: what "grey" means when the camera desaturates.
LUMA = np.array([0.299, 0.587, 0.114])
#: Mains flicker of fluorescent tubes: twice the 50 Hz mains frequency.
FLICKER_HZ = 100.0


@dataclass(frozen=True)
class Light:
    """The light on the floor and the camera's colour response at one instant.

    ``gain`` x ``cast`` are per-channel multipliers (exposure, light level, white-balance
    error); ``flare`` is veiling glare added to every pixel (grey levels, tinted by the
    cast), which washes colours out; ``saturation`` < 1 pulls colours towards grey, as cheap
    cameras do in dim light; ``exposure_s`` sets motion blur; ``flicker`` is the light's
    modulation depth at 100 Hz (fluorescent tubes), seen through the exposure.

    A Light iterates as its three multipliers, so code that only needs gain x cast can use
    it wherever a :data:`Multipliers` tuple is expected.
    """

    gain: float = 1.0
    cast: Multipliers = NEUTRAL
    flare: float = 0.0
    saturation: float = 1.0
    exposure_s: float = 0.0
    flicker: float = 0.0
    _mult: Multipliers = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_mult", tuple(self.gain * c for c in self.cast))

    @classmethod
    def of(cls, value: "Light | Sequence[float]") -> "Light":
        """A Light as is; plain (r, g, b) multipliers as a Light with only gain x cast."""
        if isinstance(value, Light):
            return value
        r, g, b = (float(v) for v in value)
        return cls(1.0, (r, g, b))

    @property
    def multipliers(self) -> Multipliers:
        return self._mult

    def __iter__(self) -> Iterator[float]:
        return iter(self._mult)

    def __len__(self) -> int:
        return 3

    def __getitem__(self, i: int) -> float:
        return self._mult[i]

    @property
    def is_plain(self) -> bool:
        """Only per-channel multipliers: no glare, no desaturation (the cheap diagonal path)."""
        return self.flare == 0.0 and self.saturation == 1.0

    def scaled(self, gain: float = 1.0, cast: Sequence[float] = NEUTRAL) -> "Light":
        """This light with its gain and cast multiplied (e.g. a sudden change on top of it)."""
        return replace(self, gain=self.gain * gain, cast=_cast(tuple(a * b for a, b in zip(self.cast, cast))))

    def blend(self, other: "Light", a: float) -> "Light":
        """Linear blend: ``a`` = 0 is this light, 1 is ``other``."""
        if a <= 0.0:
            return self
        if a >= 1.0:
            return other

        def mix(x: float, y: float) -> float:
            return x + (y - x) * a

        return Light(
            mix(self.gain, other.gain),
            _cast(tuple(mix(x, y) for x, y in zip(self.cast, other.cast))),
            mix(self.flare, other.flare),
            mix(self.saturation, other.saturation),
            mix(self.exposure_s, other.exposure_s),
            mix(self.flicker, other.flicker),
        )

    def flicker_factor(self, t: float) -> float:
        """Brightness of a frame exposed at ``t`` relative to the mean light.

        The exposure integrates the 100 Hz modulation: a 10 ms exposure (one period) sees
        none of it, a very short one all of it (a sinc).
        """
        if self.flicker == 0.0:
            return 1.0
        x = FLICKER_HZ * self.exposure_s
        seen = 1.0 if x == 0.0 else math.sin(math.pi * x) / (math.pi * x)
        return 1.0 + self.flicker * seen * math.cos(2.0 * math.pi * FLICKER_HZ * t)

    def matrix(self, flicker: float = 1.0) -> np.ndarray:
        """The 3x4 colour transform [M | offset] for ``cv2.transform`` on RGB pixels (read-only).

        Made once per light and flicker factor: a steady light renders every frame with the same one.
        """
        return _light_matrix(self, flicker)

    def _matrix(self, flicker: float) -> np.ndarray:
        diag = np.diag(np.asarray(self.multipliers) * flicker)
        s = self.saturation
        desaturate = s * np.eye(3) + (1.0 - s) * np.outer(np.ones(3), LUMA)
        offset = self.flare * flicker * np.asarray(self.cast)
        out = np.column_stack([desaturate @ diag, offset])
        out.flags.writeable = False
        return out


@functools.lru_cache(maxsize=64)
def _light_matrix(light: Light, flicker: float) -> np.ndarray:
    return light._matrix(flicker)


#: Typical rooms, relative to the light the sim palette describes (``neutral``). The casts
#: are what a camera's auto white balance leaves behind, not the raw colour of the light.
PRESETS: dict[str, Light] = {
    # the light the palette was measured under
    "neutral": Light(exposure_s=0.010),
    # sun through windows: bright, glare washes colours out, a short exposure
    "sunny": Light(gain=1.10, cast=(1.03, 1.00, 0.95), flare=14.0, saturation=0.90, exposure_s=0.004),
    # overcast daylight: dimmer and bluish
    "cloudy": Light(gain=0.80, cast=(0.94, 1.00, 1.07), flare=5.0, saturation=0.95, exposure_s=0.012),
    # lamps at night: dim, warm, desaturated, a long exposure (motion blur)
    "night": Light(gain=0.55, cast=(1.08, 1.00, 0.86), saturation=0.85, exposure_s=0.033),
    # fluorescent tubes: greenish, short exposure, so their 100 Hz flicker shows frame to frame
    "fluorescent": Light(gain=0.95, cast=(0.96, 1.04, 0.97), flare=3.0, saturation=0.95, exposure_s=0.005,
                         flicker=0.10),
}


@dataclass(frozen=True)
class _Segment:
    """From ``at_s`` the light blends from ``start`` to ``end`` over ``ramp_s``."""

    at_s: float
    ramp_s: float
    start: Light
    end: Light

    def value(self, t: float) -> Light:
        if self.ramp_s <= 0.0 or t >= self.at_s + self.ramp_s:
            return self.end
        return self.start.blend(self.end, max(0.0, (t - self.at_s) / self.ramp_s))


class LightingSchedule:
    """The :class:`Light` at any simulated time.

    The light is a base (a preset, or the neutral defaults) scaled by a gain and a cast. A
    change starts from whatever the light is at its ``at_s`` (even mid-ramp) and blends
    linearly to its target over ``ramp_s`` (a step when 0). A change naming a preset
    switches the base (its gain and cast then scale the preset's); one without keeps the
    base, sets the gain, and ``cast: None`` keeps the cast the previous change was heading to.
    """

    def __init__(self, lighting: Lighting) -> None:
        base = PRESETS[lighting.preset] if lighting.preset else Light()
        cast = _cast(lighting.cast)
        self._initial = base.scaled(lighting.gain, cast)
        self._segments: list[_Segment] = []
        self._starts: list[float] = []
        for change in sorted(lighting.changes, key=lambda c: c.at_s):
            start = self._state(change.at_s)
            base, cast = _next_base(change, base, cast)
            self._segments.append(_Segment(change.at_s, change.ramp_s, start, base.scaled(change.gain, cast)))
            self._starts.append(change.at_s)

    def _state(self, t: float) -> Light:
        i = bisect.bisect_right(self._starts, t) - 1
        return self._initial if i < 0 else self._segments[i].value(t)

    def light(self, t: float) -> Light:
        return self._state(t)

    def multipliers(self, t: float) -> Light:
        """The light at ``t`` (it also reads as its per-channel multipliers, gain x cast)."""
        return self._state(t)


def _next_base(change: LightingStep, base: Light, cast: Multipliers) -> tuple[Light, Multipliers]:
    """The base light and relative cast a change heads to."""
    if change.preset is not None:
        return PRESETS[change.preset], _cast(change.cast) if change.cast is not None else NEUTRAL
    return base, _cast(change.cast) if change.cast is not None else cast


def _cast(values: Sequence[float]) -> Multipliers:
    return float(values[0]), float(values[1]), float(values[2])


def apply_lighting(
    image: np.ndarray, light: "Light | Multipliers", dst: np.ndarray | None = None, *, flicker: float = 1.0
) -> np.ndarray:
    """A uint8 RGB image under ``light``, rounded and saturated.

    One ``cv2.transform``: about 0.16 ms for 640x480 on two cores, whether the matrix is
    diagonal (gain and cast only) or full (glare and desaturation too).
    """
    return cv2.transform(image, Light.of(light).matrix(flicker), dst=dst)


def lit_colour(rgb: Sequence[float], light: "Light | Multipliers", *, flicker: float = 1.0) -> tuple[int, int, int]:
    """One colour under ``light`` (same rounding and saturation as :func:`apply_lighting`)."""
    m = Light.of(light).matrix(flicker)
    out = m[:, :3] @ np.asarray(rgb, dtype=np.float64) + m[:, 3]
    return tuple(int(v) for v in np.clip(np.rint(out), 0, 255))  # type: ignore[return-value]


def vignette_map(width: int, height: int, strength: float) -> np.ndarray:
    """(H, W) float32 relative brightness: 1 at the centre, 1 - ``strength`` in the corners.

    A quadratic fall-off in the distance from the centre (the cos^4 law's first term, which
    is what cheap wide-angle lenses show after their own partial correction).
    """
    xs = (np.arange(width, dtype=np.float64) - (width - 1) / 2.0) / max((width - 1) / 2.0, 1.0)
    ys = (np.arange(height, dtype=np.float64) - (height - 1) / 2.0) / max((height - 1) / 2.0, 1.0)
    aspect = (height / width) ** 2
    r2 = (xs[None, :] ** 2 + aspect * ys[:, None] ** 2) / (1.0 + aspect)
    return (1.0 - strength * r2).astype(np.float32)


def motion_kernel(dx: float, dy: float) -> np.ndarray | None:
    """A normalised line kernel for a blur of (dx, dy) pixels; None if under half a pixel."""
    length = math.hypot(dx, dy)
    if length < 0.5:
        return None
    half = int(math.ceil(length / 2.0))
    size = 2 * half + 1
    kernel = np.zeros((size, size), np.float32)
    steps = max(2, int(math.ceil(length * 2)) + 1)
    for a in np.linspace(-0.5, 0.5, steps):  # sample the segment densely, bilinear splat
        x, y = half + a * dx, half + a * dy
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        for yy, xx, w in ((y0, x0, (1 - fx) * (1 - fy)), (y0, x0 + 1, fx * (1 - fy)),
                          (y0 + 1, x0, (1 - fx) * fy), (y0 + 1, x0 + 1, fx * fy)):
            if 0 <= yy < size and 0 <= xx < size:
                kernel[yy, xx] += w
    return kernel / kernel.sum()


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
