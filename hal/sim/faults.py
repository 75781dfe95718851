"""Injected simulator faults: what goes wrong with a real robot's floor, camera and wheels.

:class:`FaultInjector` reads ``sim.faults`` and acts at three places in the simulated backend:

- floor faults (stains, gaps in the tape, patches the camera does not see) repaint copies
  of the world's floor image once, at construction, so they cost nothing per frame;
- camera faults (dropouts, frozen and corrupted frames, sudden lighting steps) decide, per
  exposure, whether a frame arrives, which floor it shows, and how it is damaged;
- drive faults (kidnaps, wheel-slip bursts) act on the drive between integration steps.

Everything is deterministic for a given seed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from hal.base import GRAVITY
from hal.sim.config import SimFaults, SimSpec
from hal.sim.kinematics import DifferentialDrive, PoseTuple
from hal.sim.lighting import NEUTRAL, Multipliers
from hal.sim.world import World

#: A missed patch is hidden while the camera centre is this close to its centre: farther
#: than the camera can see it from, nearer than half the spacing of patches on a loop.
HIDE_RADIUS_M = 0.5


@dataclass(frozen=True)
class CaptureFaults:
    """What the faults do to one exposure."""

    scene: int = 0  # which floor it shows: 0 the world, i > 0 the world without missed patch i - 1
    light: Multipliers = NEUTRAL  # lighting steps, on top of the lighting schedule
    corrupt_rows: float = 0.0  # share of rows replaced by random bytes
    frozen: bool = False  # the camera repeats its previous image


NO_FAULTS = CaptureFaults()


# ------------------------------------------------------------------ geometry


def point_at(world: World, s: float) -> PoseTuple:
    """Pose on the tape centreline ``s`` metres along the loop from ``path[0]``, heading along it."""
    closed = np.vstack([world.path, world.path[:1]])
    s = float(np.mod(s, world.loop_length_m))
    i = int(np.clip(np.searchsorted(world.path_s, s, side="right") - 1, 0, len(closed) - 2))
    a, b = closed[i], closed[i + 1]
    seg = max(world.path_s[i + 1] - world.path_s[i], 1e-12)
    p = a + (b - a) * (s - world.path_s[i]) / seg
    return float(p[0]), float(p[1]), math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def centre_s(world: World, office: int) -> float:
    return next(p.centre_s for p in world.patches if p.office == office)


def between(world: World, office: int, at: float) -> float:
    """Arc length ``at`` (0..1) of the way from ``office``'s patch centre to the next office's."""
    n = len(world.patches)
    a, b = centre_s(world, office), centre_s(world, (office + 1) % n)
    return a + at * float(np.mod(b - a, world.loop_length_m) or world.loop_length_m)


#: The last few worlds' tape widths: a sweep's runs share a world, and measuring it is a pass over the
#: whole floor image (0.17 s of a soak run's 2.7). Each entry holds its world, so its id is not reused.
_TAPE_WIDTHS: dict[int, tuple[World, np.ndarray, bytes, float]] = {}


def tape_width_m(world: World, floor_rgb: np.ndarray, line_rgb: np.ndarray) -> float:
    """The tape's width, from the floor image: tape area over the length of tape not under patches."""
    key = np.asarray(floor_rgb, np.float32).tobytes() + np.asarray(line_rgb, np.float32).tobytes()
    kept = _TAPE_WIDTHS.get(id(world))
    if kept is not None and kept[0] is world and kept[1] is world.floor and kept[2] == key:
        return kept[3]
    width = _measure_tape_width(world, floor_rgb, line_rgb)
    if len(_TAPE_WIDTHS) >= 4:
        _TAPE_WIDTHS.clear()
    _TAPE_WIDTHS[id(world)] = (world, world.floor, key, width)
    return width


def _measure_tape_width(world: World, floor_rgb: np.ndarray, line_rgb: np.ndarray) -> float:
    f = world.floor.astype(np.float32)
    tape = np.linalg.norm(f - line_rgb, axis=2) < np.linalg.norm(f - floor_rgb, axis=2)
    tape &= world.office_label < 0
    covered = sum(world.office_at(x, y) is not None for x, y in world.path[::2]) * 2
    visible = world.loop_length_m * (1.0 - covered / max(len(world.path), 1))
    return float(tape.sum()) * world.metres_per_px**2 / max(visible, 1e-6)


def _polyline_px(world: World, s0: float, s1: float) -> np.ndarray:
    s = np.arange(s0, s1 + 1e-9, world.metres_per_px)
    xy = np.array([point_at(world, v)[:2] for v in s])
    return np.rint(world.to_px(xy) * 16).astype(np.int32)  # 4 fractional bits for cv2


def _stroke(shape: tuple[int, int], world: World, s0: float, s1: float, width_m: float) -> np.ndarray:
    """Mask of a band ``width_m`` wide along the tape from arc length s0 to s1."""
    mask = np.zeros(shape, np.uint8)
    thickness = max(1, int(round(width_m / world.metres_per_px)))
    cv2.polylines(mask, [_polyline_px(world, s0, s1)], False, 1, thickness, cv2.LINE_8, shift=4)
    return mask.astype(bool)


