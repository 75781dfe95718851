"""Camera capture through OpenCV, with a grabber thread that always holds the newest frame.

Sources (``robot.camera.source`` or ``--camera``):

- a device index (``0``) or path (``/dev/video0``): V4L2. With the libcamera stack of
  current Raspberry Pi OS ``/dev/video0`` is the raw sensor node: it opens, but never
  delivers a frame, so we check for a real frame, not just ``isOpened()``;
- a GStreamer pipeline (any text containing ``!``), e.g. ``libcamerasrc ! ... ! appsink``;
  this needs an OpenCV built with GStreamer (the Raspberry Pi OS ``python3-opencv``);
- a video file or a folder of images: replays a recorded run at its frame rate.

Why a thread: V4L2 and GStreamer queue frames; a control loop that reads one frame per
tick would see ever older images. The thread drains the queue and keeps only the newest,
stamped when it arrived on the clock given (a real backend passes its own ``now``).
"""

from __future__ import annotations

import math
import os
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Protocol

import cv2
import numpy as np

from hal.base import Frame
from hal.errors import CameraError
from hal.image_limits import check_video, read_frame_file

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")

#: The Raspberry Pi camera on the libcamera stack. libcamerasrc has no sensor-mode setting
#: (raspberrypi/libcamera#222): libcamera picks the sensor mode from the size asked of it, and
#: for 640x480 the IMX219 (Pi Camera v2) has a mode that crops the sensor's centre (about 26 x 20
#: degrees of its 62.2 x 48.8). So the caps ask for the full-field binned mode's own size and
#: videoscale scales it down: the whole field of view, as TurtleBot3's camera.launch.py
#: (sensor_mode 1640:1232) does.
LIBCAMERA_PIPELINE = (
    "libcamerasrc ! {caps} ! videoconvert ! video/x-raw,format=BGR ! appsink drop=true max-buffers=1 sync=false"
)
#: ``robot.camera.source: libcamera`` stands for :func:`libcamera_pipeline` with the mission's camera.
LIBCAMERA_SOURCE = "libcamera"

#: The IMX219's sensor modes on the libcamera stack: (width, height) -> (share of the sensor's
#: width and height it sees, what it is). libcamera takes the smallest mode covering the request.
IMX219_MODES: dict[tuple[int, int], tuple[float, float, str]] = {
    (640, 480): (1280 / 3280, 960 / 2464, "640x480 mode, a 2x centre crop"),
    (1640, 1232): (1.0, 1.0, "full-field 2x2 binned mode"),
    (1920, 1080): (1920 / 3280, 1080 / 2464, "1080p mode, a centre crop"),
    (3280, 2464): (1.0, 1.0, "full-resolution mode"),
}
#: The Pi Camera v2's lens over the whole sensor, degrees.
IMX219_FOV_DEG = (62.2, 48.8)


@dataclass(frozen=True)
class Source:
    """What a ``source`` value means: kind is device, gstreamer, video or folder."""

    kind: str
    value: int | str

    @property
    def live(self) -> bool:
        return self.kind in ("device", "gstreamer")

    def describe(self) -> str:
        if self.kind == "device":
            return f"video device {self.value}"
        if self.kind == "gstreamer":
            return "GStreamer pipeline"
        return f"{'video file' if self.kind == 'video' else 'image folder'} {self.value}"


def parse_source(source: int | str | os.PathLike[str]) -> Source:
    """Classify a camera source; raises CameraError for a file or folder that is not there."""
    if isinstance(source, os.PathLike):
        source = os.fspath(source)
    if isinstance(source, int) or (isinstance(source, str) and source.strip().isdigit()):
        return Source("device", int(source))
    text = source.strip()
    if "!" in text:
        return Source("gstreamer", text)
    if text.startswith("/dev/"):
        return Source("device", text)
    path = Path(text).expanduser()
    if path.is_dir():
        return Source("folder", str(path))
    if path.is_file():
        return Source("video", str(path))
    raise CameraError(f"camera: {text!r} is not a device index, /dev/video path, GStreamer pipeline, "
                      "video file or image folder (no such file or folder)")


class _Reader(Protocol):
    def read(self) -> tuple[bool, np.ndarray | None]: ...
    def release(self) -> None: ...


