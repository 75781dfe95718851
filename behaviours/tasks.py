"""Tasks at offices: which one is pending, how it starts, fails or is retried; the action steps.

A task is queued by ``BayesUpdate`` when the robot is sure it is at the task's office (and,
for ordered tasks, when it is the next one). The mission's tree then runs that task's branch::

    Task 2 {-}: TaskPending(2)? -> StartTask(2) -> [actions | FailTask(2)] -> FinishDelivery

``FailTask`` makes a failed attempt retriable while retries are left (the branch runs again at
once), else failed: an optional task is skipped, a critical one ends the mission (or, with
``on_failure``, sends the robot to another office first). The states follow VDA 5050's
action states: waiting, running, retriable, finished, failed.
"""

from __future__ import annotations

import math

import py_trees

from behaviours.base import Condition, MissionBehaviour
from behaviours.state import FAILED, RETRIABLE, RUNNING, TaskRun
from behaviours.turning import TurnedAngle, turn_rate

Status = py_trees.common.Status


#: ``TaskPending(RETURN)`` holds for any way back (finish: return_to, or on_failure's).
RETURN = -1


class TaskPending(Condition):
    """Holds while task ``task`` is the pending one (``RETURN``: while a way back is)."""

    def __init__(self, name: str, task: int) -> None:
        super().__init__(name)
        self.task = task

    def check(self) -> bool:
        pending = self.state.pending
        if pending is None:
            return False
        return pending.kind == "return" if self.task == RETURN else pending.task == self.task


class StartTask(MissionBehaviour):
    """Mark the pending task running (again, after a retriable failure); SUCCESS."""

    def __init__(self, name: str, task: int) -> None:
        super().__init__(name)
        self.task = task

    def update(self) -> Status:
        pending = self.state.pending
        index = pending.task if self.task == RETURN and pending is not None and pending.task is not None else self.task
        run = self.state.tasks[index]
        if run.state == RETRIABLE:
            run.state, run.attempts = RUNNING, run.attempts + 1
        self.state.event(self.hal.now(), "task_state", task=index, state=run.state, attempt=run.attempts)
        return Status.SUCCESS


class FailTask(MissionBehaviour):
    """The task's actions failed: retry (retriable), skip (optional), or fail the mission; FAILURE."""

    moves = True

    def __init__(self, name: str, task: int) -> None:
        super().__init__(name)
        self.task = task

    def update(self) -> Status:
        state, now = self.state, self.hal.now()
        self.hal.stop()
        run: TaskRun = state.tasks[self.task]
        if run.attempts <= run.retries:
            run.state = RETRIABLE  # still pending: the branch runs again from the start
            state.event(now, "task_state", task=self.task, state=RETRIABLE, attempt=run.attempts)
            return Status.FAILURE
        state.fail_task()
        state.event(now, "task_state", task=self.task, state=FAILED, attempt=run.attempts)
        if not run.optional:
            what = f"task {self.task + 1} ({run.text} at office {run.office}) failed after {run.attempts} attempt" \
                   + ("s" if run.attempts > 1 else "")
            if run.on_failure_office is not None:
                state.task_failure = what
                state.tasks.append(TaskRun(run.on_failure_office, "return", "return after a failure"))
                state.event(now, "task_failed_return", task=self.task, to_office=run.on_failure_office)
            else:
                state.failure = what
        return Status.FAILURE


class TurnBy(MissionBehaviour):
    """Turn in place by ``angle_rad`` from the heading at the start (odometry), at up to ``rate``."""

    moves = True
    tolerance = math.radians(1.0)

    def __init__(self, name: str, angle_rad: float, rate: float) -> None:
        super().__init__(name)
        self.angle_rad = angle_rad
        self.rate = abs(rate)
        self._angle = TurnedAngle()

    def initialise(self) -> None:
        odo = self.hal.odometry()
        if odo is None:
            raise RuntimeError(f"{self.name}: the backend has no odometry")
        self._angle.start(odo.theta)

    def update(self) -> Status:
        odo = self.hal.odometry()
        assert odo is not None
        error = self.angle_rad - self._angle.add(odo.theta)
        if abs(error) <= self.tolerance:
            self.hal.stop()
            return Status.SUCCESS
        self.hal.command(0.0, turn_rate(error, self.rate))
        return Status.RUNNING


class DriveDistance(MissionBehaviour):
    """Drive straight ``distance_m`` (negative: backwards) on odometry at ``speed``."""

    moves = True

    def __init__(self, name: str, distance_m: float, speed: float) -> None:
        super().__init__(name)
        self.distance_m = distance_m
        self.speed = abs(speed)
        self._start: tuple[float, float] = (0.0, 0.0)

    def initialise(self) -> None:
        odo = self.hal.odometry()
        if odo is None:
            raise RuntimeError(f"{self.name}: the backend has no odometry")
        self._start = (odo.x, odo.y)

    def update(self) -> Status:
        odo = self.hal.odometry()
        assert odo is not None
        gone = math.dist(self._start, (odo.x, odo.y))
        if gone >= abs(self.distance_m) - 0.005:
            self.hal.stop()
            return Status.SUCCESS
        slow = min(1.0, max(0.3, (abs(self.distance_m) - gone) / 0.1))
        self.hal.command(math.copysign(self.speed * slow, self.distance_m), 0.0)
        return Status.RUNNING


class Signal(MissionBehaviour):
    """Sound the buzzer where the backend has one; always an event in the run log. SUCCESS."""

    def update(self) -> Status:
        buzz = getattr(self.hal, "signal", None)
        sounded = bool(buzz()) if callable(buzz) else False
        self.state.event(self.hal.now(), "signal", buzzer=sounded)
        return Status.SUCCESS
