"""Every limit on what a file can make this code do: sizes, YAML nodes, counts, pixels, log records.

A 1 KB mission of nested YAML aliases once expanded to 6.5 GB, a 2.7 MB PNG to 16.7 GB, and
100 000 offices passed unnoticed. Each number a file can raise now has a limit here (the
README's Limits table lists them), checked when the file is read, before the work it would
cause, with an error that names the file, line and column, and says the limit.

The pixel budgets are the hardware layer's (:mod:`hal.image_limits`, which hal/ uses without
importing missions/); the run-log limits are used by :mod:`missions.telemetry.reader`.
"""

from __future__ import annotations

from typing import Any, Callable

from hal.image_limits import MAX_FRAME_PIXELS, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE
from missions.errors import MissionError

__all__ = ["MAX_FRAME_PIXELS", "MAX_IMAGE_PIXELS", "MAX_IMAGE_SIDE", "check_counts", "check_calibration_counts",
           "too_large"]

# ------------------------------------------------------------------ files and YAML

#: Largest mission file (the shipped ones are 4-6 KB; 1000 labelled offices are ~40 KB).
MAX_MISSION_BYTES = 256 * 1024
#: Largest calibration file (`mission calibrate` writes ~4 KB for 4 colours and 12 offices).
MAX_CALIBRATION_BYTES = 512 * 1024
#: Most YAML nodes a file may hold, counting each alias (``*name``) and merge (``<<: *name``)
#: as the nodes it repeats: the loader, the position index and validation never walk more.
MAX_YAML_NODES = 20_000
#: Deepest nesting of YAML collections (a mission needs 6; aliases count as what they repeat).
MAX_YAML_DEPTH = 32

# ------------------------------------------------------------------ counts in a mission

#: Offices on the map (the Bayes filter and the measurement tables grow with them).
MAX_OFFICES = 1000
#: Colour classes (``colours.classes``; the palette may hold these plus floor and line).
MAX_COLOURS = 32
#: Entries of ``sim.lighting.changes``.
MAX_LIGHTING_CHANGES = 500
#: Entries of each list under ``sim.faults`` (camera_dropouts, kidnaps, ...), and passes per missed patch.
MAX_FAULTS = 100
#: Entries of ``sim.faults.missed_patches``: each one is a whole extra copy of the simulated floor.
MAX_MISSED_PATCHES = 8
#: Offsets of ``localization.state_model``.
MAX_STATE_OFFSETS = 32
#: Tasks of a mission (``tasks:``; each is a branch of the tree).
MAX_TASKS = 100
#: Nodes of a tree a mission gives (``tree:``, in YAML or in an XML file): missions/trees.py counts them.
MAX_TREE_NODES = 2000
#: Largest BehaviorTree.CPP XML tree file (``mission show --xml missions/lab.yaml`` writes ~12 KB).
MAX_TREE_FILE_BYTES = 1_000_000

#: Fault lists under ``sim.faults`` (for the per-list limit).
FAULT_KINDS = ("camera_dropouts", "frozen_frames", "corrupted_frames", "lighting_steps", "missed_patches",
               "false_patches", "kidnaps", "wheel_slips", "line_gaps")

# ------------------------------------------------------------------ run logs (MCAP)

#: Largest single MCAP record (a camera frame is ~30 KB of base64 JPEG).
MAX_LOG_RECORD_BYTES = 16 * 1024 * 1024
#: Largest decompressed MCAP chunk (the writer's chunks are ~1 MB).
MAX_LOG_CHUNK_BYTES = 64 * 1024 * 1024
#: Most messages kept in memory from one run log, camera frames not counted (they are streamed):
#: ~6 per tick, so 20 Hz ticks for about 2 hours.
MAX_LOG_MESSAGES = 1_000_000

README = "README, Limits"


def too_large(what: str, count: int, limit: int, unit: str = "") -> str:
    """'<count> <what>; at most <limit> are allowed (README, Limits)'."""
    return f"{_n(count)} {what}{unit}; at most {_n(limit)} are allowed ({README})"


def _n(number: int) -> str:
    return f"{number:,}".replace(",", " ")


Where = Callable[[tuple[Any, ...]], str]


def _length(data: Any, path: tuple[Any, ...]) -> int | None:
    for part in path:
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return len(data) if isinstance(data, (list, dict)) else None


