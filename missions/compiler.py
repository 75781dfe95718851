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

from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees

from behaviours.registry import BuildContext, build
from behaviours.state import MissionState, PatchTracker
from localization.bayes import LoopBayesFilter, start_prior, transition_from_rows
from missions.loaded import LoadedMission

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


def build_context(mission: LoadedMission) -> BuildContext:
    """What the registry configures nodes from: this mission's sections and colour classifier."""
    return BuildContext(mission.spec, mission.colour_spec, mission.n_offices)


def node(mission: LoadedMission, type_name: str, name: str, **params: Any) -> py_trees.behaviour.Behaviour:
    """One node of a registered type, configured from the mission (``params`` override)."""
    return build(type_name, name, build_context(mission), params or None)


def delivery_branch(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    d = mission.spec.delivery
    steps: list[py_trees.behaviour.Behaviour] = []
    if d.approach_s > 0:
        steps.append(node(mission, "DriveFor", "Approach office", speed=d.approach_speed, s=d.approach_s))
    turn = "OdometryTurn" if d.turn_control == "odometry" else "TimedTurn"
    steps.append(node(mission, turn, "Turn to office", deg=d.turn_deg, rate=d.angular_speed))
    steps.append(node(mission, "DriveFor", "Hand over mail", speed=0.0, s=d.pause_s))
    back = 0.0 if d.turn_control == "odometry" else -d.turn_deg  # odometry: back to the start heading
    steps.append(node(mission, turn, "Turn back", deg=back, rate=d.angular_speed))
    if d.depart_s > 0:
        steps.append(node(mission, "DriveFor", "Depart", speed=d.depart_speed, s=d.depart_s))
    steps.append(node(mission, "FinishDelivery", "Mark delivered"))
    return _seq("Deliver", [node(mission, "DeliveryPending", "Delivery pending?"), *steps], memory=True)


def search_branch(mission: LoadedMission) -> list[py_trees.behaviour.Behaviour]:
    """With ``line_following.lost_line.search``: after timeout_s without the line, search for it."""
    if mission.spec.line_following.lost_line.search is None:
        return []
    return [_seq("Search line", [node(mission, "LineLost", "Line lost?"), node(mission, "SearchLine", "Search")],
                 memory=True)]


def lift_branch(mission: LoadedMission) -> list[py_trees.behaviour.Behaviour]:
    """With ``safety.lift``: while the robot is off the floor, wheels at zero; its belief is void."""
    if mission.spec.safety.lift is None:
        return []
    return [_seq("Lift guard", [node(mission, "Lifted", "Lifted?"), node(mission, "WhileLifted", "Wait to be put down")],
                 memory=False)]


def stale_camera_guard(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    return _seq("Stale camera guard", [node(mission, "CameraStale", "Camera stale?"),
                                       node(mission, "Halt", "Wait for camera")], memory=False)


def cross_branch(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    return _seq("Cross patch", [node(mission, "OnPatch", "On patch?"), node(mission, "CrossPatch", "Drive across")],
                memory=True)


def compile_mission(mission: LoadedMission) -> CompiledMission:
    spec = mission.spec
    finish = _seq("Finish", [node(mission, "MissionDone", "Mission done?"), node(mission, "Halt", "Stop", status="success")],
                  memory=False)
    read_patch = _seq("Read patch", [
        node(mission, "NewPatch", "New patch?"),
        node(mission, "DoubleCheck", "Double-check colour"),
        node(mission, "BayesUpdate", "Bayes update"),
    ], memory=True)
    behave = py_trees.composites.Selector(
        name="Behave", memory=False,
        children=[*lift_branch(mission), stale_camera_guard(mission), finish, delivery_branch(mission), read_patch,
                  cross_branch(mission), *search_branch(mission), node(mission, "FollowLine", "Follow line")]
    )
    root = _seq(spec.name or "Mission", [node(mission, "Perceive", "Perceive"), behave], memory=False)
    return CompiledMission(mission, root)


def belief_summary(belief: np.ndarray) -> str:
    i = int(np.argmax(belief))
    return f"office {i} ({belief[i]:.2f})"
