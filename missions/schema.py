"""The mission file format: the sections each layer owns, composed into one model.

Every model forbids unknown keys, so a typo is an error rather than a silently ignored
setting. Each layer owns its settings (perception/config.py, localization/config.py,
behaviours/config.py, hal/config.py, hal/sim/config.py); this module adds the map, the
targets, the tick rate and the run log, and composes them. Cross-field checks (targets on
the map, colours known, tables normalised) live in :mod:`missions.checks` so that their
errors can point at the offending YAML node.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from behaviours.config import (
    Crossing,
    Delivery,
    DoubleCheck,
    LineFollowing,
    PatchDetection,
    Safety,
    StopWhen,
)
from hal.config import RobotSpec
from hal.sim.config import SimSpec
from localization.config import Localization
from perception.config import ColourSpec, Perception


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Office(Strict):
    colour: str = Field(description="Colour name of the office patch (a key of `colours.classes`).")
    label: str | None = Field(None, description="Optional label, e.g. the office number on the door.")


class MapSpec(Strict):
    offices: list[str | Office] = Field(
        min_length=2,
        description="The offices in driving order: a colour name, or {colour, label}.",
    )
    start_before: int | str = Field(0, description="Office (index or label) the robot reaches first.")




class Runner(Strict):
    tick_hz: Annotated[float, Field(gt=0.0, le=200.0)] = Field(20.0, description="Tree ticks per second.")


class RunLogSpec(Strict):
    """The run log (MCAP, read by `mission report` and `run-mission --replay`); every tick is always logged."""

    frames_hz: Annotated[float, Field(ge=0.0, le=240.0)] = Field(
        1.0, description="Camera frames logged per second (0 = none). At the tick rate or more, "
        "`run-mission --replay` can re-run perception on the frames themselves."
    )
    frame_width: Annotated[int, Field(ge=16, le=4096)] = Field(
        320, description="Logged frames are scaled to this width, pixels (aspect ratio kept; never enlarged)."
    )
    jpeg_quality: Annotated[int, Field(ge=10, le=100)] = Field(80, description="JPEG quality of logged frames.")
    flush_s: Annotated[float, Field(gt=0.0, le=60.0)] = Field(
        0.5, description="Write the log to disk at least this often (wall-clock seconds): a crash loses at most this much."
    )




# -------------------------------------------------------------------- mission


class Mission(Strict):
    name: str = Field(description="Human name of the mission.")
    description: str = Field("", description="Free text.")
    map: MapSpec = Field(description="The topological map.")
    targets: list[int | str] = Field(min_length=1, description="Offices to deliver to (index or label).")
    colours: ColourSpec = Field(description="How patch colours are recognised.")
    perception: Perception = Field(Perception(), description="Where in the image the line and colour are read.")
    localization: Localization = Field(description="The Bayes filter over offices and when it may deliver.")
    line_following: LineFollowing = Field(description="How the robot follows the tape.")
    patch_detection: PatchDetection = Field(PatchDetection(), description="Debouncing of patch entry and exit.")
    double_check: DoubleCheck = Field(description="The second, confirming colour reading at a patch.")
    crossing: Crossing = Field(description="How the robot drives across a patch (the tape is hidden under it).")
    delivery: Delivery = Field(description="The delivery manoeuvre at a target office.")
    stop_when: StopWhen = Field(StopWhen(), description="When the mission is finished.")
    safety: Safety = Field(Safety(), description="Guards.")
    runner: Runner = Field(Runner(), description="Tick rate.")
    log: RunLogSpec = Field(RunLogSpec(), description="What the run log records (written unless `run-mission --no-log`).")
    robot: RobotSpec = Field(RobotSpec(), description="Which robot and its devices.")
    sim: SimSpec = Field(description="The simulated world (used with --sim or robot.backend: sim).")