def _soften(floor: np.ndarray, region: np.ndarray, sigma_px: float) -> None:
    """Blur ``floor`` inside ``region`` (in place), as the world builders blur every edge."""
    if sigma_px <= 0 or not region.any():
        return
    blurred = cv2.GaussianBlur(floor, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE)
    floor[region] = blurred[region]


# ------------------------------------------------------------- floor faults


def paint_floor_faults(world: World, faults: SimFaults, palette: dict[str, list[float]], edge_blur_m: float) -> World:
    """A copy of ``world`` with its stains and tape gaps painted (no office labels change)."""
    if not faults.false_patches and not faults.line_gaps:
        return world
    floor = world.floor.copy()
    h, w = floor.shape[:2]
    free = world.office_label < 0
    floor_rgb = np.asarray(palette["floor"], np.float32)
    line_rgb = np.asarray(palette["line"], np.float32)
    blur_px = edge_blur_m / world.metres_per_px
    changed = np.zeros((h, w), bool)
    if faults.line_gaps:
        width = tape_width_m(world, floor_rgb, line_rgb) + 6 * edge_blur_m + 2 * world.metres_per_px
        for gap in faults.line_gaps:
            s = between(world, gap.after_office, gap.at)
            band = _stroke((h, w), world, s - gap.length_m / 2, s + gap.length_m / 2, width) & free
            floor[band] = np.rint(floor_rgb).astype(np.uint8)
            changed |= band
    yy, xx = np.mgrid[0:h, 0:w]
    cx, cy = world.origin_px
    for stain in faults.false_patches:
        x, y, heading = point_at(world, between(world, stain.after_office, stain.at))
        px, py = (xx - cx) * world.metres_per_px - x, (cy - yy) * world.metres_per_px - y
        c, s = math.cos(heading), math.sin(heading)
        rect = (np.abs(px * c + py * s) <= stain.length_m / 2) & (np.abs(-px * s + py * c) <= stain.width_m / 2)
        floor[rect & free] = np.rint(np.asarray(palette[stain.colour], np.float32)).astype(np.uint8)
        changed |= rect & free
    _soften(floor, cv2.dilate(changed.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool), blur_px)
    return dataclasses.replace(world, floor=floor)


def erase_patch(world: World, office: int, palette: dict[str, list[float]], edge_blur_m: float) -> World:
    """A copy of ``world`` where ``office``'s patch is bare floor with the tape running through."""
    floor = world.floor.copy()
    floor_rgb = np.asarray(palette["floor"], np.float32)
    line_rgb = np.asarray(palette["line"], np.float32)
    blur_px = edge_blur_m / world.metres_per_px
    grow = max(3, int(math.ceil(3 * blur_px)))
    region = cv2.dilate((world.office_label == office).astype(np.uint8), np.ones((2 * grow + 1,) * 2, np.uint8))
    region = region.astype(bool) & ~((world.office_label >= 0) & (world.office_label != office))
    floor[region] = np.rint(floor_rgb).astype(np.uint8)
    width = tape_width_m(world, floor_rgb, line_rgb)
    s = centre_s(world, office)
    tape = _stroke(region.shape, world, s - 1.0, s + 1.0, width) & region
    floor[tape] = np.rint(line_rgb).astype(np.uint8)
    _soften(floor, region, blur_px)
    return dataclasses.replace(world, floor=floor)


# ---------------------------------------------------------------- injector


#: Lifting a robot by hand: about 0.3 g up for the first 0.3 s, and again when it is caught on the way down.
LIFT_ACCEL, LIFT_JERK_S = 3.0, 0.3
IMU_NOISE = 0.05  # m/s^2 per axis (and a fifth of a degree of tilt)


