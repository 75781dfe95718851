"""Random labs: ``sim.randomize: {seed: N, ...envelope overrides}`` draws a lab the simulator renders.

Why: every other figure is measured in worlds we drew, with colours and a camera we chose. A
random lab is drawn from an envelope of what real labs and cameras look like (settings:
:class:`hal.sim.config.Randomize`; every range below is one of its fields and can be overridden):

- **Floor** grey to beige and tinted: a grey level in ``floor_grey`` (140-200) plus a tint of
  ``floor_tint`` (0-14 RGB units of chroma) at a hue in ``floor_hue_deg`` (20-70: beige).
- **Tape** ``tape_width_m`` wide (15-50 mm), grey, ``tape_darkness`` (70-150) levels below the floor.
- **Patches** pale: each colour ``patch_distance`` (10-60 RGB units) from the floor, brighter or
  darker than it by ``patch_lightness`` (-30..+30 grey levels), with a chroma of ``patch_chroma``
  (8-45) at its name's hue moved up to ``hue_shift_deg`` (30 degrees) either way, as a camera's
  white balance moves them (blue reads lavender, yellow beige, orange salmon); any two patch
  colours at least ``min_patch_separation`` (18) apart. Names' hues: :data:`NAMED_HUES` (a colour
  not listed keeps its palette hue). Generated worlds draw the patch size from
  ``patch_length_m`` (0.3-0.5 m) and ``patch_width_m`` (0.4-0.6 m).
- **Camera**: ``robot.camera`` is declared with a lens preset from ``lens_presets`` (picam-v2,
  62.2 degrees; course-sim, 86 degrees) and a tilt in ``pitch_deg`` (60-90); the simulator renders
  the true camera, within ``mount_tolerance`` of the declared one (x, z 5 mm, tilt 2 degrees, field
  of view 1 degree); vignetting in ``vignetting`` (0-0.3), sensor noise in ``noise_sigma`` (2-4).
- **Exposure drift**: the picture's brightness wanders by up to ``exposure_drift`` (10%) either
  way, two slow waves of 20-120 s periods, on top of ``sim.lighting``.
- **Floor texture** (``texture``): speckle (per-pixel grain), seams (a grid of 3 mm darker lines
  0.3-1 m apart), scuffs (dark streaks) and glare spots (soft bright discs, fixed on the floor).

The same seed draws the same lab (each part from its own stream, so overriding one range leaves
the others' draws alone). :func:`randomized_spec` applies the palette, sizes, camera effects and
true camera to a :class:`~hal.sim.config.SimSpec` (its validator calls it);
:func:`declared_camera` is the ``robot.camera`` the mission layer declares;
:func:`paint_texture` runs where the world is built (:func:`hal.sim.worlds.build_world`) and
:func:`exposure_gain` where frames are lit (:class:`hal.sim.backend.SimBackend`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from hal.config import CAMERA_PRESETS, CameraDevice
from hal.sim.config import GeneratedWorld, Randomize, SimSpec

#: The hue (degrees, HSV) each map colour name is drawn around.
NAMED_HUES = {"red": 0.0, "orange": 25.0, "yellow": 55.0, "green": 125.0, "cyan": 185.0, "blue": 220.0,
              "purple": 280.0, "pink": 330.0}

_PALETTE, _CAMERA, _TEXTURE, _EXPOSURE = range(4)  # independent random streams of one seed


def _rng(r: Randomize, stream: int) -> np.random.Generator:
    return np.random.default_rng([r.seed, stream])


def _uniform(rng: np.random.Generator, bounds: list[float]) -> float:
    lo, hi = min(bounds), max(bounds)
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def chroma_rgb(magnitude: float, hue_deg: float) -> np.ndarray:
    """An RGB offset of zero mean, ``magnitude`` long, in the direction of ``hue_deg`` (HSV hues)."""
    h = math.radians(hue_deg)
    red = np.array([2.0, -1.0, -1.0]) / math.sqrt(6.0)
    green_blue = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
    return magnitude * (math.cos(h) * red + math.sin(h) * green_blue)


def _hue_of(rgb: list[float]) -> float:
    r, g, b = (float(c) / 255.0 for c in rgb)
    h, _, _ = __import__("colorsys").rgb_to_hsv(r, g, b)
    return 360.0 * h


def draw_palette(r: Randomize, palette: dict[str, list[float]]) -> dict[str, list[float]]:
    """Floor, tape and every other palette colour drawn from the envelope (see the module docstring)."""
    rng = _rng(r, _PALETTE)
    names = [k for k in palette if k not in ("floor", "line")]
    hues = {k: NAMED_HUES.get(k.lower(), _hue_of(palette[k])) for k in names}
    reach = max(r.patch_distance)
    if len(names) > 1 and 2.0 * reach < r.min_patch_separation:  # two colours within reach of one floor
        raise ValueError(  # are at most 2 x reach apart: say so now, not after 1000 x 1000 draws (~25 s)
            f"sim.randomize: no palette fits the envelope: patch colours at most patch_distance {reach:g} RGB "
            f"units from the floor are at most {2.0 * reach:g} apart, expected min_patch_separation <= "
            f"{2.0 * reach:g}, found {r.min_patch_separation:g}")
    for _ in range(1000):
        grey = _uniform(rng, r.floor_grey)
        floor = grey + chroma_rgb(_uniform(rng, r.floor_tint), _uniform(rng, r.floor_hue_deg))
        dark = min(_uniform(rng, r.tape_darkness), grey - 30.0)
        line = np.full(3, grey - dark) + rng.normal(0.0, 2.0, 3)
        colours: dict[str, np.ndarray] = {}
        for name in names:
            for _ in range(1000):
                offset = np.full(3, _uniform(rng, r.patch_lightness)) + chroma_rgb(
                    _uniform(rng, r.patch_chroma), hues[name] + rng.uniform(-r.hue_shift_deg, r.hue_shift_deg))
                if min(r.patch_distance) <= np.linalg.norm(offset) <= max(r.patch_distance):
                    break
            colours[name] = floor + offset
        rgb = {"floor": floor, "line": line, **colours}
        values = list(colours.values())
        apart = min((float(np.linalg.norm(a - b)) for i, a in enumerate(values) for b in values[i + 1:]),
                    default=math.inf)
        if apart >= r.min_patch_separation and all(np.all((v >= 5) & (v <= 250)) for v in rgb.values()):
            return {k: [float(round(c, 1)) for c in v] for k, v in rgb.items()}
    raise ValueError("sim.randomize: no palette in 1000 draws fits the envelope (patch colours too close together?)")


def declared_camera(r: Randomize, device: CameraDevice) -> CameraDevice:
    """``device`` with the lab's lens preset and declared tilt (what robot.camera says)."""
    rng = _rng(r, _CAMERA)
    preset = str(r.lens_presets[int(rng.integers(len(r.lens_presets)))])
    pitch = _uniform(rng, r.pitch_deg)
    data = device.model_dump(exclude={"preset", "hfov_deg", "mount"})
    mount = {**CAMERA_PRESETS[preset].get("mount", {}), "pitch_deg": min(pitch, 90.0)}
    return CameraDevice.model_validate({**data, "preset": preset, "mount": mount})


