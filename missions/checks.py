"""Cross-field checks that a schema alone cannot express, each pointing at the YAML node."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hal.backends import (
    CAPABILITIES,
    IMU,
    ODOMETRY,
    BackendEntry,
    backend_names,
    get_backend,
)
from hal.errors import ConfigError
from hal.sim.config import CAMERA_GEOMETRY, GeneratedWorld
from hal.sim.spacing import world_spacing
from missions.calibration_file import attach_calibration
from missions.errors import MissionError
from missions.limits import check_floor_image
from missions.loaded import LoadedMission, PlannedTask
from missions.schema import (
    DriveAction,
    Mission,
    Office,
    ReturnTo,
    Task,
    TurnAction,
    WaitAction,
)
from missions.yaml_positions import PositionIndex
from perception.config import NearestColours

NOTHING = "nothing"
TOLERANCE = 1e-6


def resolve(spec: Mission, positions: PositionIndex, path: Path, *, calibration_required: bool = True) -> LoadedMission:
    """Check ``spec`` and resolve labels to office indices (and load a referenced calibration)."""

    def fail(message: str, *field: Any) -> MissionError:
        return MissionError(message, where=positions.where(tuple(field)), field=".".join(str(f) for f in field))

    spec, colour_spec = attach_calibration(spec, positions, path, required=calibration_required)
    known = list(colour_spec.classes)
    if NOTHING in known:
        raise fail(f"'{NOTHING}' is reserved for 'no patch'; rename the class", "colours", "classes")
    if isinstance(spec.colours, NearestColours):
        for reserved in ("floor", "line"):
            if reserved in known:
                raise fail(f"'{reserved}' is given by colours.{reserved}, not as a class", "colours", "classes")

    colours: list[str] = []
    labels: list[str] = []
    for i, office in enumerate(spec.map.offices):
        colour, label = (office.colour, office.label) if isinstance(office, Office) else (office, None)
        if colour not in known:
            raise fail(f"unknown colour '{colour}'; expected one of {', '.join(known)} (from colours.classes)",
                       "map", "offices", i, *(("colour",) if isinstance(office, Office) else ()))
        colours.append(colour)
        labels.append(str(label) if label is not None and not isinstance(label, bool) else str(i))
    if len(set(labels)) != len(labels):
        dup = next(label for label in labels if labels.count(label) > 1)
        raise fail(f"office label '{dup}' is used twice; labels must be unique", "map", "offices")

    given_labels = {lab for i, lab in enumerate(labels) if lab != str(i)}

    def office_index(ref: int | str, *field: Any) -> int:
        if isinstance(ref, bool):
            raise fail("expected an office index or label", *field)
        if isinstance(ref, int) and str(ref) in given_labels:
            return labels.index(str(ref))  # a number that is an office's label means that office
        if isinstance(ref, int):
            if not 0 <= ref < len(colours):
                raise fail(f"office {ref} is not on the map; expected an index 0..{len(colours) - 1} or a label", *field)
            return ref
        if ref in labels:
            return labels.index(ref)
        if ref.isdigit() and int(ref) < len(colours):
            return int(ref)
        raise fail(f"office '{ref}' is not on the map; expected an index 0..{len(colours) - 1} or one of the labels", *field)

    if (spec.targets is None) == (spec.tasks is None):
        raise fail("expected either targets (offices to deliver to) or tasks (what to do where), not "
                   + ("both" if spec.targets is not None else "neither"), *(("tasks",) if spec.tasks else ()))
    # independent problems are all collected (mission check lists them), each on its own line
    problems: list[MissionError] = []

    def noted(check: Any, *args: Any) -> Any:
        try:
            return check(*args)
        except MissionError as exc:
            problems.append(exc)
            return None

    if spec.targets is not None:
        targets = [office for office in (noted(office_index, t, "targets", i) for i, t in enumerate(spec.targets))
                   if office is not None]
        if len(set(targets)) != len(targets):
            raise fail("a target is listed twice", "targets")
        tasks = tuple(PlannedTask(t, "deliver", "deliver") for t in targets)
    else:
        tasks = tuple(_plan(task, office_index(task.at, "tasks", i, "at"), office_index, i)
                      for i, task in enumerate(spec.tasks or ()))
        targets = [task.office for task in tasks if task.kind == "deliver"]
    finish_office = None
    if isinstance(spec.finish, ReturnTo):
        finish_office = office_index(spec.finish.return_to, "finish", "return_to")
    start = office_index(spec.map.start_before, "map", "start_before")

    if spec.robot.backend not in backend_names():
        raise fail(f"no backend named '{spec.robot.backend}'; expected one of {', '.join(backend_names())}",
                   "robot", "backend")
    missing_capability(spec, get_backend(spec.robot.backend), fail)  # e.g. a lift guard on a robot with no IMU
    noted(_check_state_model, spec, fail)
    noted(_check_odometry_spacing, spec, len(colours), fail)
    noted(_check_measurement_model, spec, set(colours), known, fail)
    noted(_check_one_camera, positions, fail)
    noted(_check_bands, spec, fail)
    if spec.sim is not None:
        noted(_check_palette, spec, set(colours), fail)
        noted(_check_world_size, spec, fail)
        noted(check_floor_image, spec.sim.world, path.parent, fail)  # from the image's header, before decoding it
        noted(_check_faults, spec, len(colours), fail)
    elif spec.robot.backend == "sim":
        raise fail("the simulator needs the mission's sim: section (the simulated world), which is missing; "
                   "add one, or name a real robot", "robot", "backend")
    if problems:
        raise first_of(problems)
    return LoadedMission(spec, path, positions, tuple(colours), tuple(labels), tuple(targets), start, colour_spec,
                         tasks, spec.tasks is not None, finish_office)


def first_of(problems: list[MissionError]) -> MissionError:
    """The first problem in the file, carrying the others (in file order) in ``also``."""
    def position(error: MissionError) -> tuple[int, int]:
        parts = error.where.rsplit(":", 2)
        try:
            return int(parts[-2]), int(parts[-1])
        except (IndexError, ValueError):
            return (0, 0)

    every = sorted((p for error in problems for p in (error, *error.also)), key=position)
    first = every[0]
    first.also = every[1:]
    return first


def _plan(task: Task, office: int, office_index: Any, i: int) -> PlannedTask:
    """A task as the compiler builds it: its kind, its steps, where it goes when it fails."""
    back = office_index(task.on_failure.return_to, "tasks", i, "on_failure", "return_to") if task.on_failure else None
    common = {"side": task.side, "optional": task.optional, "retries": task.retries, "timeout_s": task.timeout_s,
              "on_failure_office": back}
    do = task.do
    if isinstance(do, str):
        return PlannedTask(office, do, do + (" (right)" if task.side == "right" and do != "signal" else ""), **common)
    if isinstance(do, WaitAction):
        return PlannedTask(office, "wait", f"wait {do.wait.s:g} s", steps=(("wait", do.wait.s),), **common)
    steps: list[tuple[str, float]] = []
    for step in do:
        if isinstance(step, TurnAction):
            steps.append(("turn", step.turn.deg))
        elif isinstance(step, DriveAction):
            steps.append(("drive", step.drive.m))
        else:
            steps.append(("pause", step.pause.s))
    return PlannedTask(office, "actions", ", ".join(f"{verb} {value:g}" for verb, value in steps), steps=tuple(steps),
                       **common)


def needed_capabilities(spec: Mission) -> dict[str, tuple[str, ...]]:
    """capability -> the mission field that needs it (the first one found)."""
    needs: dict[str, tuple[str, ...]] = {}
    if spec.safety.lift is not None:
        needs.setdefault(IMU, ("safety", "lift"))
    if spec.delivery.turn_control == "odometry":
        needs.setdefault(ODOMETRY, ("delivery", "turn_control"))
    if spec.line_following.lost_line.search is not None:
        needs.setdefault(ODOMETRY, ("line_following", "lost_line", "search"))
    if spec.crossing.hold_heading:
        needs.setdefault(ODOMETRY, ("crossing", "hold_heading"))
    return needs


def missing_capability(spec: Mission, entry: BackendEntry, fail: Any) -> None:
    """Raise ``fail(message, *field)`` for the first setting ``entry``'s backend cannot serve."""
    for capability, field in needed_capabilities(spec).items():
        if not entry.has(capability):
            have = ", ".join(sorted(entry.capabilities)) or "nothing"
            raise fail(f"needs {CAPABILITIES[capability]}, which the '{entry.name}' backend does not have "
                       f"(it has {have}); remove the setting or choose another robot.backend", *field)


