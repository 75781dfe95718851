"""The contract every backend keeps (hal.base.Backend), checked on each backend we ship.

Each backend is built as `run-mission` builds it, through the backend table
(``get_backend(name).builder()(BuildRequest(...))``): the simulator on a small synthetic world,
``turtlebot`` on an emulated OpenCR, ``dynamixel`` on two emulated XM430 motors. What only one
backend does (its wire traffic, its device's faults) is tested in its own file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest
from emulators.opencr import OpenCREmulator
from emulators.rig import TICK_S, drive, wait_for
from emulators.xm430 import XM430PairEmulator

from hal.backends import CAMERA, IMU, ODOMETRY, BuildRequest, get_backend
from hal.base import Backend, Frame, Imu, Odometry
from hal.config import RobotSpec
from hal.sim.config import SimSpec
from hal.sim.synthetic import straight_world

NAMES = ["sim", "turtlebot", "dynamixel"]


@dataclass
class Subject:
    """A backend under test, not started, and what its wheels are really doing."""

    name: str
    backend: Backend
    #: (linear, angular) the drive is applying now: the device's view, not the backend's.
    wheels: Callable[[], tuple[float, float]]
    simulated: bool


def _sim(_: Path) -> Iterator[Subject]:
    world = straight_world(patch=("blue", (40, 70, 200), (0.05, 0.25)), path_x=(-1.4, 1.4))
    spec = SimSpec(palette={"floor": [200, 200, 200], "line": [30, 30, 30], "blue": [40, 70, 200]})
    request = BuildRequest(robot=RobotSpec(backend="sim"), base_dir=Path("."), sim=spec, offices=("blue",), world=world)
    backend = get_backend("sim").builder()(request)
    yield Subject("sim", backend, lambda: backend.command_log[-1][1:] if backend.command_log else (0.0, 0.0), True)


def _turtlebot(frames: Path) -> Iterator[Subject]:
    from emulators.rig import real_backend

    with OpenCREmulator() as emu:
        backend = real_backend("turtlebot", emu.path, frames)
        yield Subject("turtlebot", backend, lambda: emu.goal, False)


def _dynamixel(frames: Path) -> Iterator[Subject]:
    from emulators.rig import real_backend

    with XM430PairEmulator() as emu:
        backend = real_backend("dynamixel", emu.path, frames)
        yield Subject("dynamixel", backend, emu.body_velocity, False)


MAKERS = {"sim": _sim, "turtlebot": _turtlebot, "dynamixel": _dynamixel}


@pytest.fixture(params=NAMES)
def subject(request: Any, frames: Path) -> Iterator[Subject]:
    maker = MAKERS[request.param](frames)
    made = next(maker)
    try:
        yield made
    finally:
        made.backend.close()
        maker.close()


@pytest.fixture
def started(subject: Subject) -> Subject:
    subject.backend.start()
    return subject


def run(subject: Subject, seconds: float, linear: float = 0.0, angular: float = 0.0) -> None:
    """Command and advance for ``seconds`` (simulated seconds in the simulator, wall time otherwise)."""
    if subject.simulated:
        for _ in range(max(1, round(seconds / TICK_S))):
            subject.backend.command(linear, angular)
            subject.backend.advance(TICK_S)
    else:
        drive(subject.backend, seconds, linear, angular)


def test_every_shipped_backend_is_in_the_table_and_covered_here() -> None:
    from hal.backends import _BUILTIN

    assert sorted(entry.name for entry in _BUILTIN) == sorted(NAMES)
    for name in NAMES:
        assert get_backend(name).has(CAMERA) and get_backend(name).has(ODOMETRY)


def test_the_table_builds_the_backend_unstarted(subject: Subject) -> None:
    assert isinstance(subject.backend, Backend)
    assert subject.backend.latest_frame() is None  # nothing acquired before start()
    assert subject.backend.last_command is None


def test_start_then_close_twice(subject: Subject) -> None:
    backend = subject.backend
    backend.start()
    backend.close()
    backend.close()  # idempotent
    assert subject.wheels() == (0.0, 0.0)


def test_now_is_monotonic_and_advance_lets_time_pass(started: Subject) -> None:
    backend = started.backend
    times = [backend.now()]
    for _ in range(6):
        backend.advance(TICK_S)
        times.append(backend.now())
    assert all(b >= a for a, b in zip(times, times[1:]))
    assert times[-1] - times[0] >= 5 * TICK_S - 1e-9


def test_frames_are_rgb_uint8_with_rising_seq_and_stamps_on_the_backend_clock(started: Subject) -> None:
    backend = started.backend
    assert wait_for(lambda: (backend.advance(TICK_S), backend.latest_frame())[1] is not None)
    seen: list[Frame] = []
    for _ in range(8):
        backend.advance(TICK_S)
        frame = backend.latest_frame()
        assert frame is not None
        seen.append(frame)
    for frame in seen:
        assert isinstance(frame.image, np.ndarray) and frame.image.dtype == np.uint8
        assert frame.image.ndim == 3 and frame.image.shape[2] == 3 and frame.image.shape[:2] == (480, 640)
        assert isinstance(frame.seq, int) and frame.stamp <= backend.now() + 1e-9
    assert all(b.seq >= a.seq and b.stamp >= a.stamp for a, b in zip(seen, seen[1:]))
    assert seen[-1].seq > seen[0].seq  # new frames keep coming


@pytest.mark.parametrize("v,w", [(5.0, 50.0), (-3.0, -9.0), (float("nan"), 1e9), (0.1, float("nan")),
                                 (float("inf"), float("-inf"))])
def test_commands_are_clamped_to_the_platform_limits(started: Subject, v: float, w: float) -> None:
    backend = started.backend
    backend.command(v, w)
    lin, ang = backend.last_command
    assert math.isfinite(lin) and math.isfinite(ang)
    assert abs(lin) <= backend.max_linear + 1e-9 and abs(ang) <= backend.max_angular + 1e-9
    if math.isnan(v):
        assert lin == 0.0  # NaN is no command
    if math.isnan(w):
        assert ang == 0.0
    run(started, 0.15, v, w)
    dv, dw = started.wheels()
    assert abs(dv) <= backend.max_linear + 1e-3 and abs(dw) <= backend.max_angular + 1e-2


def test_a_command_within_the_limits_reaches_the_wheels(started: Subject) -> None:
    run(started, 0.3, 0.1, 0.2)
    assert started.backend.last_command == pytest.approx((0.1, 0.2), abs=0.01)
    assert wait_for(lambda: started.wheels() == pytest.approx((0.1, 0.2), abs=0.01))


def test_stop_gives_zero(started: Subject) -> None:
    run(started, 0.3, 0.1, 0.3)
    started.backend.stop()
    assert started.backend.last_command == (0.0, 0.0)
    run(started, 0.1)
    assert wait_for(lambda: started.wheels() == (0.0, 0.0), timeout=0.15)  # close did it, not a device timeout


def test_odometry_is_present_and_follows_the_drive(started: Subject) -> None:
    run(started, 0.6, 0.15, 0.0)
    run(started, 0.15)
    odo = started.backend.odometry()
    assert isinstance(odo, Odometry) and odo.stamp <= started.backend.now() + 1e-9
    assert odo.x > 0.03 and abs(odo.y) < 0.03  # it drove forward, along its heading


def test_imu_presence_matches_the_table(started: Subject) -> None:
    run(started, 0.1)
    imu = started.backend.imu()
    if get_backend(started.name).has(IMU):
        assert isinstance(imu, Imu) and imu.tilt == pytest.approx(0.0, abs=0.05)
        assert imu.accel[2] == pytest.approx(9.81, abs=0.1)
    else:
        assert imu is None


def test_close_leaves_the_wheels_at_zero(started: Subject) -> None:
    run(started, 0.3, 0.15, 0.4)
    started.backend.close()
    assert wait_for(lambda: started.wheels() == (0.0, 0.0), timeout=0.15)  # close did it, not a device timeout
