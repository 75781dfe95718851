"""Compile a loaded mission into a py_trees behaviour tree.

The tree is reactive: every tick starts at the root and the first branch whose condition
holds runs, so the guard and the stop condition always take priority::

    Mission [-]
      Perceive
      Behave [o]
        Lift guard [-]: Lifted? -> WhileLifted (RUNNING; with safety.lift)
        Stale camera guard [-]: CameraStale? -> Halt (RUNNING)
        Finish [-]: MissionDone? -> Halt
        Deliver {-}: DeliveryPending? -> approach, turn left, pause, turn back, depart, finish
        Read patch {-}: NewPatch? -> DoubleCheck -> BayesUpdate
        Cross patch {-}: OnPatch? -> CrossPatch
        Search line {-}: LineLost? -> SearchLine (with line_following.lost_line.search)
        FollowLine
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import py_trees

from behaviours.conditions import CameraStale, DeliveryPending, MissionDone, NewPatch, OnPatch
from behaviours.localize import BayesUpdate, DoubleCheck, FinishDelivery
from behaviours.motion import CrossPatch, DriveFor, FollowLine, Halt, OdometryTurn, TimedTurn
from behaviours.lifted import Lifted, WhileLifted
from behaviours.perceive import Perceive
from behaviours.search import LineLost, SearchLine
from behaviours.state import MissionState, PatchTracker
from localization.bayes import LoopBayesFilter, start_prior, transition_from_rows
from missions.loader import LoadedMission

Status = py_trees.common.Status


@dataclass
class CompiledMission:
    mission: LoadedMission
    root: py_trees.behaviour.Behaviour

    def new_state(self) -> MissionState:
        """Fresh per-run state: a new filter at the prior and an empty patch tracker."""
        return new_state(self.mission)


def new_state(mission: LoadedMission) -> MissionState:
    loc = mission.spec.localization
    model = loc.state_model
    transition = transition_from_rows(
        model.offsets, {"forward": model.forward, "stay": model.stay, "backward": model.backward}
    )
    prior = None
    if loc.prior == "start":
        prior = start_prior(mission.n_offices, mission.start_before, loc.start_confidence)
    filt = LoopBayesFilter(mission.colours, transition, loc.measurement_model, prior=prior, uniform_mix=loc.uniform_mix)
    pd = mission.spec.patch_detection
    return MissionState(
        filter=filt,
        targets=mission.targets,
        n_offices=mission.n_offices,
        tracker=PatchTracker(enter_frames=pd.enter_frames, clear_frames=pd.clear_frames),
    )


def _seq(name: str, children: list[py_trees.behaviour.Behaviour], memory: bool) -> py_trees.composites.Sequence:
    return py_trees.composites.Sequence(name=name, memory=memory, children=children)


def delivery_branch(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    d = mission.spec.delivery
    angle = math.radians(d.turn_deg)
    steps: list[py_trees.behaviour.Behaviour] = []
    if d.approach_s > 0:
        steps.append(DriveFor("Approach office", d.approach_speed, d.approach_s))
    if d.turn_control == "odometry":
        steps.append(OdometryTurn("Turn to office", angle, d.angular_speed))
    else:
        steps.append(TimedTurn("Turn to office", angle, d.angular_speed))
    steps.append(DriveFor("Hand over mail", 0.0, d.pause_s))
    if d.turn_control == "odometry":
        steps.append(OdometryTurn("Turn back", 0.0, d.angular_speed))
    else:
        steps.append(TimedTurn("Turn back", -angle, d.angular_speed))
    if d.depart_s > 0:
        steps.append(DriveFor("Depart", d.depart_speed, d.depart_s))
    steps.append(FinishDelivery("Mark delivered"))
    return _seq("Deliver", [DeliveryPending("Delivery pending?"), *steps], memory=True)


def search_branch(mission: LoadedMission) -> list[py_trees.behaviour.Behaviour]:
    """With ``line_following.lost_line.search``: after timeout_s without the line, search for it."""
    lost = mission.spec.line_following.lost_line
    if lost.search is None:
        return []
    return [_seq("Search line", [LineLost("Line lost?", lost.timeout_s), SearchLine("Search", lost.search)],
                 memory=True)]


def lift_branch(mission: LoadedMission) -> list[py_trees.behaviour.Behaviour]:
    """With ``safety.lift``: while the robot is off the floor, wheels at zero; its belief is void."""
    lift = mission.spec.safety.lift
    if lift is None:
        return []
    return [_seq("Lift guard", [Lifted("Lifted?", lift), WhileLifted("Wait to be put down")], memory=False)]


def compile_mission(mission: LoadedMission) -> CompiledMission:
    spec = mission.spec
    perceive = Perceive("Perceive", spec.perception.line, spec.perception.colour, spec.colours, safety=spec.safety)
    guard = _seq("Stale camera guard", [
        CameraStale("Camera stale?", spec.safety.stale_frame_s),
        Halt("Wait for camera"),
    ], memory=False)
    finish = _seq("Finish", [MissionDone("Mission done?", spec.stop_when), Halt("Stop", Status.SUCCESS)], memory=False)
    read_patch = _seq("Read patch", [
        NewPatch("New patch?"),
        DoubleCheck("Double-check colour", spec.double_check),
        BayesUpdate("Bayes update", spec.localization),
    ], memory=True)
    cross = _seq("Cross patch", [OnPatch("On patch?"), CrossPatch("Drive across", spec.crossing)], memory=True)
    follow = FollowLine("Follow line", spec.line_following)
    behave = py_trees.composites.Selector(
        name="Behave", memory=False,
        children=[*lift_branch(mission), guard, finish, delivery_branch(mission), read_patch, cross,
                  *search_branch(mission), follow]
    )
    root = _seq(spec.name or "Mission", [perceive, behave], memory=False)
    return CompiledMission(mission, root)


def belief_summary(belief: np.ndarray) -> str:
    i = int(np.argmax(belief))
    return f"office {i} ({belief[i]:.2f})"