def _check(data: Any, where: Where, path: tuple[Any, ...], limit: int, what: str) -> None:
    n = _length(data, path)
    if n is not None and n > limit:
        raise MissionError(too_large(what, n, limit), where=where(path), field=".".join(str(p) for p in path))


def check_counts(data: Any, where: Where) -> None:
    """Refuse a mission (plain data, before validation) with more of anything than the limits allow."""
    _check(data, where, ("map", "offices"), MAX_OFFICES, "offices")
    _check(data, where, ("targets",), MAX_OFFICES, "targets")
    _check(data, where, ("colours", "classes"), MAX_COLOURS, "colour classes")
    _check(data, where, ("sim", "palette"), MAX_COLOURS + 2, "palette colours")
    _check(data, where, ("sim", "lighting", "changes"), MAX_LIGHTING_CHANGES, "lighting changes")
    _check(data, where, ("localization", "state_model", "offsets"), MAX_STATE_OFFSETS, "state-model offsets")
    _check(data, where, ("tasks",), MAX_TASKS, "tasks")
    for kind in FAULT_KINDS:
        limit = MAX_MISSED_PATCHES if kind == "missed_patches" else MAX_FAULTS
        _check(data, where, ("sim", "faults", kind), limit, f"{kind.replace('_', ' ')}")
    missed = (data.get("sim") or {}).get("faults") if isinstance(data, dict) and isinstance(data.get("sim"), dict) else None
    if isinstance(missed, dict) and isinstance(missed.get("missed_patches"), list):
        for i, entry in enumerate(missed["missed_patches"]):
            if isinstance(entry, dict):
                _check(data, where, ("sim", "faults", "missed_patches", i, "passes"), MAX_FAULTS, "passes")


def check_calibration_counts(data: Any, where: Where) -> None:
    """The same for a calibration file."""
    _check(data, where, ("map",), MAX_OFFICES, "offices")
    _check(data, where, ("classes",), MAX_COLOURS, "colour classes")
    _check(data, where, ("measurement_model",), MAX_COLOURS, "rows")
    _check(data, where, ("confusion_counts",), MAX_COLOURS, "rows")
    _check(data, where, ("notes",), MAX_FAULTS, "notes")


def read_text(path: Any, limit: int, what: str = "file") -> str:
    """The UTF-8 text of ``path``, refused (MissionError naming the file) past ``limit`` bytes.

    Reads at most ``limit + 1`` bytes, so /dev/zero or a 10 GB file cost no more than that.
    OSError and UnicodeDecodeError are the caller's to report.
    """
    with open(path, "rb") as f:
        raw = f.read(limit + 1)
    if len(raw) > limit:
        raise MissionError(f"the {what} is larger than {_n(limit)} bytes, the most that is read (README, Limits)",
                           where=str(path))
    return raw.decode("utf-8")


#: Coarsest floor resolution: a floor image is resampled to at least this (hal.sim.world_image.MAX_MPP).
FLOOR_MPP = 0.005
#: Largest simulated floor (the same budget as missions.checks.MAX_FLOOR_PX for generated floors).
MAX_FLOOR_PIXELS = 16_000_000


def check_floor_image(world: Any, base_dir: Any, fail: Callable[..., MissionError]) -> None:
    """An image world's picture: refused from its header above the pixel budget, and a ``size_m``
    that would resample it past the floor budget, before anything is decoded."""
    from pathlib import Path

    from hal.image_limits import check_file

    image, size_m = getattr(world, "image", None), getattr(world, "size_m", None)
    if image is None or size_m is None:
        return
    path = Path(base_dir) / image
    if path.is_file():
        reason = check_file(path, MAX_IMAGE_PIXELS)
        if reason:
            raise fail(f"{path}: {reason}", "sim", "world", "image")
    px = (size_m[0] / FLOOR_MPP) * (size_m[1] / FLOOR_MPP)
    if px > MAX_FLOOR_PIXELS:
        raise fail(f"a {size_m[0]:g} x {size_m[1]:g} m floor is {px / 1e6:.0f} million pixels at {FLOOR_MPP * 1000:g} mm "
                   f"per pixel; at most {MAX_FLOOR_PIXELS / 1e6:.0f} million are simulated (README, Limits)",
                   "sim", "world", "size_m")