def true_camera(r: Randomize, declared: CameraDevice) -> dict[str, float]:
    """The camera the simulator renders: the declared one moved within the mount tolerance."""
    rng = _rng(r, _CAMERA)
    rng.integers(len(r.lens_presets)), _uniform(rng, r.pitch_deg)  # the declared draws come first
    tol, mount = r.mount_tolerance, declared.mount
    return {
        "x_m": mount.x_m + float(rng.uniform(-tol.x_m, tol.x_m)),
        "z_m": max(mount.z_m + float(rng.uniform(-tol.z_m, tol.z_m)), 0.02),
        "pitch_deg": min(mount.pitch_deg + float(rng.uniform(-tol.pitch_deg, tol.pitch_deg)), 90.0),
        "hfov_deg": declared.hfov_deg + float(rng.uniform(-tol.hfov_deg, tol.hfov_deg)),
    }


def randomized_spec(sim: SimSpec) -> SimSpec:
    """``sim`` with the lab drawn by ``sim.randomize`` (the same seed always gives the same spec)."""
    r = sim.randomize
    assert r is not None
    rng = _rng(r, _PALETTE + 100)
    update: dict[str, Any] = {
        "palette": draw_palette(r, dict(sim.palette)),
        "noise_sigma": _uniform(rng, r.noise_sigma),
    }
    camera: dict[str, Any] = {"vignetting": min(_uniform(rng, r.vignetting), 0.99)}
    camera.update(true_camera(r, declared_camera(r, CameraDevice())))
    update["camera"] = sim.camera.model_copy(update=camera)
    world_update = {"line_width_m": _uniform(rng, r.tape_width_m)}
    if isinstance(sim.world, GeneratedWorld):
        world_update.update(patch_length_m=_uniform(rng, r.patch_length_m), patch_width_m=_uniform(rng, r.patch_width_m))
        update["world"] = sim.world.model_copy(update=world_update)
    return sim.model_copy(update=update)


