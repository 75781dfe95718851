"""What every real robot backend shares: wall-clock ticks, a camera, and stopping safely.

A subclass talks to its drive (``_connect``, ``_write_velocity``, ``_service``,
``_release``); this class owns the rules:

- ``now()`` is monotonic wall-clock time; ``advance(dt)`` waits for the next tick deadline and
  services the device (heartbeat, odometry polling) while it waits;
- our command watchdog (a thread) sends zero when the tree stops commanding;
- a dropped link is reconnected with bounded back-off; the drive cannot be commanded
  meanwhile, and the device's own timeout (OpenCR heartbeat, motor bus watchdog) has
  stopped it; after ``give_up_s`` the run ends with a clear error;
- ``close()`` always commands zero first, then releases torque, whatever went before,
  and is not cut short by a second Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import abc
import signal
import threading
import time
from contextlib import contextmanager
from typing import TYPE_CHECKING, Iterator

from hal.base import Backend, Frame, Odometry
from hal.real.capture import Capture

if TYPE_CHECKING:
    from hal.backends import BuildRequest
from hal.config import Reconnect, RobotSpec
from hal.errors import BackendError, CameraError, CommunicationError
from hal.real.dynamixel.link import DynamixelLink
from hal.real.watchdog import CommandWatchdog


def robot_link(spec: RobotSpec, port: str) -> DynamixelLink:
    """The Protocol 2.0 link a mission's robot settings describe."""
    return DynamixelLink(port, baudrate=spec.baudrate, timeout_s=spec.serial_timeout_s, retries=spec.retries)


