"""The backend table: every backend by name, what it can do, and how it is built.

The one place a backend is chosen. The commands, `mission doctor`, the test rig and the
benchmarks all call :func:`get_backend` and ``entry.build(request)``; none of them imports a
concrete backend. Builders are named as ``"module:function"`` and imported only when used,
so the table costs nothing to read (no serial port, no OpenCV) and a broken optional backend
cannot break the others.

A third party adds a backend without editing this file: an entry point in the group
``mission_runner.backends`` whose object is a :class:`BackendEntry`::

    [project.entry-points."mission_runner.backends"]
    myrobot = "myrobot.backend:ENTRY"

The contract a backend must keep is :class:`hal.base.Backend`; ``tests/test_backend_contract.py``
checks it for every backend we ship.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Callable

from hal.base import Backend
from hal.config import RobotSpec
from hal.errors import BackendNotAvailable

#: What a mission may need from a backend (see :data:`CAPABILITIES` for what each means).
CAMERA, ODOMETRY, IMU, BUZZER, BATTERY, GROUND_TRUTH = "camera", "odometry", "imu", "buzzer", "battery", "ground_truth"
CAPABILITIES = {
    CAMERA: "camera frames (latest_frame)",
    ODOMETRY: "wheel odometry (odometry)",
    IMU: "tilt and acceleration (imu): the lift guard",
    BUZZER: "a buzzer to signal with",
    BATTERY: "battery voltage",
    GROUND_TRUTH: "the true pose and office (simulator only)",
}
ENTRY_POINT_GROUP = "mission_runner.backends"


@dataclass(frozen=True)
class BuildRequest:
    """Everything a backend is built from: plain settings, nothing of the mission layer.

    ``sim`` and the map fields are for the simulator; ``port`` and ``camera`` override
    ``robot.port`` and ``robot.camera.source`` on a real robot. ``world`` lets a caller that
    runs many seeds reuse one simulated world (it is expensive to draw).
    """

    robot: RobotSpec
    base_dir: Path
    sim: Any = None  # hal.sim.config.SimSpec
    offices: tuple[str, ...] = ()
    start_before: int = 0
    seed: int = 1
    realtime: bool = False
    port: str | None = None
    camera: int | str | None = None
    world: Any = None


@dataclass(frozen=True)
class BackendEntry:
    """One row of the table. ``build`` and ``diagnose`` are ``"module:function"`` or a callable.

    ``diagnose(robot, port, camera)`` yields ``(status, check, detail, fix)`` rows for
    `mission doctor` (never moving the robot); None: nothing to check (the simulator).
    """

    name: str
    summary: str
    capabilities: frozenset[str]
    build: str | Callable[[BuildRequest], Backend]
    diagnose: str | Callable[..., Any] | None = None
    simulated: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def builder(self) -> Callable[[BuildRequest], Backend]:
        return _resolve(self.build)

    def diagnoser(self) -> Callable[..., Any] | None:
        return _resolve(self.diagnose) if self.diagnose is not None else None

    def has(self, capability: str) -> bool:
        return capability in self.capabilities


def _resolve(target: str | Callable[..., Any]) -> Callable[..., Any]:
    if callable(target):
        return target
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


_BUILTIN = (
    BackendEntry("sim", "the simulator: a rendered camera over a floor drawing, a unicycle at the Waffle Pi's limits",
                 frozenset({CAMERA, ODOMETRY, IMU, GROUND_TRUTH}), "hal.sim.backend:build", None, simulated=True),
    BackendEntry("turtlebot", "TurtleBot3 Waffle Pi through its OpenCR (ROS 2 firmware), no ROS",
                 frozenset({CAMERA, ODOMETRY, IMU, BUZZER, BATTERY}), "hal.real.turtlebot:build",
                 "hal.real.diagnose:diagnose_turtlebot"),
    BackendEntry("dynamixel", "two XM430-W210 wheel motors on a U2D2, without the OpenCR",
                 frozenset({CAMERA, ODOMETRY, BATTERY}), "hal.real.xm430:build", "hal.real.diagnose:diagnose_xm430"),
)


def backends() -> dict[str, BackendEntry]:
    """Every backend: ours, then any an installed package registers (which cannot replace ours)."""
    table = {entry.name: entry for entry in _BUILTIN}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in table:
            continue
        try:
            entry = ep.load()
        except Exception:  # noqa: BLE001 - a broken plug-in must not take the others down
            continue
        if isinstance(entry, BackendEntry) and entry.name not in table:  # by its own name, too
            table[entry.name] = entry
    return table


def get_backend(name: str) -> BackendEntry:
    table = backends()
    if name not in table:
        raise BackendNotAvailable(f"no backend named '{name}'; expected one of {', '.join(table)}")
    return table[name]


def backend_names() -> list[str]:
    return list(backends())