class _OpenCVReader:
    def __init__(self, cap: Any) -> None:
        self.cap = cap

    def read(self) -> tuple[bool, np.ndarray | None]:
        ok, image = self.cap.read()
        return bool(ok), image if ok else None

    def release(self) -> None:
        self.cap.release()


class _FolderReader:
    def __init__(self, paths: list[Path]) -> None:
        self.paths = paths
        self.index = 0

    def read(self) -> tuple[bool, np.ndarray | None]:
        if self.index >= len(self.paths):
            return False, None
        path = self.paths[self.index]
        self.index += 1
        image, problem = read_frame_file(path)
        if image is None:
            raise CameraError(f"camera: image {path}: {problem}")
        return True, image

    def release(self) -> None:
        self.index = len(self.paths)


class Capture:
    """A camera (or a replay) delivering RGB frames of the mission's size.

    ``start()`` opens the source and waits up to ``timeout_s`` for the first frame;
    ``latest()`` never blocks; ``check()`` raises :class:`CameraError` once the source has
    failed (device gone, no frame for ``timeout_s``, or the replay has ended).
    """

    def __init__(self, source: int | str | os.PathLike[str], *, width: int = 640, height: int = 480, fps: float = 30.0,
                 timeout_s: float = 2.0, loop: bool = False, clock: Callable[[], float] = time.monotonic,
                 sensor_mode: str | None = "1640x1232") -> None:
        if isinstance(source, str) and source.strip().lower() == LIBCAMERA_SOURCE:
            source = libcamera_pipeline(width, height, fps, sensor_mode)
        self.source = parse_source(source)
        self.width = width
        self.height = height
        self.fps = fps
        self.timeout_s = timeout_s
        self.loop = loop
        self.clock = clock
        #: Size the source delivers (before resizing to width x height); set by start().
        self.native_size: tuple[int, int] | None = None
        self.frames = 0
        self._replay_fps = fps
        self._lock = threading.Lock()
        self._frame: Frame | None = None
        self._first = threading.Event()
        self._stop = threading.Event()
        self._failure: str | None = None
        self._thread: threading.Thread | None = None
        self._reader: _Reader | None = None

    # ------------------------------------------------------------- lifecycle

    def start(self) -> Frame:
        """Open the source and return its first frame (raises CameraError if none comes)."""
        if self._thread is None:
            self._reader = reader = self._open()
            with self._lock:  # a restart begins afresh
                self._frame, self._failure, self.frames = None, None, 0
            self._first.clear()
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, args=(reader,), name="camera-grabber", daemon=True)
            self._thread.start()
        self._first.wait(self.timeout_s)
        frame = self.latest()
        if frame is None:
            self.close()
            raise CameraError(self._no_first_frame())
        return frame

    def close(self) -> None:
        thread, self._thread = self._thread, None
        self._stop.set()
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=max(2.0, 3.0 / self.fps))
        if thread is None and self._reader is not None:
            self._reader.release()
            self._reader = None

    # ----------------------------------------------------------------- frames

    def latest(self) -> Frame | None:
        with self._lock:
            return self._frame

    def check(self) -> None:
        """Raise CameraError if the camera has failed; the frames may just be late otherwise."""
        with self._lock:
            failure = self._failure
            frame = self._frame
        if failure is not None:
            raise CameraError(failure)
        if frame is not None and self.source.live and self.clock() - frame.stamp > self.timeout_s:
            raise CameraError(f"camera: {self.source.describe()} delivered no frame for "
                              f"{self.clock() - frame.stamp:.1f} s (cable loose? another program using it?)")

    # ---------------------------------------------------------------- opening

    def _open(self) -> _Reader:
        src = self.source
        if src.kind == "folder":
            folder = Path(str(src.value))
            paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not paths:
                raise CameraError(f"camera: image folder {folder} holds no images ({', '.join(IMAGE_SUFFIXES)})")
            return _FolderReader(paths)
        if src.kind == "gstreamer":
            if not cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
                raise CameraError(
                    "camera: the source is a GStreamer pipeline, but this OpenCV has no GStreamer support "
                    "(the PyPI opencv wheels have none); on Raspberry Pi OS install python3-opencv with apt "
                    "and make the virtualenv with --system-site-packages"
                )
            with _quiet_opencv():
                cap = cv2.VideoCapture(str(src.value), cv2.CAP_GSTREAMER)
            if not cap.isOpened():
                raise CameraError(f"camera: GStreamer could not start the pipeline {src.value!r}; "
                                  "try it with gst-launch-1.0 (ending in fakesink) to see why")
            return _OpenCVReader(cap)
        if src.kind == "device":
            node = src.value if isinstance(src.value, str) else f"/dev/video{src.value}"
            if os.path.isdir("/dev") and not os.path.exists(node):
                raise CameraError(f"camera: {node} does not exist; {_DEVICE_HINT}")
            with _quiet_opencv():
                cap = cv2.VideoCapture(src.value, cv2.CAP_V4L2)
            if not cap.isOpened():
                raise CameraError(f"camera: cannot open {src.describe()}; {_DEVICE_HINT}")
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            cap.set(cv2.CAP_PROP_FPS, self.fps)
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
            return _OpenCVReader(cap)
        with _quiet_opencv():
            cap = cv2.VideoCapture(str(src.value))
        if not cap.isOpened():
            raise CameraError(f"camera: OpenCV cannot decode the video file {src.value}")
        too_big = check_video(cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if too_big:  # the stream's header, before a frame is decoded
            cap.release()
            raise CameraError(f"camera: video file {src.value}: {too_big}")
        recorded = cap.get(cv2.CAP_PROP_FPS)
        if recorded and 1.0 <= recorded <= 1000.0:
            self._replay_fps = float(recorded)
        return _OpenCVReader(cap)

    def _no_first_frame(self) -> str:
        with self._lock:
            if self._failure is not None:
                return self._failure
        src = self.source
        text = f"camera: {src.describe()} opened but delivered no frame within {self.timeout_s:g} s"
        if src.kind == "device":
            text += ("; on Raspberry Pi OS with the libcamera stack /dev/video0 never delivers frames to OpenCV: "
                     "use a GStreamer pipeline (see README, On the robot) or enable the legacy camera")
        return text

    # ---------------------------------------------------------------- grabber

    def _run(self, reader: _Reader) -> None:
        paced = not self.source.live
        period = 1.0 / self._replay_fps
        t0 = self.clock()
        bad_since: float | None = None
        try:
            while not self._stop.is_set():
                if paced:
                    wait = t0 + self.frames * period - self.clock()
                    if wait > 0 and self._stop.wait(wait):
                        break
                ok, image = reader.read()
                if not ok or image is None:
                    if not self.source.live:
                        if self.loop and self.frames:
                            reader.release()
                            self._reader = reader = self._open()
                            continue
                        self._fail(f"camera: replay of {self.source.value} ended after {self.frames} frames")
                        return
                    now = self.clock()
                    bad_since = now if bad_since is None else bad_since
                    if now - bad_since > self.timeout_s and self._frame is not None:
                        self._fail(f"camera: {self.source.describe()} stopped delivering frames "
                                   f"(read failed for {now - bad_since:.1f} s)")
                        return
                    self._stop.wait(0.01)
                    continue
                bad_since = None
                self._publish(image)
        except CameraError as exc:
            self._fail(str(exc))
        except cv2.error as exc:
            self._fail(f"camera: OpenCV failed reading {self.source.describe()}: {exc}")
        finally:
            reader.release()
            self._reader = None

    def _publish(self, bgr: np.ndarray) -> None:
        if bgr.ndim == 2:
            bgr = cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
        h, w = bgr.shape[:2]
        if self.native_size is None:
            self.native_size = (w, h)
        if (w, h) != (self.width, self.height):
            bgr = cv2.resize(bgr, (self.width, self.height), interpolation=cv2.INTER_AREA)
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        rgb.flags.writeable = False
        frame = Frame(image=rgb, stamp=self.clock(), seq=self.frames)
        with self._lock:
            self._frame = frame
            self.frames += 1
        self._first.set()

    def _fail(self, message: str) -> None:
        with self._lock:
            if self._failure is None:
                self._failure = message
        self._first.set()


@contextmanager
def _quiet_opencv() -> Iterator[None]:
    """OpenCV's own warnings while opening; our CameraError says it once, clearly."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


_DEVICE_HINT = ("check the camera cable and `v4l2-ctl --list-devices`; with the libcamera stack use a GStreamer "
                "pipeline instead (see README, On the robot)")


def libcamera_caps(width: int = 640, height: int = 480, fps: float = 30, sensor_mode: str | None = "1640x1232") -> str:
    """What is asked of libcamerasrc: the sensor mode's own size, scaled to width x height; or, with
    no sensor mode, width x height directly (libcamera may then crop)."""
    if sensor_mode:
        mw, mh = parse_mode(sensor_mode)
        if (mw, mh) != (width, height):
            return (f"video/x-raw,width={mw},height={mh},framerate={int(fps)}/1 ! videoscale ! "
                    f"video/x-raw,width={width},height={height}")
    return f"video/x-raw,width={width},height={height},framerate={int(fps)}/1"


def libcamera_pipeline(width: int = 640, height: int = 480, fps: float = 30, sensor_mode: str | None = "1640x1232") -> str:
    """The GStreamer pipeline for the Raspberry Pi camera on the libcamera stack (full field, scaled)."""
    return LIBCAMERA_PIPELINE.format(caps=libcamera_caps(width, height, fps, sensor_mode))


def libcamera_test_command(width: int = 640, height: int = 480, fps: float = 30,
                           sensor_mode: str | None = "1640x1232") -> str:
    """The gst-launch-1.0 line that tries the mission's very caps (README, Camera on Raspberry Pi OS)."""
    return f"gst-launch-1.0 libcamerasrc ! {libcamera_caps(width, height, fps, sensor_mode)} ! videoconvert ! fakesink"


def parse_mode(mode: str) -> tuple[int, int]:
    """'1640x1232' or '1640:1232' -> (1640, 1232)."""
    parts = mode.lower().replace(":", "x").split("x")
    if len(parts) < 2 or not parts[0].strip().isdigit() or not parts[1].strip().isdigit():
        raise ValueError(f"sensor mode {mode!r}: expected WIDTHxHEIGHT, e.g. 1640x1232")
    return int(parts[0]), int(parts[1])


def libcamera_request(pipeline: str) -> tuple[int, int] | None:
    """The size a GStreamer pipeline asks of libcamerasrc (its first caps), or None (not libcamera, no size)."""
    stages = [stage.strip() for stage in pipeline.split("!")]
    if not stages or not stages[0].startswith("libcamerasrc") or len(stages) < 2:
        return None
    fields = dict(item.split("=", 1) for item in stages[1].split(",")[1:] if "=" in item)
    try:
        return int(fields["width"].strip()), int(fields["height"].strip())
    except (KeyError, ValueError):
        return None


def imx219_field(size: tuple[int, int]) -> tuple[float, float, str]:
    """(hfov, vfov, mode) the Pi Camera v2 sees when libcamerasrc is asked for ``size``: the smallest
    sensor mode at least that large (as libcamera picks it)."""
    w, h = size
    fitting = [m for m in IMX219_MODES if m[0] >= w and m[1] >= h] or [(3280, 2464)]
    mode = min(fitting, key=lambda m: m[0] * m[1])
    sx, sy, what = IMX219_MODES[mode]
    hfov = 2 * math.degrees(math.atan(sx * math.tan(math.radians(IMX219_FOV_DEG[0] / 2))))
    vfov = 2 * math.degrees(math.atan(sy * math.tan(math.radians(IMX219_FOV_DEG[1] / 2))))
    return hfov, vfov, f"{mode[0]}x{mode[1]} ({what})"


def resolve_source(source: int | str, base_dir: str | Path) -> int | str:
    """A mission's camera source, with a relative file or folder taken from the mission's folder."""
    if isinstance(source, int):
        return source
    text = source.strip()
    if text.isdigit() or "!" in text or text.startswith("/dev/") or Path(text).is_absolute() or text == LIBCAMERA_SOURCE:
        return source
    candidate = Path(base_dir) / text
    return str(candidate) if candidate.exists() else source