class RealRobot(Backend):
    """A backend on real hardware (or an emulator of it); see the module docstring."""

    #: Human name of the drive device, for messages ("OpenCR", "wheel motors").
    device_name = "robot"

    def __init__(self, spec: RobotSpec, camera: Capture, *, port: str | None = None,
                 service_period_s: float = 0.05) -> None:
        self._t0 = time.monotonic()
        self.spec = spec
        self.port = port or spec.port
        self.link = robot_link(spec, self.port)
        self.release_torque = spec.release_torque_on_exit
        self.camera = camera
        self.camera.clock = self.now  # frames are stamped on this backend's clock
        self.reconnect_policy: Reconnect = spec.reconnect
        self.service_period_s = service_period_s
        self.watchdog = CommandWatchdog(spec.command_timeout_s, self._watchdog_zero)
        #: Times the link dropped, and reconnects that succeeded (diagnostics, telemetry).
        self.link_drops = 0
        self.reconnects = 0
        #: True once start() has succeeded (the robot was really there).
        self.ran = False
        self._odometry: Odometry | None = None
        self._started = False
        self._closed = False
        self._deadline = 0.0
        self._down_since: float | None = None
        self._down_reason = ""
        self._next_attempt = 0.0
        self._delay = spec.reconnect.first_delay_s
        self._send_lock = threading.Lock()

    # ------------------------------------------------------ subclass hooks

    @abc.abstractmethod
    def _connect(self) -> None:
        """Open the link, identify and check the device, command zero, enable torque."""

    @abc.abstractmethod
    def _write_velocity(self, linear: float, angular: float) -> None:
        """Write an already clamped body velocity to the drive."""

    @abc.abstractmethod
    def _service(self, now: float) -> None:
        """Periodic device work between ticks (heartbeat, odometry poll); must be quick."""

    def _open_link(self) -> None:
        """Open the serial link only (no device traffic); a no-op if it is open."""
        self.link.open()

    @abc.abstractmethod
    def _torque_off(self) -> None:
        """Switch the wheel motors' torque off."""

    def _disconnect(self) -> None:
        """Close the link (no device traffic)."""
        self.link.close()

    def _release(self) -> None:
        """Zero first, torque off second, each tried on its own; the link is closed last."""
        try:
            self._open_link()
        except Exception:
            return  # the port is gone: the device's own timeout has stopped the wheels
        steps = [lambda: self._write_velocity(0.0, 0.0)]
        if self.release_torque:
            steps.append(self._torque_off)
        try:
            for step in steps:
                try:
                    step()
                except Exception:
                    continue  # best effort: the next step may still get through
        finally:
            self._disconnect()

    # ------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Camera first (nothing moves if it is missing), then the drive, then the watchdog."""
        if self._started:
            return
        self._closed = False
        try:
            try:
                self.camera.start()
            except CameraError as exc:
                exc.also = [*getattr(exc, "also", []), *port_problems(self.link)]  # every problem found, not the first
                raise
            self._connect()
            self._started = True
            self.watchdog.kick(False)
            self.watchdog.start()
            self._deadline = self.now()
            self.ran = True
        except BaseException:
            self._started = True  # so close() releases whatever was acquired
            self.close()
            raise

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        with _signals_deferred():
            self.watchdog.stop()
            try:
                self._release()
            finally:
                self._started = False
                self.camera.close()

    # ---------------------------------------------------------------- clock

    def now(self) -> float:
        """Monotonic wall-clock seconds since this backend was made."""
        return time.monotonic() - self._t0

    def advance(self, dt: float) -> None:
        """Wait until the next tick deadline, servicing the device and the link meanwhile."""
        if not self._started:
            raise BackendError(f"{type(self).__name__}.advance() called before start() or after close()")
        now = self.now()
        self._deadline = max(self._deadline + dt, now)  # an overrun tick is not made up in a burst
        while True:
            self.camera.check()
            self._keep_link(now)
            remaining = self._deadline - self.now()
            if remaining <= 0:
                return
            time.sleep(min(remaining, self.service_period_s / 2.0))
            now = self.now()

    def _keep_link(self, now: float) -> None:
        if self._down_since is None:
            try:
                self._service(now)
            except CommunicationError as exc:
                self._link_lost(exc)
            return
        if now < self._next_attempt:
            return
        try:
            self._connect()
        except CommunicationError as exc:
            self._down_reason = str(exc)
            if now - self._down_since >= self.reconnect_policy.give_up_s:
                raise BackendError(
                    f"lost the {self.device_name} on {self.port} and could not reconnect for "
                    f"{now - self._down_since:.1f} s: {self._down_reason}; check the USB cable and power"
                ) from None
            self._delay = min(self._delay * 2.0, self.reconnect_policy.max_delay_s)
            self._next_attempt = now + self._delay
            return
        self._down_since = None
        self.reconnects += 1

    def _link_lost(self, exc: BaseException) -> None:
        if self._down_since is not None:
            return
        self.link_drops += 1
        self._down_since = self.now()
        self._down_reason = str(exc)
        self._delay = self.reconnect_policy.first_delay_s
        self._next_attempt = self._down_since + self._delay
        self._disconnect()

    @property
    def link_up(self) -> bool:
        return self._started and self._down_since is None

    # ---------------------------------------------------------------- drive

    def _send(self, linear: float, angular: float) -> None:
        if not self._started:
            return
        self.watchdog.kick(linear != 0.0 or angular != 0.0)
        if self._down_since is not None:
            return  # stopped by the device's own timeout; the next command after reconnecting applies
        with self._send_lock:
            try:
                self._write_velocity(linear, angular)
            except CommunicationError as exc:
                self._link_lost(exc)

    def _watchdog_zero(self) -> None:
        """Called from the watchdog thread: the tree went quiet while the wheels turn."""
        if self._down_since is not None or not self._started:
            return
        with self._send_lock:
            self._write_velocity(0.0, 0.0)
        self.last_command = (0.0, 0.0)

    # --------------------------------------------------------------- sensors

    def latest_frame(self) -> Frame | None:
        return self.camera.latest()

    def odometry(self) -> Odometry | None:
        return self._odometry


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM while the robot is being stopped, then deliver them.

    A second Ctrl-C must not abort the zero command half-way. Only the main thread may
    change handlers; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum: int, frame: object) -> None:
        pending.append(signum)

    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            saved[sig] = signal.signal(sig, hold)
        except (ValueError, OSError):
            pass
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
        if pending:
            signal.raise_signal(pending[0])


def open_capture(request: "BuildRequest") -> Capture:
    """The robot's camera as the mission's ``robot.camera`` says (``request.camera`` overrides the source)."""
    from hal.real.capture import resolve_source

    cam = request.robot.camera
    try:
        source = request.camera if request.camera is not None else resolve_source(cam.source, request.base_dir)
        return Capture(source, width=cam.width, height=cam.height, fps=cam.fps, timeout_s=cam.timeout_s, loop=cam.loop,
                       sensor_mode=cam.sensor_mode)
    except CameraError as exc:  # say whether the drive's port is there too: every problem found, not the first
        exc.also = [*getattr(exc, "also", []), *port_problems(robot_link(request.robot, request.port or request.robot.port))]
        raise


def port_problems(link: DynamixelLink) -> list[BackendError]:
    """Does the serial port open at all? (No device traffic: nothing moves.) The problem, or none."""
    try:
        link.open()
    except BackendError as exc:
        return [exc]
    finally:
        try:
            link.close()
        except Exception:
            pass
    return []