MAX_FLOOR_PX = 16_000_000  # a generated floor is built in float32 with a few full-size helpers: ~1 GB here


def _check_world_size(spec: Mission, fail: Any) -> None:
    g = spec.sim.world
    if isinstance(g, GeneratedWorld):
        px = math.ceil((g.width_m + 2 * g.margin_m) / g.resolution_m) * math.ceil((g.height_m + 2 * g.margin_m) / g.resolution_m)
        if px > MAX_FLOOR_PX:
            raise fail(f"the floor image would have {px / 1e6:.0f} million pixels; expected at most "
                       f"{MAX_FLOOR_PX / 1e6:.0f} million: use a coarser resolution_m or a smaller loop", "sim", "world")


def _check_faults(spec: Mission, n_offices: int, fail: Any) -> None:
    """Injected faults must name offices on the map and colours in the palette."""
    faults = spec.sim.faults
    for kind in ("missed_patches", "false_patches", "kidnaps", "line_gaps"):
        for i, fault in enumerate(getattr(faults, kind)):
            key = "office" if kind == "missed_patches" else "to_office" if kind == "kidnaps" else "after_office"
            office = getattr(fault, key)
            if office >= n_offices:
                raise fail(f"office {office} is not on the map; expected an index 0..{n_offices - 1}",
                           "sim", "faults", kind, i, key)
    for i, stain in enumerate(faults.false_patches):
        if stain.colour not in spec.sim.palette:
            raise fail(f"unknown colour '{stain.colour}'; expected one of {', '.join(spec.sim.palette)} (sim.palette)",
                       "sim", "faults", "false_patches", i, "colour")


