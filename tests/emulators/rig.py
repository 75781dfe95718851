"""Small helpers for driving a real backend against an emulator in tests."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

from hal.backends import BuildRequest, get_backend
from hal.base import Backend
from hal.config import RobotSpec

TICK_S = 0.05


def robot_spec(backend: str, port: str, **overrides: Any) -> RobotSpec:
    """A robot section for an emulator; a generous reply timeout, as the emulator shares our CPU."""
    return RobotSpec.model_validate({"backend": backend, "port": port, "serial_timeout_s": 0.25, **overrides})


def real_backend(name: str, port: str, frames: Path, **overrides: Any) -> Backend:
    """A real backend (not started) on ``port`` with a camera replaying ``frames``, built as
    `run-mission` builds it: through the backend table (hal/backends.py)."""
    robot = robot_spec(name, port, camera={"source": str(frames), "loop": True}, **overrides)
    return get_backend(name).builder()(BuildRequest(robot=robot, base_dir=frames))


def frame_folder(folder: Path, n: int = 4) -> Path:
    """A few floor-grey 640x480 frames: a camera for tests that are not about the camera."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.full((480, 640, 3), 150 + i, np.uint8))
    return folder


def drive(backend: Any, seconds: float, linear: float, angular: float) -> None:
    """What the runner does: command, then advance one tick, for ``seconds`` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        backend.command(linear, angular)
        backend.advance(TICK_S)


def wait_for(condition: Callable[[], bool], timeout: float = 3.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.005)
    return condition()
