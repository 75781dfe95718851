"""The simulated robot: drive physics, a lazily rendered floor camera, lighting and faults.

Why lazy rendering: the runner ticks at 20 Hz while the camera runs at 30 fps, and only the
newest frame is ever read; rendering on read keeps the simulator far faster than real time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Literal

import cv2
import numpy as np

from hal.backends import IMU, BuildRequest, backends
from hal.base import Backend, Frame, GroundTruth, Imu, Odometry, Pose
from hal.config import RobotSpec
from hal.errors import BackendError
from hal.sim.camera import PinholeCamera, PoseTuple, floor_px_to_world
from hal.sim.config import SimSpec
from hal.sim.faults import NO_FAULTS, CaptureFaults, FaultInjector
from hal.sim.gyro import Gyro
from hal.sim.kinematics import DifferentialDrive
from hal.sim.lighting import (
    NEUTRAL,
    Light,
    LightingSchedule,
    Multipliers,
    NoiseBank,
    apply_lighting,
    lit_colour,
    motion_kernel,
    vignette_map,
)
from hal.sim.randomize import exposure_gain, randomized_spec
from hal.sim.world import World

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
    faults: CaptureFaults = NO_FAULTS
    source: "_Capture | None" = None  # a frozen camera repeats this earlier exposure's image


@dataclass(frozen=True)
class Optics:
    """What the renderer needs to know about the camera beyond its projection.

    ``motion`` returns the robot's body velocity (v m/s, w rad/s) now, for motion blur;
    ``fps`` turns a frame key into an exposure time, for mains flicker.
    """

    vignetting: float = 0.0
    fps: float = 30.0
    motion: Callable[[], tuple[float, float]] | None = None


class FloorRenderer:
    """One warp of the floor image per frame, then blur, vignetting, light, then noise.

    When the camera magnifies the floor image a lot (the default down-looking camera sees
    0.26 mm per pixel of a 4 mm/px floor), the warp runs at 1/2 or 1/4 of the resolution and
    is upsampled bilinearly: the floor texture has no detail the full-size warp could show,
    and the warp is the simulator's biggest cost. Motion blur and vignetting are smooth, so
    they run on the small image too (a blur of 20 image pixels is 5 small ones), and so does the
    light (a colour matrix with glare, :class:`~hal.sim.lighting.Light`): a per-pixel affine map
    commutes with the bilinear upsample up to rounding (within one level; 0.22 ms less per lit
    640x480 frame). Only the noise is per full-size pixel.
    """

    def __init__(self, world: World, camera: PinholeCamera, floor_rgb: tuple[int, int, int],
                 optics: Optics | None = None) -> None:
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
        self._vignettes: dict[tuple[int, int], np.ndarray] = {}
        self.optics = optics or Optics()
        # floor-image pixels -> world metres: the floor never moves (camera.floor_image_homography's last factor)
        self._floor_to_world = floor_px_to_world(world.metres_per_px, world.origin_px)

    def render(self, pose: PoseTuple, light: "Light | Multipliers", noise: NoiseBank | None, key: int) -> np.ndarray:
        """A new read-only RGB frame of the floor seen from ``pose`` (``key``: the frame number)."""
        light = Light.of(light)
        border = self.floor_rgb
        to_image = self.camera.world_homography(pose) @ self._floor_to_world  # = camera.floor_image_homography
        image_to_floor = np.linalg.inv(to_image)
        flicker = light.flicker_factor(key / self.optics.fps)
        identity = light.is_plain and light.multipliers == NEUTRAL and flicker == 1.0
        full_size = (self.camera.width, self.camera.height)
        if self.scale == 1:
            image, size = self._buffer, full_size
        else:
            image, size, image_to_floor = self._small, self._small_size, image_to_floor @ self._small_to_full
        cv2.warpPerspective(self.floor, image_to_floor, size, dst=image, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=border)
        self._optics(image, pose, light, self.scale)
        if not identity:
            apply_lighting(image, light, dst=image, flicker=flicker)
        if self.scale != 1:
            cv2.resize(image, full_size, dst=self._buffer, interpolation=cv2.INTER_LINEAR)
        sky = self.camera.sky_rows
        if sky:
            self._buffer[:sky] = border if identity else lit_colour(border, light, flicker=flicker)
        out = noise.add(self._buffer, key) if noise is not None else self._buffer.copy()
        out.flags.writeable = False
        return out

    def _optics(self, image: np.ndarray, pose: PoseTuple, light: Light, scale: int) -> None:
        """Motion blur and vignetting, in place, on an image ``scale`` times smaller than the frame (the light follows)."""
        kernel = self._blur_kernel(pose, light.exposure_s, scale)
        if kernel is not None:
            image[:] = cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REPLICATE)
        if self.optics.vignetting > 0.0:
            h, w = image.shape[:2]
            fall_off = self._vignettes.get((w, h))
            if fall_off is None:
                v = np.rint(255.0 * vignette_map(w, h, self.optics.vignetting)).astype(np.uint8)
                fall_off = self._vignettes[(w, h)] = cv2.merge([v, v, v])
            cv2.multiply(image, fall_off, dst=image, scale=1.0 / 255.0)

    def _blur_kernel(self, pose: PoseTuple, exposure_s: float, scale: int) -> np.ndarray | None:
        """Where the floor point at the image centre moves during the exposure, as a line kernel."""
        if exposure_s <= 0.0 or self.optics.motion is None:
            return None
        v, w = self.optics.motion()
        if v == 0.0 and w == 0.0:
            return None
        x, y, th = pose
        half = exposure_s / 2.0
        before = (x - v * half * math.cos(th), y - v * half * math.sin(th), th - w * half)
        after = (x + v * half * math.cos(th), y + v * half * math.sin(th), th + w * half)
        centre = self.camera.image_to_floor(np.array([self.camera.cx, self.camera.cy]), pose)
        a, b = self.camera.project(centre, before), self.camera.project(centre, after)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            return None
        dx, dy = (b - a) / scale
        return motion_kernel(float(dx), float(dy))


class SimBackend(Backend):
    """A TurtleBot3 Waffle Pi on a simulated floor; time passes only in :meth:`advance`.

    ``heading`` is where odometry's heading comes from, as on the robot (``robot.heading``): the
    IMU's gyro (``spec.drive.gyro``) or the wheels.
    """

    def __init__(self, world: World, spec: SimSpec, *, seed: int = 0, realtime: bool = False,
                 heading: Literal["imu", "wheels"] = "imu") -> None:
        if spec.randomize is not None:  # a random lab (the same spec again if already drawn)
            spec = randomized_spec(spec)
        self._faults = FaultInjector(spec, world, seed=int(seed))  # stains and tape gaps repaint a copy
        world = self._faults.world
        self.world = world
        self.spec = spec
        self.realtime = realtime
        self.heading = heading
        self.max_linear = spec.drive.max_linear
        self.max_angular = spec.drive.max_angular
        lens = spec.camera.resolved()  # a mission's is robot.camera's (missions/schema.py)
        self.camera = PinholeCamera.from_spec(lens)
        self.lighting = LightingSchedule(spec.lighting)
        # a random lab's auto-exposure wanders on top of the light (hal/sim/randomize.py)
        self._exposure = exposure_gain(spec.randomize) if spec.randomize and spec.randomize.exposure_drift > 0 else None
        self._renderer = FloorRenderer(world, self.camera, _floor_rgb(world, spec))
        # scene 0 is the world; scene i + 1 the world without missed patch i (sim.faults.missed_patches)
        self._scenes = [self._renderer] + [FloorRenderer(w, self.camera, _floor_rgb(w, spec))
                                           for w in self._faults.hidden_scenes]
        optics = Optics(lens.vignetting, float(lens.fps or 30.0), lambda: self._drive.body_velocity)
        for scene in self._scenes:
            scene.optics = optics  # vignetting, motion blur and flicker for every scene alike
        self._frozen: tuple[int, np.ndarray] | None = None  # (exposure index, image) a frozen camera repeats
        self._fps = float(lens.fps or 30.0)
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
        drive_seq, noise_seq, gyro_seq = np.random.SeedSequence(self.seed).spawn(3)
        gyro = Gyro(self.spec.drive.gyro, np.random.default_rng(gyro_seq)) if self.heading == "imu" else None
        self._drive = DifferentialDrive(self.spec.drive, np.random.default_rng(drive_seq), self.world.start_pose, gyro)
        if self.spec.noise_sigma > 0 and self._noise_seed != self.seed:
            cam = self.camera
            self._noise = NoiseBank(cam.height, cam.width, self.spec.noise_sigma, np.random.default_rng(noise_seq))
            self._noise_seed = self.seed
        self._t = 0.0
        self._t_carry = 0.0  # Kahan compensation of the clock
        self._next_capture = 0
        self._captured = 0
        self._capture: _Capture | None = None
        self._frame: Frame | None = None
        self._faults.reset(self.seed)
        self._frozen = None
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
            self._faults.act_on_drive(self._t, self._drive)  # kidnaps and slip bursts, per frame interval
            self._drive.step(t_cap - self._t)
            self._t = max(self._t, t_cap)
            self._take_captures_until(t_cap)
        self._faults.act_on_drive(self._t, self._drive)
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
            if not self._faults.drops(stamp):
                self._captured += 1
                pose = self._drive.true_pose
                faults = self._faults.at_capture(stamp, self.camera.centre_floor_point(pose)) \
                    if self._faults.active else NO_FAULTS
                previous = self._capture
                source = (previous.source or previous) if faults.frozen and previous is not None else None
                self._capture = _Capture(self._captured - 1, stamp, pose, faults, source)

    def latest_frame(self) -> Frame | None:
        """The newest capture, rendered on first read; the same Frame object until a newer one."""
        cap = self._capture
        if cap is None or (self._frame is not None and self._frame.seq == cap.index):
            return self._frame
        if cap.source is not None:  # frozen: the very same image again, with a new stamp
            if self._frozen is None or self._frozen[0] != cap.source.index:
                self._frozen = (cap.source.index, self._render(cap.source))
            image = self._frozen[1]
        else:
            image = self._render(cap)
        if cap.faults.corrupt_rows:
            image = self._faults.corrupt(image, cap.index, cap.faults.corrupt_rows)
        self._frame = Frame(image=image, stamp=cap.stamp, seq=cap.index)
        return self._frame

    def _render(self, cap: _Capture) -> np.ndarray:
        light = self.lighting.light(cap.stamp)
        if self._exposure is not None:
            light = light.scaled(gain=self._exposure(cap.stamp))
        if cap.faults.light != NEUTRAL:  # a sudden lighting step (sim.faults.lighting_steps) on top
            light = light.scaled(cast=cap.faults.light)
        return self._scenes[cap.faults.scene].render(cap.pose, light, self._noise, cap.index)

    # ----------------------------------------------------------------- drive

    def _send(self, linear: float, angular: float) -> None:
        self._drive.command(linear, angular)
        self.command_log.append((self._t, linear, angular))

    def odometry(self) -> Odometry:
        x, y, theta = self._drive.odometry_pose
        return Odometry(x, y, theta, self._t)

    def imu(self) -> Imu:
        tilt, accel = self._faults.imu(self._t)
        return Imu(tilt, accel, self._t)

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


def build(request: BuildRequest) -> SimBackend:
    """The backend table's builder (hal/backends.py): the mission's world, or ``request.world`` reused."""
    from hal.sim.worlds import build_world

    world = request.world
    if world is None:
        world = build_world(list(request.offices), request.start_before, request.sim, request.base_dir)
    return SimBackend(world, request.sim, seed=request.seed, realtime=request.realtime,
                      heading=odometry_heading(request.robot))


def odometry_heading(robot: RobotSpec) -> Literal["imu", "wheels"]:
    """The heading source of the robot the mission describes: ``robot.heading`` where its backend has an IMU
    (the TurtleBot3's OpenCR, the simulator), the wheels where the backend table says it has none (bare
    XM430s: dynamixel)."""
    entry = backends().get(robot.backend)
    return robot.heading if entry is None or entry.has(IMU) else "wheels"
