"""The per-run state shared by a mission's behaviours.

One explicit object, handed to every behaviour in ``setup(state=...)``, instead of
py_trees' process-global blackboard: two runs (or two tests) never share state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hal.base import Frame, Odometry
from localization.bayes import LoopBayesFilter
from localization.direction import DirectionCheck
from localization.odometry import Odometer
from perception.colour import NOTHING
from perception.fit import CalibrationFit
from perception.line import LineObservation


@dataclass(frozen=True)
class Doubt:
    """A reading taken as an office that may have been a stain, and what was before it, so the next
    reading can take it back (behaviours/localize.py, localization.odometry.second_look_above)."""

    colour: str
    time: float
    not_an_office: float  # its probability of not being an office, when it was read
    belief: np.ndarray  # the belief before it
    origin: float | None  # the odometer at the reading before it
    detector: Any  # the mismatch detector before it (a copy), or None
    true_office: int | None = None  # the simulator's truth under the camera when it was read


@dataclass
class PatchTracker:
    """Debounces colour readings into patch episodes (enter after N colour frames, leave after M 'nothing')."""

    enter_frames: int = 1
    clear_frames: int = 1
    on_patch: bool = False
    episode: int = 0
    handled: int = 0
    _colour_run: int = 0
    _nothing_run: int = 0
    _last_colour: str = NOTHING
    _stain: str | None = None  # the colour this episode was read as and judged not an office

    def observe(self, colour: str) -> None:
        if colour == NOTHING:
            self._colour_run = 0
            self._nothing_run += 1
            if self.on_patch and self._nothing_run >= self.clear_frames:
                self.on_patch = False
                self._stain = None
        else:
            self._nothing_run = 0
            self._colour_run = self._colour_run + 1 if colour == self._last_colour else 1
            if self._colour_run >= self.enter_frames and (
                    not self.on_patch or (self._stain is not None and colour != self._stain)):
                self.on_patch = True  # a patch, or one the stain just read runs into (no floor between)
                self.episode += 1
                self._stain = None
        self._last_colour = colour

    def judged_stain(self, colour: str) -> None:
        """This episode was read as ``colour`` and judged not an office: a stain. A stain can touch the
        next patch with no floor between them; another colour read within the episode for
        ``enter_frames`` frames is then that patch, an episode of its own (without this the patch is
        crossed unread)."""
        if self.on_patch:
            self._stain = colour

    @property
    def unhandled(self) -> bool:
        return self.on_patch and self.episode != self.handled

    def mark_handled(self) -> None:
        self.handled = self.episode


@dataclass
class PatchUpdate:
    """One Bayes update at a patch: what was read, what the filter believed, and the truth if known."""

    index: int
    time: float
    reading: str
    office: int
    probability: float
    belief: np.ndarray
    true_office: int | None


@dataclass(frozen=True)
class TapeArc:
    """Where the tape ran on into a gap, in the odometry frame: from (x, y), heading ``direction``,
    bending at ``curvature`` (1/m, left positive). behaviours/motion.py reads it off the trail and
    steers along it (``steer_onto``)."""

    x: float
    y: float
    direction: float
    curvature: float


@dataclass(frozen=True)
class LineSighting:
    """The last frame that showed the line: when, where the robot was (odometry), where in the image."""

    time: float
    odometry: Odometry | None
    position_px: float
    image_width: int


@dataclass
class DeliveryRecord:
    """A task decided at a patch (a delivery, for ``targets:``): where, how sure, and when."""

    office: int
    confidence: float
    time: float
    true_office: int | None
    heading0: float | None = None
    finished_time: float | None = None
    task: int | None = None  # index into MissionState.tasks
    kind: str = "deliver"


#: A task's states, after VDA 5050's action states.
WAITING, RUNNING, RETRIABLE, FINISHED, FAILED = "waiting", "running", "retriable", "finished", "failed"


@dataclass
class TaskRun:
    """One task of the run and how it went (``state``: waiting, running, retriable, finished, failed)."""

    office: int
    kind: str  # deliver | pickup | signal | wait | actions | return
    text: str = ""
    optional: bool = False
    retries: int = 0
    on_failure_office: int | None = None
    state: str = WAITING
    attempts: int = 0
    believed_office: int | None = None
    true_office: int | None = None
    time: float | None = None

    @property
    def done(self) -> bool:
        return self.state in (FINISHED, FAILED)


@dataclass(frozen=True)
class TurnRequest:
    """The readings say the robot drives the loop the wrong way round (localization.direction): turn round,
    then take ``belief`` (where the mirrored motion model puts the robot) as the filter's."""

    time: float
    belief: np.ndarray
    log_factor: float
    readings: int = 0  # the readings the verdict (and ``belief``) rest on: the direction test's window


