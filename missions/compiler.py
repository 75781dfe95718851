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
        TurnRound (with localization.direction): the colours came in reverse order -> turn 180 degrees
        Read patch {-}: NewPatch? -> DoubleCheck -> BayesUpdate
        Cross patch {-}: OnPatch? -> CrossPatch
        Search line {-}: LineLost? -> SearchLine (with line_following.lost_line.search)
        FollowLine
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import py_trees

from behaviours.decorators import HalTimeout
from behaviours.tasks import RETURN
from behaviours.registry import BuildContext, build
from behaviours.state import MissionState, PatchTracker, TaskRun
from hal.errors import ConfigError
from hal.sim.spacing import world_spacing
from localization.bayes import CONTROLS, LoopBayesFilter, start_prior, transition_from_rows
from localization.direction import DirectionCheck
from missions import trees
from missions.errors import MissionError
from missions.loaded import LoadedMission
from missions.schema import Laps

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
    direction = None
    if loc.direction is not None:
        direction = DirectionCheck(filt, CONTROLS[loc.control], window=loc.direction.window,
                                   bayes_factor=loc.direction.bayes_factor, put_down_along=loc.direction.put_down_along)
    pd = mission.spec.patch_detection
    tasks = [TaskRun(p.office, p.kind, p.text, p.optional, p.retries, p.on_failure_office) for p in mission.tasks]
    if mission.finish_office is not None:
        tasks.append(TaskRun(mission.finish_office, "return", "stop here"))
    return MissionState(
        tasks=tasks,
        tasks_ordered=mission.tasks_ordered,
        filter=filt,
        direction=direction,
        targets=mission.targets,
        n_offices=mission.n_offices,
        tracker=PatchTracker(enter_frames=pd.enter_frames, clear_frames=pd.clear_frames),
    )


def _seq(name: str, children: list[py_trees.behaviour.Behaviour], memory: bool) -> py_trees.composites.Sequence:
    return py_trees.composites.Sequence(name=name, memory=memory, children=children)


def on_the_robot(mission: LoadedMission) -> tuple[LoadedMission, str]:
    """The mission as a real robot runs it, and a warning ("" if none). ``localization.odometry.spacing_m:
    world`` is the simulated world's spacing, which says nothing of the lab the robot is in: on the robot
    the filter localizes on colours alone (as without the section) until measured distances are given."""
    odometry = mission.spec.localization.odometry
    if odometry is None or odometry.spacing_m != "world":
        return mission, ""
    localization = mission.spec.localization.model_copy(update={"odometry": None})
    spec = mission.spec.model_copy(update={"localization": localization})
    return replace(mission, spec=spec), (
        f"{mission.where('localization', 'odometry', 'spacing_m')}: localization.odometry.spacing_m is 'world', the simulator's patch spacing; on the robot the filter "
        f"localizes on colours alone (give the {mission.n_offices} measured distances between patches to use odometry)")


def build_context(mission: LoadedMission) -> BuildContext:
    """What the registry configures nodes from: this mission's sections and colour classifier."""
    odometry = mission.spec.localization.odometry
    spacing = None
    if odometry is not None and odometry.spacing_m == "world" and mission.spec.sim is not None:
        try:  # localization.odometry: the sim world's patches
            spacing = world_spacing(mission.colours, mission.start_before, mission.spec.sim, mission.base_dir)
        except ConfigError as exc:  # e.g. the drawing's patches do not fit the map
            raise MissionError(exc.detail, where=mission.where("localization", "odometry", "spacing_m"),
                               field=exc.field or "localization.odometry.spacing_m") from None
    return BuildContext(mission.spec, mission.colour_spec, mission.n_offices, spacing)


def node(mission: LoadedMission, type_name: str, name: str, **params: Any) -> py_trees.behaviour.Behaviour:
    """One node of a registered type, configured from the mission (``params`` override)."""
    return build(type_name, name, build_context(mission), params or None)


def delivery_manoeuvre(mission: LoadedMission, side: str = "left", label: str = "") -> list[py_trees.behaviour.Behaviour]:
    """The mission's delivery: approach, turn towards the office (mirrored on the right), pause, turn back."""
    d = mission.spec.delivery
    sign = -1.0 if side == "right" else 1.0
    at = f" ({label})" if label else ""
    steps: list[py_trees.behaviour.Behaviour] = []
    if d.approach_s > 0:
        steps.append(node(mission, "DriveFor", f"Approach office{at}", speed=d.approach_speed, s=d.approach_s))
    turn = "OdometryTurn" if d.turn_control == "odometry" else "TimedTurn"
    steps.append(node(mission, turn, f"Turn to office{at}", deg=sign * d.turn_deg, rate=d.angular_speed))
    steps.append(node(mission, "DriveFor", f"Hand over mail{at}", speed=0.0, s=d.pause_s))
    back = 0.0 if d.turn_control == "odometry" else -sign * d.turn_deg  # odometry: back to the start heading
    steps.append(node(mission, turn, f"Turn back{at}", deg=back, rate=d.angular_speed))
    if d.depart_s > 0:
        steps.append(node(mission, "DriveFor", f"Depart{at}", speed=d.depart_speed, s=d.depart_s))
    return steps


