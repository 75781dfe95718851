"""The mission file format: the sections each layer owns, composed into one model.

Every model forbids unknown keys, so a typo is an error rather than a silently ignored
setting. Each layer owns its settings (perception/config.py, localization/config.py,
behaviours/config.py, hal/config.py, hal/sim/config.py); this module adds the map, the
targets, the tick rate and the run log, and composes them. Cross-field checks (targets on
the map, colours known, tables normalised) live in :mod:`missions.checks` so that their
errors can point at the offending YAML node.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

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
from hal.sim.randomize import declared_camera, randomized_spec
from localization.config import Localization
from perception.config import ColourSpec, Perception


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Office(Strict):
    colour: str = Field(description="Colour name of the office patch (a key of `colours.classes`).")
    label: str | int | None = Field(
        None, description="Optional label, e.g. the office number on the door (an unquoted number is that label).")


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
    frame_format: Literal["jpeg", "png"] = Field(
        "jpeg", description="'png': lossless frames (larger); with frame_width at the camera's width and frames_hz at "
        "the tick rate, `--replay-from frames` then reproduces the run exactly (JPEG: readings may move a tick)."
    )
    flush_s: Annotated[float, Field(gt=0.0, le=60.0)] = Field(
        0.5, description="Write the log to disk at least this often (wall-clock seconds): a crash loses at most this much."
    )




# ---------------------------------------------------------------------- tasks


class Seconds(Strict):
    s: Annotated[float, Field(ge=0.0, le=3600.0)] = Field(description="Seconds.")


class WaitAction(Strict):
    wait: Seconds = Field(description="Stand still this long at the office.")


class TurnStep(Strict):
    deg: Annotated[float, Field(ge=-720.0, le=720.0)] = Field(description="Turn in place by this much (left positive).")


class DriveStep(Strict):
    m: Annotated[float, Field(ge=-5.0, le=5.0)] = Field(description="Drive straight this far (negative: back).")


class TurnAction(Strict):
    turn: TurnStep = Field(description="Turn in place (odometry), degrees.")


class DriveAction(Strict):
    drive: DriveStep = Field(description="Drive straight (odometry), metres.")


class PauseAction(Strict):
    pause: Seconds = Field(description="Stand still, seconds.")


Step = Union[TurnAction, DriveAction, PauseAction]


class ReturnTo(Strict):
    return_to: int | str = Field(description="Stop on this office's patch (index or label).")


class Laps(Strict):
    laps: Annotated[float, Field(gt=0.0, le=1000.0)] = Field(description="Stop after this many laps.")


class Task(Strict):
    """One thing to do at one office. Tasks are done in order: an office whose task is not next is passed."""

    at: int | str = Field(description="The office (index or label).")
    do: Literal["deliver", "pickup", "signal"] | WaitAction | list[Step] = Field(
        description="'deliver' (the mission's delivery manoeuvre), 'pickup' (the same, recorded as a pick-up), "
        "'signal' (the buzzer where the backend has one, else an event), {wait: {s: N}}, or a list of "
        "actions: turn: {deg: D}, drive: {m: D}, pause: {s: N}."
    )
    side: Literal["left", "right"] = Field("left", description="deliver/pickup: the office is on this side of the tape.")
    optional: bool = Field(False, description="A failed optional task is skipped; a failed critical one ends the mission.")
    retries: Annotated[int, Field(ge=0, le=10)] = Field(0, description="Try the task's actions again this many times.")
    timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] | None = Field(
        None, description="The task fails if its actions take longer than this (simulated or wall seconds)."
    )
    on_failure: ReturnTo | None = Field(
        None, description="When this critical task fails: go to that office and stop there (take the mail back)."
    )


# -------------------------------------------------------------------- mission


class Mission(Strict):
    name: str = Field(description="Human name of the mission.")
    description: str = Field("", description="Free text.")
    map: MapSpec = Field(description="The topological map.")
    targets: list[int | str] | None = Field(
        None, min_length=1, description="Offices to deliver to (index or label), in any order: shorthand for "
        "deliver tasks. Give either targets or tasks.")
    tasks: list[Task] | None = Field(None, min_length=1, description="What to do where, in order.")
    finish: Literal["stop"] | ReturnTo | Laps = Field(
        "stop", description="'stop' where the last task ended; {return_to: OFFICE}: then drive on and stop on that "
        "office's patch; {laps: N}: stop after N laps.")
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
    tree: str | dict[str, Any] | None = Field(
        None, description="The behaviour tree, if not the one the mission's sections make: a BehaviorTree.CPP v4 "
        "XML file (relative to the mission; `mission show --xml` writes one, Groot2 edits it) or a node "
        "({Type: {name, children | child, settings}}) composing registered node types (see missions/trees.py).")
    sim: SimSpec | None = Field(
        None, description="The simulated world (used with --sim or robot.backend: sim). A mission only for the robot "
        "may leave it out; it then cannot run on the simulator.")

    @model_validator(mode="after")
    def _one_camera(self) -> "Mission":
        """The simulator renders the robot's camera: ``robot.camera``'s optics and mount fill ``sim.camera``
        (a mission file may not set them there: missions/checks.py says where they moved)."""
        robot, sim = self.robot, self.sim
        if sim is None:  # a mission for the robot only: the camera is robot.camera alone
            return self
        if sim.randomize is not None:  # a random lab: drawn once here, its lens preset and tilt declared
            sim = randomized_spec(sim)  # (hal/sim/randomize.py)
            robot = robot.model_copy(update={"camera": declared_camera(sim.randomize, robot.camera)})
        camera = sim.camera.resolved(robot.camera)
        if camera is sim.camera and robot is self.robot and sim is self.sim:
            return self
        return self.model_copy(update={"robot": robot, "sim": sim.model_copy(update={"camera": camera})})