class FaultInjector:
    """The fault schedule of one simulated run; :meth:`reset` starts it again."""

    def __init__(self, spec: SimSpec, world: World, *, seed: int = 0) -> None:
        self.spec = spec.faults
        self.world = paint_floor_faults(world, self.spec, spec.palette, spec.edge_blur_m)
        #: Extra floors, one per missed patch: scene i + 1 hides missed_patches[i].
        self.hidden_scenes = [erase_patch(self.world, m.office, spec.palette, spec.edge_blur_m)
                              for m in self.spec.missed_patches]
        self._hidden_at = [self._patch_xy(m.office) for m in self.spec.missed_patches]
        self._dropouts = [(d.at_s, d.at_s + d.duration_s) for d in self.spec.camera_dropouts]
        self._frozen = [(f.at_s, f.at_s + f.duration_s) for f in self.spec.frozen_frames]
        self._corrupt = [(c.at_s, c.at_s + c.duration_s, c.rows) for c in self.spec.corrupted_frames]
        self._light = [(x.at_s, math.inf if x.duration_s is None else x.at_s + x.duration_s,
                        tuple(x.gain * c for c in x.cast)) for x in self.spec.lighting_steps]
        #: Whether any fault acts on exposures (else :meth:`at_capture` need not be called).
        self.active = bool(self._frozen or self._corrupt or self._light or self.spec.missed_patches)
        self.seed = seed
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.seed = self.seed if seed is None else int(seed)
        self._kidnapped = ["waiting"] * len(self.spec.kidnaps)  # then "lifted", then "done"
        self._imu_rng = np.random.default_rng([self.seed, 7])
        self._passes = [0] * len(self.spec.missed_patches)
        self._near = [False] * len(self.spec.missed_patches)
        #: (time, kind, detail) of every fault that acted, for tests and reports.
        self.log: list[tuple[float, str, str]] = []

    def _patch_xy(self, office: int) -> tuple[float, float]:
        return next(p.centre_xy for p in self.world.patches if p.office == office)

    # ------------------------------------------------------------- camera

    def drops(self, stamp: float) -> bool:
        """No frame is delivered for an exposure at ``stamp`` (camera dropout)."""
        return any(a <= stamp < b for a, b in self._dropouts)

    def at_capture(self, stamp: float, camera_xy: tuple[float, float]) -> CaptureFaults:
        """The faults acting on the exposure at ``stamp`` with the camera centre over ``camera_xy``."""
        if not self.active:
            return NO_FAULTS
        scene = 0
        for i, (m, (px, py)) in enumerate(zip(self.spec.missed_patches, self._hidden_at)):
            near = math.hypot(camera_xy[0] - px, camera_xy[1] - py) < HIDE_RADIUS_M
            if near and not self._near[i]:
                self._passes[i] += 1
                if self._passes[i] in m.passes:
                    self.log.append((stamp, "missed_patch", f"office {m.office} pass {self._passes[i]}"))
            self._near[i] = near
            if near and scene == 0 and self._passes[i] in m.passes:
                scene = i + 1
        light = NEUTRAL
        for a, b, mult in self._light:
            if a <= stamp < b:
                light = (light[0] * mult[0], light[1] * mult[1], light[2] * mult[2])
        rows = max((r for a, b, r in self._corrupt if a <= stamp < b), default=0.0)
        frozen = any(a <= stamp < b for a, b in self._frozen)
        return CaptureFaults(scene, light, rows, frozen)

    def corrupt(self, image: np.ndarray, index: int, rows: float) -> np.ndarray:
        """A copy of ``image`` with one band of ``rows`` of its height replaced by random bytes."""
        rng = np.random.default_rng([self.seed, index, 0xC0])
        h = image.shape[0]
        band = max(1, int(round(rows * h)))
        top = int(rng.integers(0, h - band + 1))
        out = image.copy()
        out[top:top + band] = rng.integers(0, 256, (band, *image.shape[1:]), dtype=np.uint8)
        out.flags.writeable = False
        return out

    # --------------------------------------------------------------- imu

    def imu(self, t: float) -> tuple[float, tuple[float, float, float]]:
        """(tilt rad, accelerometer m/s^2) at ``t``: level and still, unless lifted by a kidnap.

        In the air the body is tilted (gravity shows on the y axis) and, for the first and
        last LIFT_JERK_S, accelerates up then is caught again on the way down.
        """
        tilt, lift = 0.0, 0.0
        for k in self.spec.kidnaps:
            if k.lift_s > 0 and k.at_s <= t < k.at_s + k.lift_s:
                tilt = math.radians(k.tilt_deg)
                if t < k.at_s + LIFT_JERK_S or t >= k.at_s + k.lift_s - LIFT_JERK_S:
                    lift = LIFT_ACCEL
        noise = self._imu_rng.normal(0.0, IMU_NOISE, 4)
        tilt = abs(tilt + math.radians(0.2) * noise[3])
        accel = (float(noise[0]), GRAVITY * math.sin(tilt) + float(noise[1]),
                 GRAVITY * math.cos(tilt) + lift + float(noise[2]))
        return tilt, accel

    # -------------------------------------------------------------- drive

    def act_on_drive(self, t: float, drive: DifferentialDrive) -> None:
        """Before integrating from ``t``: kidnaps due by then, and the slip burst in force."""
        for i, k in enumerate(self.spec.kidnaps):
            if self._kidnapped[i] == "done" or t < k.at_s:
                continue
            if self._kidnapped[i] == "waiting":
                self._kidnapped[i] = "lifted"
                drive.airborne = True
                self.log.append((t, "lifted", f"for {k.lift_s:g} s, tilted {k.tilt_deg:g} deg"))
            if t >= k.at_s + k.lift_s:
                self._kidnapped[i] = "done"
                drive.airborne = False
                drive.place(point_at(self.world, centre_s(self.world, k.to_office) - k.before_m))
                self.log.append((t, "kidnap", f"put down {k.before_m:g} m before office {k.to_office}"))
        burst = (0.0, 0.0)
        for s in self.spec.wheel_slips:
            if s.at_s <= t < s.at_s + s.duration_s:
                burst = (burst[0] + s.left, burst[1] + s.right)
        drive.slip_burst = burst

