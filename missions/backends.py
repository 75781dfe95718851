"""Open the backend a mission runs on, through hal's backend table, with the mission's errors.

The mission layer's side of :mod:`hal.backends`: it fills a :class:`~hal.backends.BuildRequest`
from the mission, checks that the backend has every capability the mission needs (a lift
guard needs an IMU, an odometry turn needs odometry), and turns the backend's
:class:`~hal.errors.ConfigError` into a file:line:column :class:`MissionError`.
"""

from __future__ import annotations

from typing import Any, NoReturn

from hal.backends import (
    BackendEntry,
    BuildRequest,
    get_backend,
)
from hal.base import Backend
from hal.errors import BackendNotAvailable, ConfigError
from missions.checks import missing_capability
from missions.errors import MissionError
from missions.loaded import LoadedMission


def backend_entry(mission: LoadedMission, name: str | None = None) -> BackendEntry:
    """The table's entry for ``name`` (default: ``robot.backend``), as a located error if unknown."""
    name = name or mission.spec.robot.backend
    try:
        return get_backend(name)
    except BackendNotAvailable as exc:
        raise MissionError(f"{exc}; run with --sim to use the simulator", where=mission.where("robot", "backend"),
                           field="robot.backend") from None


def check_capabilities(mission: LoadedMission, entry: BackendEntry) -> None:
    """A located error for the first mission setting the backend cannot serve."""
    missing_capability(mission.spec, entry, lambda message, *field: MissionError(
        message, where=mission.where(*field), field=".".join(str(f) for f in field)))


def located(error: ConfigError, mission: LoadedMission) -> MissionError:
    """A backend's setting error, at the setting's place in the mission file."""
    parts: list[Any] = [int(p) if p.isdigit() else p for p in error.field.split(".")] if error.field else []
    return MissionError(error.detail, where=error.where or mission.where(*parts), field=error.field)


def open_backend(mission: LoadedMission, *, name: str | None = None, seed: int = 1, realtime: bool = False,
                 port: str | None = None, camera: int | str | None = None, world: Any = None) -> Backend:
    """Construct (not start) the backend ``name`` for ``mission``; nothing falls back to the simulator."""
    entry = backend_entry(mission, name)
    check_capabilities(mission, entry)
    if entry.name == "sim" and mission.spec.sim is None:
        raise_no_sim(mission)
    request = BuildRequest(robot=mission.spec.robot, base_dir=mission.base_dir, sim=mission.spec.sim,
                           offices=mission.colours, start_before=mission.start_before, seed=seed, realtime=realtime,
                           port=port, camera=camera, world=world)
    try:
        return entry.builder()(request)
    except ConfigError as exc:
        raise located(exc, mission) from None


def raise_no_sim(mission: LoadedMission) -> NoReturn:
    """--sim (or the simulator by name) on a mission for the robot only: a clear error, exit 2."""
    raise MissionError("this mission has no sim: section (it is for the robot only), so it cannot run on the "
                       "simulator; add a sim: section with the world, or leave out --sim", where=str(mission.path))


def sim_world(mission: LoadedMission) -> Any:
    """The simulated world the mission describes (drawn once; pass it to ``open_backend(world=...)``)."""
    if mission.spec.sim is None:
        raise_no_sim(mission)
    from hal.sim.worlds import (
        build_world,  # the simulator's own helper; only the sim needs a world
    )

    try:
        return build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    except ConfigError as exc:
        raise located(exc, mission) from None