def _check_odometry_spacing(spec: Mission, n_offices: int, fail: Any) -> None:
    """``localization.odometry.spacing_m``: one distance per office, or ``world`` over a world that has them."""
    odometry = spec.localization.odometry
    if odometry is None:
        return
    field = ("localization", "odometry", "spacing_m")
    if odometry.spacing_m == "calibration":
        return  # the calibration file's distances, checked where it is read (missions/calibration_file.py)
    if odometry.spacing_m != "world":
        if len(odometry.spacing_m) != n_offices:
            raise fail(f"expected {n_offices} distances (one per office, from its patch to the next, the last back "
                       f"to the first), found {len(odometry.spacing_m)}", *field)
        return
    if spec.sim is None or not isinstance(spec.sim.world, GeneratedWorld):
        # on the robot 'world' means colours alone (run-mission says so); an image or Gazebo world's
        # spacing is read from its drawing when the mission is compiled (building it here costs seconds)
        return
    try:
        world_spacing(["office"] * n_offices, 0, spec.sim)
    except ConfigError as exc:
        raise fail(exc.detail, *field) from None


def _check_state_model(spec: Mission, fail: Any) -> None:
    model = spec.localization.state_model
    if len(set(model.offsets)) != len(model.offsets):
        raise fail("offsets must be distinct", "localization", "state_model", "offsets")
    for name in ("forward", "stay", "backward"):
        row = getattr(model, name)
        if len(row) != len(model.offsets):
            raise fail(f"expected {len(model.offsets)} probabilities (one per offset {model.offsets}), got {len(row)}",
                       "localization", "state_model", name)
        total = math.fsum(row)
        if abs(total - 1.0) > TOLERANCE:
            raise fail(f"probabilities must sum to 1, they sum to {total:.6g}", "localization", "state_model", name)


def _check_measurement_model(spec: Mission, used: set[str], known: list[str], fail: Any) -> None:
    table = spec.localization.measurement_model
    readings = [*known, NOTHING]
    for true_colour in known:
        if true_colour not in table:
            if true_colour in used:
                raise fail(f"no row for colour '{true_colour}'; expected p(z | {true_colour}) for z in {', '.join(readings)}",
                           "localization", "measurement_model")
    for true_colour, row in table.items():
        if true_colour not in known:
            raise fail(f"unknown colour '{true_colour}'; expected one of {', '.join(known)}",
                       "localization", "measurement_model", true_colour)
        for z in row:
            if z not in readings:
                raise fail(f"unknown reading '{z}'; expected one of {', '.join(readings)}",
                           "localization", "measurement_model", true_colour, z)
        missing = [z for z in readings if z not in row]
        if missing:
            raise fail(f"missing readings {', '.join(missing)}; every row needs all of {', '.join(readings)}",
                       "localization", "measurement_model", true_colour)
        total = math.fsum(row.values())
        if abs(total - 1.0) > TOLERANCE:
            raise fail(f"p(z | {true_colour}) must sum to 1 over the readings, it sums to {total:.6g}",
                       "localization", "measurement_model", true_colour)


def _check_bands(spec: Mission, fail: Any) -> None:
    for field, band in (("line", spec.perception.line.band), ("colour", spec.perception.colour.band)):
        top, bottom = band.rows
        if not top < bottom:
            raise fail(f"expected top < bottom, got [{top}, {bottom}]", "perception", field, "band", "rows")
    sp = spec.line_following.setpoint_px
    width = (spec.sim.camera if spec.sim is not None else spec.robot.camera).width
    if spec.line_following.error == "px" and sp >= width:  # 'm' steers on setpoint_m: no pixel set-point
        raise fail(f"setpoint {sp} is outside the {width}-pixel-wide image", "line_following", "setpoint_px")


#: Where the camera keys that used to be under sim.camera live now.
MOVED_CAMERA_KEYS = {"x_m": "mount.x_m", "z_m": "mount.z_m", "pitch_deg": "mount.pitch_deg"}


def _check_one_camera(positions: PositionIndex, fail: Any) -> None:
    """The camera's optics and mount are declared once, under robot.camera; sim.camera holds lens effects."""
    for key in CAMERA_GEOMETRY:
        if ("sim", "camera", key) in positions.values:
            moved = MOVED_CAMERA_KEYS.get(key, key)
            raise fail(f"the camera is declared once, under robot.camera: move this to robot.camera.{moved} "
                       "(sim.camera keeps only simulation effects such as vignetting)", "sim", "camera", key)


def _check_palette(spec: Mission, used: set[str], fail: Any) -> None:
    for name in sorted(used | {"floor", "line"}):
        if name not in spec.sim.palette:
            raise fail(f"no colour for '{name}'; the palette needs floor, line and every map colour", "sim", "palette")