def describe(sim: SimSpec, device: CameraDevice | None = None) -> dict[str, Any]:
    """The drawn lab in a few numbers (for benchmark tables and failure reports)."""
    r = sim.randomize
    assert r is not None
    declared = declared_camera(r, device or CameraDevice())
    floor = np.array(sim.palette["floor"])
    out: dict[str, Any] = {
        "seed": r.seed,
        "preset": declared.preset,
        "pitch_deg": round(declared.mount.pitch_deg, 1),
        "floor": [round(c) for c in sim.palette["floor"]],
        "line": [round(c) for c in sim.palette["line"]],
        "patch_distance": {k: round(float(np.linalg.norm(np.array(v) - floor)), 1)
                           for k, v in sim.palette.items() if k not in ("floor", "line")},
    }
    if isinstance(sim.world, GeneratedWorld):
        out.update(tape_mm=round(sim.world.line_width_m * 1000), patch_m=[round(sim.world.patch_length_m, 2),
                                                                         round(sim.world.patch_width_m, 2)])
    return out


def paint_texture(floor: np.ndarray, metres_per_px: float, r: Randomize) -> np.ndarray:
    """``floor`` (H, W, 3 uint8) with speckle, seams, scuffs and glare spots (a new array)."""
    t, rng = r.texture, _rng(r, _TEXTURE)
    h, w = floor.shape[:2]
    delta = np.zeros((h, w), np.float32)
    # seams: a grid of thin darker lines at a random offset and angle
    spacing = _uniform(rng, t.seam_spacing_m) / metres_per_px
    dark = _uniform(rng, t.seam_darkness)
    if dark > 0 and spacing > 2:
        angle = rng.uniform(0.0, math.pi / 2)
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        a = u * math.cos(angle) + v * math.sin(angle) + rng.uniform(0, spacing)
        b = -u * math.sin(angle) + v * math.cos(angle) + rng.uniform(0, spacing)
        half = max(0.0015 / metres_per_px, 0.5)
        on = (np.abs(np.mod(a, spacing) - spacing / 2) > spacing / 2 - half) | \
             (np.abs(np.mod(b, spacing) - spacing / 2) > spacing / 2 - half)
        delta[on] -= dark
    # scuffs: dark streaks
    for _ in range(int(round(_uniform(rng, t.scuffs)))):
        centre = (float(rng.uniform(0, w)), float(rng.uniform(0, h)))
        axes = (max(rng.uniform(0.025, 0.15) / metres_per_px, 1.0), max(rng.uniform(0.005, 0.015) / metres_per_px, 1.0))
        mask = np.zeros((h, w), np.uint8)
        cv2.ellipse(mask, (round(centre[0]), round(centre[1])), (round(axes[0]), round(axes[1])),
                    float(rng.uniform(0, 180)), 0, 360, 1, -1)
        delta[mask > 0] -= _uniform(rng, t.scuff_darkness)
    # glare spots: soft bright discs
    for _ in range(int(round(_uniform(rng, t.glare_spots)))):
        cx, cy = float(rng.uniform(0, w)), float(rng.uniform(0, h))
        radius = rng.uniform(0.05, 0.15) / metres_per_px
        x0, x1 = int(max(cx - 3 * radius, 0)), int(min(cx + 3 * radius + 1, w))
        y0, y1 = int(max(cy - 3 * radius, 0)), int(min(cy + 3 * radius + 1, h))
        if x1 <= x0 or y1 <= y0:
            continue
        v, u = np.mgrid[y0:y1, x0:x1].astype(np.float32)
        delta[y0:y1, x0:x1] += _uniform(rng, t.glare_brightness) * np.exp(-((u - cx) ** 2 + (v - cy) ** 2) / (2 * radius**2))
    speckle = _uniform(rng, t.speckle)
    out = floor.astype(np.float32) + delta[..., None]
    if speckle > 0:
        out += rng.normal(0.0, speckle, (h, w, 1)).astype(np.float32)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def exposure_gain(r: Randomize) -> Callable[[float], float]:
    """The auto-exposure's brightness factor over simulated time ``t`` (1 = the palette's light)."""
    rng = _rng(r, _EXPOSURE)
    periods, phases, weights = rng.uniform(20.0, 120.0, 2), rng.uniform(0.0, 2 * math.pi, 2), rng.uniform(0.3, 1.0, 2)
    weights = weights / weights.sum()

    def gain(t: float) -> float:
        return 1.0 + r.exposure_drift * float(np.sum(weights * np.sin(2 * math.pi * t / periods + phases)))

    return gain