@dataclass
class MissionState:
    """Everything a run knows; written by behaviours, read by the runner and reports.

    Who writes which field is declared with each node type (``writes`` in
    behaviours/registry.py) and checked against the code by tests/test_registry.py; the
    runner writes only ``active``. ``pending`` and ``deliveries`` change only through the
    delivery methods below.
    """

    filter: LoopBayesFilter
    targets: tuple[int, ...]
    n_offices: int
    tracker: PatchTracker = field(default_factory=PatchTracker)
    # perception, refreshed by Perceive on every new frame
    frame: Frame | None = None
    frame_age: float = float("inf")
    new_frame: bool = False
    line: LineObservation | None = None
    reading_rgb: np.ndarray | None = None
    colour: str = NOTHING
    colour_distance: float | None = None
    colour_fit: CalibrationFit | None = None  # calibrated colours: do readings still fit the calibration?
    line_seen: LineSighting | None = None  # refreshed by Perceive whenever a frame shows the line
    lifted: bool = False  # the IMU says the robot is off the floor (safety.lift)
    updates_at_lift: int | None = None  # len(updates) when it was last lifted (None: never lifted)
    search_moved: bool = False  # a line search drove along the loop since the last Bayes update
    searched: bool = False  # a line search ran since the last Bayes update: the distance driven is less sure
    odometer: Odometer = field(default_factory=Odometer)  # distance driven (odometry), fed every tick
    reading_distance: float | None = None  # odometer at the last patch reading used (localization.odometry)
    not_an_office: int = 0  # readings in a row judged not an office (a stain) by the distance driven
    doubt: Doubt | None = None  # the last reading, taken as an office but maybe a stain: the next one decides
    line_lost_crossing: bool = False  # a crossing ended off the patch without the line: search now
    lost_bend: TapeArc | None = None  # the arc the tape bent along where the line follower last lost it (None: straight)
    searching: bool = False  # a line search is moving the robot: patches seen meanwhile are not new
    direction: DirectionCheck | None = None  # localization.direction: which way round the readings say it drives
    turn_round: TurnRequest | None = None  # the readings came in reverse order: turn round (TurnRound)
    updates_at_turn: int | None = None  # len(updates) when it last turned round (None: never)
    turn_readings: int = 0  # the readings the belief taken at that turn rests on (0: none, it timed out)
    # localization and delivery
    updates: list[PatchUpdate] = field(default_factory=list)
    pending: DeliveryRecord | None = None
    deliveries: list[DeliveryRecord] = field(default_factory=list)
    last_checked_colour: str | None = None
    # outcome: set once; the runner ends the run when either is set
    finished: str | None = None
    failure: str | None = None
    events: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    active: str = ""
    tasks: list[TaskRun] = field(default_factory=list)  # what to do where; targets: deliver tasks
    tasks_ordered: bool = False  # tasks are done in order (else whichever office comes first)
    task_failure: str | None = None  # a critical task failed and the robot is returning (on_failure)

    # -- the delivery's life: queued by BayesUpdate, finished by FinishDelivery, dropped by WhileLifted

    def queue_delivery(self, record: DeliveryRecord) -> None:
        """A delivery (a task) decided: the tree's Deliver (Tasks) branch runs it, one at a time."""
        if self.pending is not None:
            raise RuntimeError(f"a delivery to office {self.pending.office} is still pending")
        self.pending = record
        if record.task is not None:
            task = self.tasks[record.task]
            task.state, task.attempts = RUNNING, task.attempts + 1
            task.believed_office, task.true_office, task.time = record.office, record.true_office, record.time

    def fail_task(self) -> TaskRun | None:
        """The pending task's actions failed: retriable while retries are left, else failed. It is no longer pending."""
        record, self.pending = self.pending, None
        if record is None or record.task is None:
            return None
        task = self.tasks[record.task]
        task.state = RETRIABLE if task.attempts <= task.retries else FAILED
        return task

    def finish_delivery(self, time: float) -> DeliveryRecord | None:
        """The pending delivery done at ``time`` (None if there was none)."""
        done, self.pending = self.pending, None
        if done is not None:
            done.finished_time = time
            if done.kind == "deliver":
                self.deliveries.append(done)
            if done.task is not None:
                self.tasks[done.task].state = FINISHED
        return done

    def drop_delivery(self) -> DeliveryRecord | None:
        """The pending delivery abandoned (the robot was picked up); it stays undelivered."""
        dropped, self.pending = self.pending, None
        if dropped is not None and dropped.task is not None and self.tasks[dropped.task].state == RUNNING:
            self.tasks[dropped.task].state = WAITING  # not done: it is done when the office comes round again
        return dropped

    @property
    def delivered_offices(self) -> list[int]:
        return [d.office for d in self.deliveries]

    def task_here(self, office: int) -> int | None:
        """The task to do at ``office`` now, if any: the next one in order, or (unordered) any waiting one there."""
        for i, task in enumerate(self.tasks):
            if task.done:
                continue
            if self.task_failure is not None and task.kind != "return":
                continue  # a critical task failed: the rest is abandoned, only the way back is left
            if task.kind == "return" and self.task_failure is None and any(not e.done for e in self.tasks[:i]):
                return None  # the way back comes after everything else
            if task.office == office and task.state in (WAITING, RETRIABLE):
                return i
            if self.tasks_ordered:
                return None  # the next task is elsewhere: pass this office without acting
        return None

    @property
    def tasks_left(self) -> list[int]:
        """Indices of the tasks not finished or failed yet."""
        return [i for i, task in enumerate(self.tasks)
                if not task.done and (self.task_failure is None or task.kind == "return")]

    @property
    def remaining_targets(self) -> list[int]:
        done = set(self.delivered_offices)
        return [t for t in self.targets if t not in done]

    def event(self, time: float, kind: str, **data: Any) -> None:
        self.events.append((time, kind, data))
