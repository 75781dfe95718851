"""Fixtures shared by the backend tests: a camera folder, the emulated devices, backends built through the table."""

from __future__ import annotations

from typing import Any, Callable, Iterator

import pytest
from emulators.opencr import OpenCREmulator
from emulators.rig import frame_folder, real_backend
from emulators.xm430 import XM430PairEmulator

from hal.base import Backend


@pytest.fixture(scope="session")
def frames(tmp_path_factory: pytest.TempPathFactory):
    """A few floor-grey 640x480 frames: the camera of every emulated robot."""
    return frame_folder(tmp_path_factory.mktemp("frames"))


@pytest.fixture
def opencr() -> Iterator[OpenCREmulator]:
    """An emulated OpenCR (ROS 2 firmware) on a pseudo-terminal: the `turtlebot` backend's device."""
    with OpenCREmulator() as emu:
        yield emu


@pytest.fixture
def xm430() -> Iterator[XM430PairEmulator]:
    """Two emulated XM430-W210 wheel motors behind a U2D2: the `dynamixel` backend's device."""
    with XM430PairEmulator() as emu:
        yield emu


@pytest.fixture
def backends(frames) -> Iterator[Callable[..., Backend]]:
    """``backends(name, device=None, start=True, **robot_overrides)``: a real backend built through
    the table on ``device``'s port (no device: /dev/null, never started); closed at teardown."""
    made: list[Backend] = []

    def make(name: str, device: Any = None, *, start: bool = True, **overrides: Any) -> Backend:
        if device is None:
            return real_backend(name, "/dev/null", frames, **overrides)
        backend = real_backend(name, device.path, frames, **overrides)
        made.append(backend)
        if start:
            backend.start()
        return backend

    yield make
    for backend in reversed(made):
        backend.close()


@pytest.fixture(scope="session", autouse=True)
def run_logs_in_a_temporary_folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Every run a test starts without --log (in-process or a child) logs into a temporary folder,
    never the user's ./runs, where `mission report runs/` would pick a test's log as the newest."""
    import os

    from missions.commands.cli import LOG_DIR_ENV

    previous = os.environ.get(LOG_DIR_ENV)
    os.environ[LOG_DIR_ENV] = str(tmp_path_factory.mktemp("runs"))
    yield
    if previous is None:
        os.environ.pop(LOG_DIR_ENV, None)
    else:
        os.environ[LOG_DIR_ENV] = previous
