"""Every behaviour node type by name: its class, its settings, what it reads and writes.

The compiler, the calibration lap and the test rig build nodes only through :func:`build`,
so a node is configured the same way wherever it is used. A node type's settings are a
pydantic model (its typed "ports" of static configuration, as BehaviorTree.CPP calls
them); by default they come from one section of the mission (``section``), and a caller
may override single fields (``params``). ``reads`` and ``writes`` are the run-state fields
(:class:`behaviours.state.MissionState`) the node uses; ``tests/test_registry.py`` checks
them against the code, and that every field has its documented writers.

Adding a behaviour is one file (the class) plus one ``register(NodeType(...))`` line below
(or in your own module, for a plug-in)::

    register(NodeType("Beep", Beep, Params=BeepParams, reads=(), writes=("events",)))

Why not py_trees' own ports registry (``py_trees.ports``): its ports carry run-time data
through py_trees' process-global blackboard store and its registry is filled implicitly at
class definition; our nodes take static, range-checked settings validated with located
errors, and two runs in one process (tests, sweeps) must not share anything. The run
state stays one explicit object per run (:mod:`behaviours.state`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Literal

import py_trees
from pydantic import BaseModel, ConfigDict, Field

from behaviours.conditions import (
    CameraStale,
    DeliveryPending,
    MissionDone,
    NewPatch,
    OnPatch,
)
from behaviours.config import (
    Crossing,
    DoubleCheck,
    LiftDetection,
    LineFollowing,
    LineSearch,
    StopWhen,
)
from behaviours.lifted import Lifted, WhileLifted
from behaviours.localize import BayesUpdate, FinishDelivery
from behaviours.localize import DoubleCheck as DoubleCheckNode
from behaviours.motion import (
    CrossPatch,
    DriveFor,
    FollowLine,
    Halt,
    OdometryTurn,
    TimedTurn,
)
from behaviours.perceive import Perceive
from behaviours.record_lap import RecordLap
from behaviours.search import LineLost, SearchLine
from behaviours.tasks import (
    DriveDistance,
    FailTask,
    Signal,
    StartTask,
    TaskPending,
    TurnBy,
)
from behaviours.turn_round import TurnRound, WrongWayRound
from hal.camera_model import CameraModel
from hal.errors import ConfigError
from localization.config import Direction, Localization
from localization.odometry import SpacingModel

Status = py_trees.common.Status


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True)
class BuildContext:
    """What node settings default from: the mission's sections, handed down by the mission layer.

    ``sections`` is the validated mission (missions.schema.Mission: ``.perception``,
    ``.line_following``, ...); ``colour_spec`` the colour classifier's settings with any
    calibration read; ``n_offices`` the map's size; ``world_spacing_m`` the simulated world's
    along-loop distance from each patch to the next, when the mission asks for it.
    """

    sections: Any
    colour_spec: Any = None
    n_offices: int = 0
    world_spacing_m: tuple[float, ...] | None = None  # the simulated world's patch spacing (odometry spacing_m: world)


@dataclass(frozen=True)
class NodeType:
    """One registered node type. ``make(name, params, context)`` builds an instance."""

    name: str
    cls: type[py_trees.behaviour.Behaviour]
    make: Callable[[str, Any, BuildContext], py_trees.behaviour.Behaviour]
    Params: type[BaseModel] | None = None
    section: str | None = None  # dotted mission path the settings default to
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    summary: str = ""
    condition: bool = False
    defaults_from: Callable[[BuildContext], Any] | None = None  # settings made from the mission (not one section)

    def defaults(self, context: BuildContext) -> Any:
        """The settings from the mission section (or the Params model's own defaults)."""
        if self.defaults_from is not None:
            return self.defaults_from(context)
        if self.section is not None:
            value: Any = context.sections
            for part in self.section.split("."):
                value = getattr(value, part)
            return value
        return None


_REGISTRY: dict[str, NodeType] = {}


def register(node_type: NodeType) -> NodeType:
    if node_type.name in _REGISTRY and _REGISTRY[node_type.name] is not node_type:
        raise ValueError(f"node type '{node_type.name}' is already registered")
    _REGISTRY[node_type.name] = node_type
    return node_type


def node_types() -> dict[str, NodeType]:
    return dict(_REGISTRY)


def node_type(name: str) -> NodeType:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown node type '{name}'; expected one of {', '.join(sorted(_REGISTRY))}") from None


def settings(type_name: str, context: BuildContext, params: dict[str, Any] | None = None) -> Any:
    """The node's settings: the mission section's (or the model's defaults), with ``params`` applied.

    Raises pydantic.ValidationError for a bad parameter (the mission layer locates it).
    """
    nt = node_type(type_name)
    base = nt.defaults(context)
    if nt.Params is None:
        if params:
            raise ValueError(f"{type_name} takes no parameters")
        return base
    if base is None:
        return nt.Params.model_validate(params or {})
    if not params:
        return base
    return nt.Params.model_validate(_deep_merge(base.model_dump(), params))


def _deep_merge(base: Any, over: Any) -> Any:
    """``over`` on top of ``base``: mappings merge key by key, anything else replaces."""
    if isinstance(base, dict) and isinstance(over, dict):
        return {**base, **{k: _deep_merge(base.get(k), v) for k, v in over.items()}}
    return over


def build(type_name: str, name: str, context: BuildContext, params: dict[str, Any] | None = None,
          ) -> py_trees.behaviour.Behaviour:
    """A new node of ``type_name`` called ``name``, configured from ``context`` and ``params``."""
    nt = node_type(type_name)
    cfg = settings(type_name, context, params)
    node = nt.make(name, cfg, context)
    node.node_type = type_name  # type: ignore[attr-defined]  # what the tree views export and import
    node.node_settings = cfg  # type: ignore[attr-defined]
    return node


# ---------------------------------------------------------------- parameters


class DriveParams(_Params):
    speed: float = Field(0.0, ge=-0.26, le=0.26, description="Forward speed, m/s (0: stand still).")
    s: float = Field(ge=0.0, description="How long, seconds of the HAL clock.")


class TurnParams(_Params):
    deg: float = Field(ge=-360.0, le=360.0, description="Angle, degrees, counter-clockwise positive.")
    rate: float = Field(1.2, gt=0.0, le=1.82, description="Turn rate, rad/s.")


class HaltParams(_Params):
    status: Literal["running", "success"] = Field("running", description="Hold still (running) or succeed once.")


class DurationParams(_Params):
    s: float = Field(gt=0.0, description="Seconds.")


class TaskParams(_Params):
    task: int = Field(ge=-1, description="Index of the task (0 = the mission's first; -1: a way back).")


class DistanceParams(_Params):
    m: float = Field(ge=-5.0, le=5.0, description="Distance, metres (negative: backwards).")
    speed: float = Field(0.1, gt=0.0, le=0.26, description="Speed, m/s.")


class StaleParams(_Params):
    max_age_s: float = Field(gt=0.0, description="Frames older than this count as stale, seconds.")


class LostParams(_Params):
    after_s: float = Field(gt=0.0, description="No frame has shown the line for this long, seconds.")


class RecordLapParams(_Params):
    max_time_s: float = Field(gt=0.0, description="Fail the lap after this long.")
    rate: float = Field(0.05, gt=0.0, le=1.0, description="Floor and tape tracking rate.")


def spacing_model(cfg: Localization, c: BuildContext) -> SpacingModel | None:
    """The spacing map of ``localization.odometry`` (None without one: colours alone)."""
    odo = cfg.odometry
    if odo is None:
        return None
    n = c.n_offices
    if odo.spacing_m == "calibration":  # not read yet: only `mission calibrate`'s lap, which has no filter
        return None
    if odo.spacing_m == "world":
        if c.world_spacing_m is None:  # no simulated world (a robot-only mission): colours alone
            return None
        spacing = list(c.world_spacing_m)
    else:
        spacing = list(odo.spacing_m)
        if len(spacing) != n:
            raise ConfigError(f"expected {n} distances (one per office, the last back to the first), found "
                              f"{len(spacing)}", field="localization.odometry.spacing_m")
    return SpacingModel(spacing, sigma_floor_m=odo.sigma_floor_m, sigma_fraction=odo.sigma_fraction,
                        not_an_office_prior=odo.not_an_office_prior)


def _perceive(name: str, _: Any, c: BuildContext) -> Perceive:
    s = c.sections
    return Perceive(name, s.perception.line, s.perception.colour, c.colour_spec, safety=s.safety)


def _record_lap(name: str, p: RecordLapParams, c: BuildContext) -> RecordLap:
    s = c.sections
    return RecordLap(name, s.perception.line, s.perception.colour, c.n_offices, max_time_s=p.max_time_s, rate=p.rate)


_STATUS = {"running": Status.RUNNING, "success": Status.SUCCESS}

_FRAME = ("frame", "frame_age", "new_frame", "line")
_PERCEIVED = (*_FRAME, "reading_rgb", "colour", "colour_distance", "colour_fit", "line_seen", "tracker")

# ------------------------------------------------------------ the node types

register(NodeType("Perceive", Perceive, _perceive, reads=("pending", "searching", "lifted", "turn_round", "tracker"),
                  writes=(*_PERCEIVED, "line_lost_crossing", "events", "odometer"),
                  summary="newest frame -> line position, colour class, patch episodes"))
register(NodeType("RecordLap", RecordLap, _record_lap, RecordLapParams,
                  reads=("tracker", "finished"), writes=(*_FRAME, "tracker", "finished", "failure", "events", "odometer"),
                  summary="a calibration lap's Perceive: patches far from floor and tape, every frame recorded"))
register(NodeType("CameraStale", CameraStale, lambda n, p, c: CameraStale(n, p.max_age_s), StaleParams,
                  defaults_from=lambda c: StaleParams(max_age_s=c.sections.safety.stale_frame_s),
                  reads=("frame_age",), writes=("events",), condition=True,
                  summary="the newest frame is older than safety.stale_frame_s"))
register(NodeType("MissionDone", MissionDone, lambda n, p, c: MissionDone(n, p), StopWhen, "stop_when",
                  reads=("pending", "deliveries", "updates", "targets", "n_offices"), writes=("finished",),
                  condition=True, summary="stop_when holds"))
register(NodeType("DeliveryPending", DeliveryPending, lambda n, p, c: DeliveryPending(n), reads=("pending",),
                  condition=True, summary="a delivery was decided"))
register(NodeType("NewPatch", NewPatch, lambda n, p, c: NewPatch(n), reads=("tracker",), condition=True,
                  summary="on a patch not read yet"))
register(NodeType("OnPatch", OnPatch, lambda n, p, c: OnPatch(n), reads=("tracker",), condition=True,
                  summary="on a patch"))
register(NodeType("LineLost", LineLost, lambda n, p, c: LineLost(n, p.after_s), LostParams,
                  defaults_from=lambda c: LostParams(after_s=c.sections.line_following.lost_line.timeout_s),
                  reads=("tracker", "pending", "line_lost_crossing", "line_seen"), condition=True,
                  summary="no frame has shown the line for lost_line.timeout_s"))
register(NodeType("Lifted", Lifted, lambda n, p, c: Lifted(n, p), LiftDetection, "safety.lift",
                  writes=("lifted", "events"), condition=True, summary="the IMU says the robot is off the floor"))
register(NodeType("WhileLifted", WhileLifted, lambda n, p, c: WhileLifted(n), reads=("tracker", "pending", "updates"),
                  writes=("lifted", "pending", "tasks", "filter", "updates_at_lift", "line_seen", "line_lost_crossing",
                          "turn_round", "direction", "tracker", "events"),
                  summary="wheels at zero; the belief, a pending delivery and the last line sighting go"))
def _follow_line(name: str, cfg: LineFollowing, context: BuildContext) -> FollowLine:
    """With error 'm' the line is read through the mission's camera (robot.camera) at its line band."""
    robot, perception = getattr(context.sections, "robot", None), getattr(context.sections, "perception", None)
    camera = CameraModel.from_device(robot.camera) if robot is not None else None
    band = perception.line.band if perception is not None else None
    return FollowLine(name, cfg, camera, band, perception.line if perception is not None else None)


register(NodeType("FollowLine", FollowLine, _follow_line, LineFollowing, "line_following",
                  reads=("new_frame", "line", "frame"), writes=("failure", "lost_bend", "events"),
                  summary="P/PD/PID on the line position"))
register(NodeType("CrossPatch", CrossPatch, lambda n, p, c: CrossPatch(n, p), Crossing, "crossing",
                  reads=("tracker", "line", "line_seen"), writes=("failure", "line_seen", "line_lost_crossing", "events"),
                  summary="straight across a patch until the tape is back"))
register(NodeType("SearchLine", SearchLine, lambda n, p, c: SearchLine(n, p, c.sections.perception.line), LineSearch,
                  "line_following.lost_line.search",
                  reads=("line_lost_crossing", "line_seen", "line", "frame", "new_frame", "lost_bend", "updates_at_turn"),
                  writes=("line_lost_crossing", "searching", "search_moved", "searched", "failure", "events"),
                  summary="back up, sweep, drive on"))
register(NodeType("DoubleCheck", DoubleCheckNode, lambda n, p, c: DoubleCheckNode(n, p), DoubleCheck, "double_check",
                  reads=("new_frame", "colour"), writes=("last_checked_colour", "tracker", "events"),
                  summary="creep, then a majority of fresh readings"))
register(NodeType("BayesUpdate", BayesUpdate, lambda n, p, c: BayesUpdate(n, p, spacing_model(p, c)), Localization,
                  "localization",
                  reads=("last_checked_colour", "search_moved", "searched", "updates_at_lift", "updates_at_turn",
                         "turn_readings", "deliveries", "targets", "reading_distance", "not_an_office", "doubt", "turn_round"),
                  writes=("tracker", "filter", "search_moved", "searched", "updates", "pending", "tasks", "events", "odometer",
                          "reading_distance", "not_an_office", "doubt", "direction", "turn_round"),
                  summary="Bayes predict + update; queue a delivery if sure at a target"))
register(NodeType("WrongWayRound", WrongWayRound, lambda n, p, c: WrongWayRound(n), reads=("turn_round",),
                  condition=True, summary="the colours came in reverse order (localization.direction)"))
register(NodeType("TurnRound", TurnRound, lambda n, p, c: TurnRound(n, p.angular_speed), Direction,
                  "localization.direction", reads=("turn_round", "updates"),
                  writes=("turn_round", "filter", "updates_at_turn", "turn_readings", "reading_distance", "doubt",
                          "direction", "events"),
                  summary="turn 180 degrees in place, then take the mirrored belief"))
register(NodeType("FinishDelivery", FinishDelivery, lambda n, p, c: FinishDelivery(n), reads=("pending",),
                  writes=("pending", "deliveries", "tasks", "events"), summary="mark the pending delivery done"))
register(NodeType("Halt", Halt, lambda n, p, c: Halt(n, _STATUS[p.status]), HaltParams,
                  summary="wheels at zero"))
register(NodeType("DriveFor", DriveFor, lambda n, p, c: DriveFor(n, p.speed, p.s), DriveParams,
                  summary="drive straight for a time"))
register(NodeType("TimedTurn", TimedTurn, lambda n, p, c: TimedTurn(n, math.radians(p.deg), p.rate), TurnParams,
                  summary="turn in place for angle / rate seconds"))
register(NodeType("OdometryTurn", OdometryTurn, lambda n, p, c: OdometryTurn(
    n, math.radians(p.deg), p.rate, getattr(getattr(c.sections, "delivery", None), "turn_decel", None)),
                  TurnParams, reads=("pending",), writes=("pending", "events"),
                  summary="turn in place to an angle from the delivery's start heading"))

register(NodeType("TaskPending", TaskPending, lambda n, p, c: TaskPending(n, p.task), TaskParams, reads=("pending",),
                  condition=True, summary="this task is the one decided"))
register(NodeType("StartTask", StartTask, lambda n, p, c: StartTask(n, p.task), TaskParams, reads=("tasks",),
                  writes=("tasks", "events"), summary="the task runs (again, after a retriable failure)"))
register(NodeType("FailTask", FailTask, lambda n, p, c: FailTask(n, p.task), TaskParams, reads=("tasks",),
                  writes=("tasks", "pending", "task_failure", "failure", "events"),
                  summary="the task's actions failed: retry, skip (optional) or fail the mission"))
register(NodeType("TurnBy", TurnBy, lambda n, p, c: TurnBy(n, math.radians(p.deg), p.rate), TurnParams,
                  summary="turn in place by an angle (odometry)"))
register(NodeType("DriveDistance", DriveDistance, lambda n, p, c: DriveDistance(n, p.m, p.speed), DistanceParams,
                  summary="drive straight a distance (odometry)"))
register(NodeType("Signal", Signal, lambda n, p, c: Signal(n), writes=("events",),
                  summary="the buzzer where the backend has one, else an event"))


@dataclass
class NodeUse:
    """Reads and writes per run-state field over a set of node types (for docs and checks)."""

    readers: dict[str, list[str]] = field(default_factory=dict)
    writers: dict[str, list[str]] = field(default_factory=dict)


def state_use() -> NodeUse:
    use = NodeUse()
    for nt in _REGISTRY.values():
        for f in nt.reads:
            use.readers.setdefault(f, []).append(nt.name)
        for f in nt.writes:
            use.writers.setdefault(f, []).append(nt.name)
    return use