def delivery_branch(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    """``targets:``: one delivery manoeuvre for every target."""
    steps = [*delivery_manoeuvre(mission), node(mission, "FinishDelivery", "Mark delivered")]
    return _seq("Deliver", [node(mission, "DeliveryPending", "Delivery pending?"), *steps], memory=True)


def task_branches(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    """``tasks:``: one branch per task (and the way back, with finish: return_to), under a Tasks selector."""
    branches = [task_branch(mission, i, task) for i, task in enumerate(mission.tasks)]
    if mission.finish_office is not None or any(task.on_failure_office is not None for task in mission.tasks):
        branches.append(_seq("Stop on the way back", [   # finish: return_to, or a task's on_failure
            node(mission, "TaskPending", "Back where to stop?", task=RETURN),
            node(mission, "StartTask", "Stopping", task=RETURN),
            node(mission, "FinishDelivery", "Stopped")], memory=True))
    return py_trees.composites.Selector(name="Tasks", memory=False, children=branches)


def task_branch(mission: LoadedMission, i: int, task: Any) -> py_trees.behaviour.Behaviour:
    label = mission.labels[task.office]
    title = f"Task {i + 1}: {task.text} at {label}"
    if task.kind in ("deliver", "pickup"):
        actions = delivery_manoeuvre(mission, task.side, f"task {i + 1}")
    elif task.kind == "signal":
        actions = [node(mission, "Signal", f"Signal (task {i + 1})")]
    else:
        actions = [_step(mission, verb, value, f"{verb} {value:g} (task {i + 1})") for verb, value in task.steps]
    body: py_trees.behaviour.Behaviour = _seq(f"Do task {i + 1}", actions, memory=True)
    if task.timeout_s is not None:
        body = HalTimeout(f"Within {task.timeout_s:g} s", body, task.timeout_s)
    attempt = py_trees.composites.Selector(name=f"Try task {i + 1}", memory=True, children=[
        body, node(mission, "FailTask", f"Task {i + 1} failed", task=i)])
    return _seq(title, [node(mission, "TaskPending", f"Task {i + 1} pending?", task=i),
                        node(mission, "StartTask", f"Start task {i + 1}", task=i),
                        attempt, node(mission, "FinishDelivery", f"Task {i + 1} done")], memory=True)


def _step(mission: LoadedMission, verb: str, value: float, name: str) -> py_trees.behaviour.Behaviour:
    rate = mission.spec.delivery.angular_speed
    if verb == "turn":
        return node(mission, "TurnBy", name, deg=value, rate=rate)
    if verb == "drive":
        return node(mission, "DriveDistance", name, m=value)
    return node(mission, "DriveFor", name, speed=0.0, s=value)  # pause, wait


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


def turn_round_branch(mission: LoadedMission) -> list[py_trees.behaviour.Behaviour]:
    """With ``localization.direction``: the colours came in reverse order, so turn round."""
    if mission.spec.localization.direction is None:
        return []
    return [_seq("Turn round", [node(mission, "WrongWayRound", "Wrong way round?"),
                                node(mission, "TurnRound", "Turn round")], memory=True)]


def cross_branch(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    return _seq("Cross patch", [node(mission, "OnPatch", "On patch?"), node(mission, "CrossPatch", "Drive across")],
                memory=True)


def compile_mission(mission: LoadedMission) -> CompiledMission:
    """The mission's tree: its ``tree:`` (YAML or a BT.CPP XML file), else the one its sections make."""
    if mission.spec.tree is not None:
        root = trees.build(tree_elements(mission), build_context(mission))
        types = {getattr(n, "node_type", None) for n in root.iterate()}
        if mission.spec.localization.direction is not None and "BayesUpdate" in types and "TurnRound" not in types:
            raise MissionError("the tree's BayesUpdate asks for a turn round when the colours come in reverse order, "
                               "and no TurnRound node serves it; add WrongWayRound -> TurnRound (after the delivery "
                               "branch) or leave localization.direction out",
                               where=mission.where("localization", "direction"), field="localization.direction")
        return CompiledMission(mission, root)
    return CompiledMission(mission, default_tree(mission))


def tree_elements(mission: LoadedMission) -> trees.Element:
    tree = mission.spec.tree
    if isinstance(tree, str):
        if not tree.lower().endswith(".xml"):
            raise MissionError(f"expected a BehaviorTree.CPP XML file (.xml), got '{tree}'", where=mission.where("tree"),
                               field="tree")
        path = mission.base_dir / tree
        if not path.is_file():
            raise MissionError(f"no tree file {path}; write one with `mission show --xml`", where=mission.where("tree"),
                               field="tree")
        return trees.from_xml(path)
    return trees.from_yaml(tree, lambda p: mission.where(*p))


def default_tree(mission: LoadedMission) -> py_trees.behaviour.Behaviour:
    spec = mission.spec
    laps = mission.spec.finish.laps if isinstance(mission.spec.finish, Laps) else None
    done = node(mission, "MissionDone", "Mission done?", **({"laps": laps, "all_delivered": False} if laps else {}))
    finish = _seq("Finish", [done, node(mission, "Halt", "Stop", status="success")], memory=False)
    read_patch = _seq("Read patch", [
        node(mission, "NewPatch", "New patch?"),
        node(mission, "DoubleCheck", "Double-check colour"),
        node(mission, "BayesUpdate", "Bayes update"),
    ], memory=True)
    behave = py_trees.composites.Selector(
        name="Behave", memory=False,
        children=[*lift_branch(mission), stale_camera_guard(mission), finish,
                  task_branches(mission) if mission.tasks_ordered or mission.finish_office is not None
                  else delivery_branch(mission), *turn_round_branch(mission), read_patch,
                  cross_branch(mission), *search_branch(mission), node(mission, "FollowLine", "Follow line")]
    )
    return _seq(spec.name or "Mission", [node(mission, "Perceive", "Perceive"), behave], memory=False)


def belief_summary(belief: np.ndarray) -> str:
    i = int(np.argmax(belief))
    return f"office {i} ({belief[i]:.2f})"
