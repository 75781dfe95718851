"""The simulated robot: drive physics, a lazily rendered floor camera, lighting and faults.

Why lazy rendering: the runner ticks at 20 Hz while the camera runs at 30 fps, and only the
newest frame is ever read; rendering on read keeps the simulator far faster than real time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from hal.base import Backend, Frame, GroundTruth, Odometry, Pose
from hal.sim.camera import PinholeCamera, PoseTuple
from hal.sim.kinematics import DifferentialDrive
from hal.sim.lighting import NEUTRAL, LightingSchedule, Multipliers, NoiseBank, apply_lighting, lit_colour
from hal.sim.world import World
from missions.errors import BackendError
from missions.schema import SimSpec

_EPS = 1e-9


def render_scale(camera: PinholeCamera, metres_per_px: float) -> int:
    """1, 2 or 4: how much coarser than the image the warp may run without losing floor detail.

    The finest floor detail is one floor-image pixel; sampling it every half pixel or finer
    is enough. The footprint of an image pixel on the floor is largest at the top row.
    """
    pose = (0.0, 0.0, 0.0)
    rows = [max(camera.sky_rows, 0), camera.height - 1]
    worst = 0.0
    for v in rows:
        a = camera.image_to_floor(np.array([[camera.cx, v], [camera.cx + 1.0, v], [camera.cx, v + 1.0]]), pose)
        if not np.all(np.isfinite(a)):
            return 1
        step = max(float(np.linalg.norm(a[1] - a[0])), float(np.linalg.norm(a[2] - a[0])))
        worst = max(worst, step / metres_per_px)
    for scale in (4, 2):
        if worst * scale <= 0.5:
            return scale
    return 1


@dataclass(frozen=True)
class _Capture:
    """A camera exposure: which one, when, and where the robot truly was."""

    index: int
    stamp: float
    pose: PoseTuple


class FloorRenderer:
    """One warp of the floor image per frame, then lighting, then noise.

    With steady lighting the lit floor is cached, so lighting costs nothing per frame; while
    the light changes every frame it is applied to the warped frame instead.

    When the camera magnifies the floor image a lot (the default down-looking camera sees
    0.26 mm per pixel of a 4 mm/px floor), the warp runs at 1/2 or 1/4 of the resolution and
    is upsampled bilinearly: the floor texture has no detail the full-size warp could show,
    and the warp is the simulator's biggest cost.
    """

    def __init__(self, world: World, camera: PinholeCamera, floor_rgb: tuple[int, int, int]) -> None:
        self.world = world
        self.camera = camera
        self.floor = np.ascontiguousarray(world.floor, dtype=np.uint8)
        self.floor_rgb = floor_rgb
        self.scale = render_scale(camera, world.metres_per_px)
        s = self.scale
        self._small_size = (-(-camera.width // s), -(-camera.height // s))
        # small-image pixel -> full-image pixel, with OpenCV's pixel-centre convention of resize
        self._small_to_full = np.array([[s, 0.0, (s - 1) / 2.0], [0.0, s, (s - 1) / 2.0], [0.0, 0.0, 1.0]])
        self._small = np.empty((self._small_size[1], self._small_size[0], 3), np.uint8)
        self._buffer = np.empty((camera.height, camera.width, 3), np.uint8)
        self._lit_buffer = np.empty_like(self._buffer)
        self._last_multipliers: Multipliers | None = None
        self._lit_key: Multipliers = NEUTRAL
        self._lit_floor = self.floor
        self._lit_rgb = floor_rgb

    def render(self, pose: PoseTuple, multipliers: Multipliers, noise: NoiseBank | None, key: int) -> np.ndarray:
        """A new read-only RGB frame of the floor seen from ``pose``."""
        steady = multipliers == NEUTRAL or multipliers == self._last_multipliers
        self._last_multipliers = multipliers
        if steady:
            src, border = self._lit(multipliers)
        else:
            src, border = self.floor, self.floor_rgb
        to_image = self.camera.floor_image_homography(pose, self.world.metres_per_px, self.world.origin_px)
        image_to_floor = np.linalg.inv(to_image)
        if self.scale == 1:
            cv2.warpPerspective(src, image_to_floor, (self.camera.width, self.camera.height), dst=self._buffer,
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=border)
        else:
            cv2.warpPerspective(src, image_to_floor @ self._small_to_full, self._small_size, dst=self._small,
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=border)
            cv2.resize(self._small, (self.camera.width, self.camera.height), dst=self._buffer,
                       interpolation=cv2.INTER_LINEAR)
        sky = self.camera.sky_rows
        if sky:
            self._buffer[:sky] = border
        shown = self._buffer if steady else apply_lighting(self._buffer, multipliers, dst=self._lit_buffer)
        out = noise.add(shown, key) if noise is not None else shown.copy()
        out.flags.writeable = False
        return out

    def _lit(self, multipliers: Multipliers) -> tuple[np.ndarray, tuple[int, int, int]]:
        if multipliers != self._lit_key:
            if multipliers == NEUTRAL:
                self._lit_floor, self._lit_rgb = self.floor, self.floor_rgb
            else:
                self._lit_floor = apply_lighting(self.floor, multipliers)
                self._lit_rgb = lit_colour(self.floor_rgb, multipliers)
            self._lit_key = multipliers
        return self._lit_floor, self._lit_rgb


class SimBackend(Backend):
    """A TurtleBot3 Waffle Pi on a simulated floor; time passes only in :meth:`advance`."""

    def __init__(self, world: World, spec: SimSpec, *, seed: int = 0, realtime: bool = False) -> None:
        self.world = world
        self.spec = spec
        self.realtime = realtime
        self.max_linear = spec.drive.max_linear
        self.max_angular = spec.drive.max_angular
        self.camera = PinholeCamera.from_spec(spec.camera)
        self.lighting = LightingSchedule(spec.lighting)
        self._renderer = FloorRenderer(world, self.camera, _floor_rgb(world, spec))
        self._fps = float(spec.camera.fps)
        self._dropouts = [(d.at_s, d.at_s + d.duration_s) for d in spec.faults.camera_dropouts]
        self._noise: NoiseBank | None = None
        self._noise_seed: int | None = None
        self._running = False
        self._closed = False
        self.command_log: list[tuple[float, float, float]] = []
        self.seed = int(seed)
        self.reset(seed)

    # ------------------------------------------------------------- lifecycle

    def reset(self, seed: int | None = None) -> None:
        """Back to the start pose at time 0 with fresh odometry; ``None`` keeps the seed."""
        self.seed = self.seed if seed is None else int(seed)
        drive_seq, noise_seq = np.random.SeedSequence(self.seed).spawn(2)
        self._drive = DifferentialDrive(self.spec.drive, np.random.default_rng(drive_seq), self.world.start_pose)
        if self.spec.noise_sigma > 0 and self._noise_seed != self.seed:
            cam = self.spec.camera
            self._noise = NoiseBank(cam.height, cam.width, self.spec.noise_sigma, np.random.default_rng(noise_seq))
            self._noise_seed = self.seed
        self._t = 0.0
        self._t_carry = 0.0  # Kahan compensation of the clock
        self._next_capture = 0
        self._captured = 0
        self._capture: _Capture | None = None
        self._frame: Frame | None = None
        self.command_log = []
        self._wall_start = time.monotonic()
        if self._running:
            self._take_captures_until(0.0)

    def start(self) -> None:
        """Begin (from a fresh state if time has passed or the robot was closed); frame t=0 is ready."""
        if self._running and self._t == 0.0:
            return
        if self._closed or self._t > 0.0:
            self.reset()
        self._running = True
        self._closed = False
        self._wall_start = time.monotonic()
        self._take_captures_until(0.0)

    def close(self) -> None:
        if self._closed:
            return
        self.command(0.0, 0.0)
        self._running = False
        self._closed = True

    # ----------------------------------------------------------------- clock

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> None:
        """Integrate ``dt`` seconds, stopping at each camera exposure to note the pose."""
        if not self._running:
            raise BackendError("SimBackend.advance() called before start() or after close(); call start() first")
        if not dt >= 0.0:
            raise BackendError(f"SimBackend.advance() needs dt >= 0 seconds, got {dt!r}")
        t_end = self._add_time(dt)
        while (t_cap := self._next_capture / self._fps) <= t_end + _EPS:
            if t_cap > t_end:  # the tick ends on a frame instant up to rounding: snap to it
                t_end, self._t_carry = t_cap, 0.0
            self._drive.step(t_cap - self._t)
            self._t = max(self._t, t_cap)
            self._take_captures_until(t_cap)
        self._drive.step(t_end - self._t)
        self._t = t_end
        if self.realtime:
            self._pace()

    def _add_time(self, dt: float) -> float:
        """``now + dt`` with Kahan compensation, so 100 ticks of 0.05 s end at exactly 5.0 s."""
        y = dt - self._t_carry
        t = self._t + y
        self._t_carry = (t - self._t) - y
        return t

    def _pace(self) -> None:
        """Sleep so wall time keeps up with, never runs ahead of, simulated time."""
        remaining = self._wall_start + self._t - time.monotonic()
        if remaining > 0.0:
            time.sleep(remaining)

    # ---------------------------------------------------------------- camera

    def _take_captures_until(self, t: float) -> None:
        while self._next_capture / self._fps <= t + _EPS:
            stamp = self._next_capture / self._fps
            self._next_capture += 1
            if not any(a <= stamp < b for a, b in self._dropouts):
                self._captured += 1
                self._capture = _Capture(self._captured - 1, stamp, self._drive.true_pose)

    def latest_frame(self) -> Frame | None:
        """The newest capture, rendered on first read; the same Frame object until a newer one."""
        cap = self._capture
        if cap is None or (self._frame is not None and self._frame.seq == cap.index):
            return self._frame
        image = self._renderer.render(cap.pose, self.lighting.multipliers(cap.stamp), self._noise, cap.index)
        self._frame = Frame(image=image, stamp=cap.stamp, seq=cap.index)
        return self._frame

    # ----------------------------------------------------------------- drive

    def _send(self, linear: float, angular: float) -> None:
        self._drive.command(linear, angular)
        self.command_log.append((self._t, linear, angular))

    def odometry(self) -> Odometry:
        x, y, theta = self._drive.odometry_pose
        return Odometry(x, y, theta, self._t)

    # ---------------------------------------------------------- ground truth

    @property
    def true_pose(self) -> Pose:
        return Pose(*self._drive.true_pose)

    def camera_floor_point(self) -> tuple[float, float]:
        """World point at the image centre, from the true pose."""
        return self.camera.centre_floor_point(self._drive.true_pose)

    def ground_truth(self) -> GroundTruth:
        x, y = self.camera_floor_point()
        return GroundTruth(self.true_pose, self.world.office_at(x, y), self._drive.distance_travelled_m)


def _floor_rgb(world: World, spec: SimSpec) -> tuple[int, int, int]:
    """The palette's floor colour (outside the floor image and above the horizon)."""
    rgb = spec.palette.get("floor")
    if rgb is None:
        rgb = world.floor[0, 0].tolist()
    return tuple(int(round(c)) for c in rgb)  # type: ignore[return-value]
