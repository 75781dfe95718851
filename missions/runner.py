"""Tick a compiled mission over a backend until it finishes, fails or is interrupted.

Whatever way the loop ends (finished, failed, exception, Ctrl-C, SIGTERM) the last thing
sent to the wheels is a zero command.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import py_trees

from behaviours.state import MissionState
from hal.base import Backend
from localization.bayes import readings_to_localize
from missions.compiler import CompiledMission


class Interrupted(BaseException):
    """Raised from a signal handler (SIGTERM) to end a run cleanly.

    A BaseException, like KeyboardInterrupt, so no ``except Exception`` on the way
    (a best-effort log write, a device retry) can swallow it and keep the robot driving.
    """


@dataclass
class RunResult:
    outcome: str  # completed | failed | interrupted
    reason: str
    state: MissionState
    sim_time_s: float
    wall_time_s: float
    ticks: int
    simulated: bool
    mission_name: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    labels: tuple[str, ...] = ()  # each office's label (its index when the map gives none)
    distance_m: float | None = None  # odometry: the path length the wheels measured (None: no odometry)
    true_distance_m: float | None = None  # simulator: the path the axle centre truly drove
    physical_limit_s: float | None = None  # simulator: the fastest the robot could have done this run

    @property
    def exit_code(self) -> int:
        return {"completed": 0, "failed": 1, "interrupted": 130}[self.outcome]

    def label(self, office: int | None) -> str | None:
        if office is None:
            return None
        return self.labels[office] if 0 <= office < len(self.labels) else str(office)

    def summary(self) -> dict[str, Any]:
        s = self.state
        deliveries = []
        for d in s.deliveries:
            item: dict[str, Any] = {"office": d.office, "label": self.label(d.office),
                                    "confidence": round(d.confidence, 4), "time_s": round(d.time, 3)}
            if self.simulated:
                item["true_office"] = d.true_office
            deliveries.append(item)
        out: dict[str, Any] = {
            "mission": self.mission_name,
            "outcome": self.outcome,
            "reason": self.reason,
            "targets": list(s.targets),
            "delivered": s.delivered_offices,
            "delivered_labels": [self.label(o) for o in s.delivered_offices],
            "deliveries": deliveries,
            "offices_visited": len(s.updates),
            "readings": [u.reading for u in s.updates],
            "sim_time_s": round(self.sim_time_s, 3),
            "wall_time_s": round(self.wall_time_s, 3),
            "ticks": self.ticks,
            "distance_m": None if self.distance_m is None else round(self.distance_m, 3),
            "line_lost": sum(1 for _, kind, _ in s.events if kind == "line_lost"),
        }
        if self.true_distance_m is not None:
            out["true_distance_m"] = round(self.true_distance_m, 3)
        if self.physical_limit_s is not None:
            out["physical_limit_s"] = round(self.physical_limit_s, 3)
            out["lap_ratio"] = round(self.sim_time_s / self.physical_limit_s, 4) if self.physical_limit_s > 0 else None
        if self.simulated:
            out["false_deliveries"] = false_deliveries(s)
            out["missed_targets"] = missed_targets(s)
            out["offices_to_localize"] = offices_to_localize(s)
            out["true_offices"] = [u.true_office for u in s.updates]
        if s.tasks_ordered or any(task.kind == "return" for task in s.tasks):
            out["tasks"] = [{**task_summary(task, self.simulated), "at_label": self.label(task.office)}
                            for task in s.tasks if task.kind != "return"]
        if s.colour_fit is not None:
            out["calibration_fit"] = s.colour_fit.summary()  # when readings stopped fitting the calibration
        out.update(self.extra)
        return out


def task_summary(task: Any, simulated: bool) -> dict[str, Any]:
    """One task as the JSON summary gives it: where, what, whether done, and where it really was."""
    item: dict[str, Any] = {"at": task.office, "do": task.text, "done": task.state == "finished", "state": task.state,
                            "attempts": task.attempts, "office": task.believed_office,
                            "time_s": None if task.time is None else round(task.time, 3)}
    if simulated:
        item["true_office"] = task.true_office
    return item


def false_deliveries(state: MissionState) -> list[dict[str, Any]]:
    """Deliveries made where the robot was not at the office it believed, or not at a target."""
    return [
        {"office": d.office, "true_office": d.true_office}
        for d in state.deliveries
        if d.true_office != d.office or d.true_office not in state.targets
    ]


def missed_targets(state: MissionState) -> list[int]:
    reached = {d.true_office for d in state.deliveries if d.true_office == d.office}
    return [t for t in state.targets if t not in reached]


def physical_limit_s(true_distance_m: float, deliveries: int, turn_deg: float, pause_s: float,
                     max_linear: float, max_angular: float) -> float:
    """The fastest this run could have been: the path actually driven at the top speed, plus per delivery
    a turn to the office and back at the top turn rate and the mission's own pause (the summary's
    ``physical_limit_s``; ``lap_ratio`` = ``sim_time_s`` / it). Accelerations are not counted: the
    limit is a bound no robot reaches."""
    turns = 2.0 * math.radians(turn_deg) / max_angular
    return true_distance_m / max_linear + deliveries * (turns + pause_s)


class Odometer:
    """The path length odometry measured: the sum of the distances between successive odometry poses
    (read once per tick; a turn in place adds nothing, as the axle centre stays put)."""

    def __init__(self) -> None:
        self.distance_m: float | None = None
        self._last: tuple[float, float] | None = None

    def read(self, hal: Backend) -> None:
        odo = hal.odometry()
        if odo is None:
            return
        here = (float(odo.x), float(odo.y))
        if self._last is None:
            self.distance_m = 0.0
        else:
            self.distance_m = (self.distance_m or 0.0) + math.dist(here, self._last)
        self._last = here


def offices_to_localize(state: MissionState) -> int | None:
    """Patch count at which the belief first puts at least LOCALIZED (0.9) on the true office."""
    return readings_to_localize(None if u.true_office is None else float(u.belief[u.true_office])
                                for u in state.updates)


def run_mission(
    compiled: CompiledMission,
    hal: Backend,
    *,
    max_time_s: float | None = None,
    state: MissionState | None = None,
    on_tick: Callable[[MissionState, float], None] | None = None,
    max_time_reason: str | None = None,
) -> RunResult:
    """Run to the end. ``max_time_s`` bounds the run on the HAL clock (``max_time_reason``: what the summary
    says when it ends the run; default: the --max-time option)."""
    mission = compiled.mission
    state = state or compiled.new_state()
    period = 1.0 / mission.spec.runner.tick_hz
    root = compiled.root
    ticks = 0
    wall0 = time.monotonic()
    outcome, reason = "failed", "not started"
    t0 = 0.0
    odometer = Odometer()
    try:
        hal.start()
        t0 = hal.now()
        _setup(root, hal, state)
        while True:
            odometer.read(hal)
            root.tick_once()
            ticks += 1
            state.active = _active_leaf(root)
            if on_tick is not None:
                on_tick(state, hal.now() - t0)
            if state.failure is not None:
                outcome, reason = "failed", state.failure
                break
            if state.finished is not None:
                missing = state.remaining_targets if mission.spec.stop_when.all_delivered else []
                undone = [i + 1 for i, task in enumerate(state.tasks) if task.state != "finished" and not task.optional]
                if state.task_failure is not None:
                    outcome, reason = "failed", f"{state.task_failure}; {state.finished}"
                elif missing:
                    outcome, reason = "failed", f"{state.finished} with targets {missing} not delivered"
                elif state.tasks_ordered and undone:
                    outcome, reason = "failed", f"{state.finished} with tasks {undone} not done"
                else:
                    outcome, reason = "completed", state.finished
                break
            if max_time_s is not None and hal.now() - t0 >= max_time_s:
                outcome, reason = "failed", max_time_reason or f"--max-time of {max_time_s:g} s reached"
                break
            hal.advance(period)
    except (KeyboardInterrupt, Interrupted):
        outcome, reason = "interrupted", "interrupted by the user"
    finally:
        _stop_everything(root, hal)
    try:
        odometer.read(hal)
    except Exception:  # a closed real link may not answer any more: the distance up to the last tick stands
        pass
    sim_time = hal.now() - t0
    last = list(hal.last_command) if hal.last_command is not None else None
    truth = hal.ground_truth()
    believed = int(state.filter.estimate().office)
    finish: dict[str, Any] = {"stopped_at_office": believed, "stopped_at_label": mission.labels[believed]}
    true_distance = limit = None
    if truth is not None:
        finish["stopped_at_true_office"] = truth.office_under_camera
        true_distance = truth.distance_travelled_m
        d = mission.spec.delivery
        limit = physical_limit_s(true_distance, len(state.deliveries), d.turn_deg, d.pause_s,
                                 hal.max_linear, hal.max_angular)
    return RunResult(outcome, reason, state, sim_time, time.monotonic() - wall0, ticks,
                     truth is not None, mission.spec.name, extra={"last_command": last, "finish": finish},
                     labels=mission.labels, distance_m=odometer.distance_m, true_distance_m=true_distance,
                     physical_limit_s=limit)


def _setup(root: Any, hal: Backend, state: MissionState) -> None:
    """py_trees' setup_with_descendants, with the HAL and the run state for every node."""
    for node in root.iterate():
        node.setup(hal=hal, state=state)


def _active_leaf(root: Any) -> str:
    tip = root.tip()
    return tip.name if tip is not None else ""


def _stop_everything(root: Any, hal: Backend) -> None:
    """Stop the tree (each motion leaf stops the wheels), then command zero and close."""
    try:
        root.stop(py_trees.common.Status.INVALID)
    finally:
        try:
            hal.stop()
        finally:
            hal.close()
