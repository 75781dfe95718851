"""Behaviour-level tests: real behaviours ticked on small simulated worlds (the sim_rig fixture)."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest

from behaviours.conditions import OnPatch
from behaviours.motion import CrossPatch, DriveFor, FollowLine, wrap_angle
from behaviours.search import LineLost, SearchLine
from behaviours.state import DeliveryRecord, PatchTracker
from missions.compiler import compile_mission, delivery_branch

Status = py_trees.common.Status
LAB = "missions/lab.yaml"
FLOOR = "missions/lab_floor.yaml"
SEED = "missions/seed.yaml"
# A small loop with two offices far apart: mostly tape and curves.
SMALL = {"map": {"offices": ["blue", "orange"]}, "targets": [1],
         "sim": {"world": {"width_m": 2.4, "height_m": 1.6, "corner_radius_m": 0.5}}}


def follow_tree(rig):  # the line-following part of the mission tree: cross patches, follow the tape
    spec = rig.mission.spec
    return py_trees.composites.Selector("Drive", memory=False, children=[
        py_trees.composites.Sequence("Cross", memory=True, children=[OnPatch("On patch?"),
                                                                       CrossPatch("Cross", spec.crossing)]),
        FollowLine("Follow line", spec.line_following),
    ])


@pytest.mark.parametrize("seed", [1, 2])
def test_line_following_holds_the_line_through_curves(sim_rig, seed: int) -> None:
    rig = sim_rig(LAB, seed=seed, overrides=SMALL)
    worst = []

    def track(r) -> bool:
        p = r.hal.true_pose
        if r.world.office_at(p.x, p.y) is None:
            worst.append(r.world.distance_to_line(p.x, p.y))
        return False

    rig.run(follow_tree(rig), seconds=60.0, until=track, stop_on_completion=False)
    travelled = rig.hal.ground_truth().distance_travelled_m
    assert travelled > rig.world.loop_length_m  # a full lap: four curves
    assert max(worst) < 0.03, f"left the tape by {max(worst):.3f} m"
    assert rig.state.failure is None


def test_seed_p_controller_follows_a_curve_at_its_speed(sim_rig) -> None:
    rig = sim_rig(SEED, seed=1, overrides=SMALL)
    worst = []
    rig.run(follow_tree(rig), seconds=120.0, stop_on_completion=False,
            until=lambda r: worst.append(r.world.distance_to_line(r.hal.true_pose.x, r.hal.true_pose.y)) or False)
    assert rig.hal.ground_truth().distance_travelled_m > 3.0
    assert max(worst[:]) < 0.05


def start_on_the_tape(world, s: float) -> dict:
    """A ``sim.world.start`` on the tape ``s`` metres along the loop, heading along it."""
    i = int(np.searchsorted(world.path_s, s))
    a, b = world.path[i], world.path[(i + 2) % len(world.path)]
    return {"x_m": float(a[0]), "y_m": float(a[1]), "heading_deg": math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))}


# Arrivals that leave the crossing beside the tape (since the floor reading and patch detector changed, an
# arrival from 0.4 m finds the tape straight after the patch, so it no longer tests the hand-over)
@pytest.mark.parametrize("before_m, creep_s", [(0.45, 1.8), (0.5, 2.0), (0.55, 2.2)])
def test_a_patch_on_a_curve_is_crossed_and_the_tape_found_beside_it(sim_rig, before_m: float, creep_s: float) -> None:
    """Office 6 of the floor-image loop lies on a curve (radius ~1.1 m): a straight crossing ends
    beside the tape. The robot arrives straight, as the double-check creep leaves it; the
    crossing must hand over to the search, which finds the tape, and following goes on."""
    world = sim_rig(FLOOR, seed=1).world
    office6 = world.patches[6]
    rig = sim_rig(FLOOR, seed=1, overrides={"map": {"start_before": 6}, "sim": {"world": {
        "start": start_on_the_tape(world, office6.centre_s - before_m)}}})
    spec = rig.mission.spec
    lost = spec.line_following.lost_line
    drive = py_trees.composites.Selector("Drive", memory=False, children=[
        py_trees.composites.Sequence("Cross", memory=True, children=[OnPatch("On patch?"),
                                                                       CrossPatch("Cross", spec.crossing)]),
        py_trees.composites.Sequence("Search", memory=True, children=[LineLost("Lost?", lost.timeout_s),
                                                                        SearchLine("Search", lost.search)]),
        FollowLine("Follow line", spec.line_following),
    ])
    creep = py_trees.decorators.OneShot("Once", DriveFor("Arrive straight", 0.1, creep_s),
                                        py_trees.common.OneShotPolicy.ON_COMPLETION)
    tree = py_trees.composites.Sequence("Arrive, then drive", memory=False, children=[creep, drive])
    rig.run(tree, seconds=14.0, stop_on_completion=False, until=lambda r: r.state.failure is not None)

    kinds = [kind for _, kind, _ in rig.state.events]
    assert rig.state.failure is None
    assert "crossing_lost_line" in kinds  # the crossing did come off beside the tape ...
    assert [data["found"] for _, kind, data in rig.state.events if kind == "search_done"] == [True]
    p = rig.hal.true_pose
    assert rig.world.distance_to_line(p.x, p.y) < 0.03  # ... and the robot is back on it, following
    assert rig.hal.ground_truth().distance_travelled_m > 1.5


def test_a_patch_triggers_exactly_one_double_checked_update(sim_rig) -> None:
    rig = sim_rig(LAB, seed=3)
    tree = compile_mission(rig.mission).root
    rig.setup(tree)
    # drive until the camera has left office 0 and the next one is not yet reached
    rig.run(tree, seconds=30.0, stop_on_completion=False,
            until=lambda r: r.hal.ground_truth().distance_travelled_m > 0.3 + 0.4 + 0.25)
    kinds = [kind for _, kind, _ in rig.state.events]
    assert kinds.count("double_check") == 1
    assert len(rig.state.updates) == 1
    update = rig.state.updates[0]
    assert update.reading == "green" and update.true_office == 0


@pytest.mark.parametrize("mission", [LAB, SEED])
def test_delivery_turn_returns_to_the_original_heading(sim_rig, mission: str) -> None:
    rig = sim_rig(mission, seed=4)
    branch = delivery_branch(rig.mission)
    rig.setup(branch)
    start = rig.hal.true_pose.theta
    rig.state.pending = DeliveryRecord(office=4, confidence=0.95, time=0.0, true_office=4)
    headings = []
    status = rig.run(branch, seconds=60.0, until=lambda r: headings.append(r.hal.true_pose.theta) or False)
    assert status == Status.SUCCESS
    turned = max(abs(wrap_angle(h - start)) for h in headings)
    assert math.degrees(turned) == pytest.approx(90.0, abs=6.0)
    assert abs(math.degrees(wrap_angle(rig.hal.true_pose.theta - start))) < 4.0
    assert rig.state.delivered_offices == [4] and rig.state.pending is None
    assert rig.hal.command_log[-1][1:] in ((0.0, 0.0), (rig.mission.spec.delivery.depart_speed, 0.0))


def test_timed_manoeuvres_run_across_ticks_on_the_hal_clock(sim_rig) -> None:
    rig = sim_rig(LAB, seed=1)
    drive = DriveFor("Drive", 0.1, 1.0)
    ticks_before = rig.ticks
    assert rig.run(drive, seconds=5.0) == Status.SUCCESS
    assert rig.ticks - ticks_before == pytest.approx(1.0 * rig.mission.spec.runner.tick_hz, abs=1)
    assert rig.hal.now() == pytest.approx(1.0, abs=0.11)


def test_stale_camera_guard_stops_the_robot_and_resumes(sim_rig) -> None:
    rig = sim_rig(LAB, seed=5, overrides={"sim": {"faults": {"camera_dropouts": [{"at_s": 3.0, "duration_s": 2.0}]}}})
    tree = compile_mission(rig.mission).root
    rig.setup(tree)
    rig.run(tree, seconds=8.0, stop_on_completion=False)
    stale = rig.mission.spec.safety.stale_frame_s
    period = rig.period
    during = [(t, v, w) for t, v, w in rig.hal.command_log if 3.0 + stale + period < t < 5.0]
    assert during and all(v == 0.0 and w == 0.0 for _, v, w in during)
    after = [(t, v) for t, v, _ in rig.hal.command_log if t > 5.0 + 2 * period]
    assert any(v > 0.05 for _, v in after)
    kinds = [kind for _, kind, _ in rig.state.events]
    assert "guard_triggered" in kinds and "guard_cleared" in kinds


# Issue 13 item 1: a lap near the physical limit.
FAST = {"line_following": {"cruise_speed": 0.26}, "double_check": {"speed": 0.26}, "crossing": {"speed": 0.26},
        "delivery": {"angular_speed": 1.82, "turn_decel": 6.0}}
# Start 0.5 m before the lab loop's first curve (after office 3's patch), 1.65 m before office 4's patch
BEFORE_THE_CURVE = {"map": {"start_before": 4}, "sim": {"start_offset_m": 1.65}}


def _along(world, x: float, y: float) -> float:
    """Distance along the tape (from the start) of the tape point nearest (x, y)."""
    return float(world.path_s[int(np.argmin(np.hypot(world.path[:, 0] - x, world.path[:, 1] - y)))])


def _curve_start(world) -> float:
    """Where the tape first bends (curvature above 0.5 per metre), metres along it from the start."""
    d = np.diff(world.path, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    curvature = np.abs(np.diff(heading)) / np.diff(world.path_s[: len(heading)])
    return float(world.path_s[int(np.argmax(curvature > 0.5)) + 1])


def _speeds_up_to_the_curve(sim_rig, look_ahead: dict | None, wheel_limit: bool = False,
                            commands: list | None = None) -> tuple[float, list[tuple[float, float]]]:
    """The curve's start and (metres along the tape, forward command) per tick, following the line to it
    (and into it); ``commands`` collects the (forward, turn) commands."""
    lf = {**FAST["line_following"], "look_ahead": look_ahead, "wheel_limit": wheel_limit}  # None: none
    rig = sim_rig(LAB, seed=1, overrides={**BEFORE_THE_CURVE, "line_following": lf})
    curve = _curve_start(rig.world)
    assert curve == pytest.approx(0.5, abs=0.05)
    follow = FollowLine("Follow line", rig.mission.spec.line_following, line=rig.mission.spec.perception.line)
    out = []

    def at(r) -> bool:
        p = r.hal.true_pose
        out.append((_along(r.world, p.x, p.y), r.hal.last_command[0]))
        if commands is not None:
            commands.append(r.hal.last_command)
        return out[-1][0] > curve + 0.3

    rig.run(follow, seconds=6.0, until=at, stop_on_completion=False)
    assert rig.state.failure is None
    return curve, out


def test_line_following_slows_before_a_curve_the_camera_sees_and_cruises_on_the_straight(sim_rig) -> None:
    look = {"start_deg": 4, "full_deg": 12, "curve_speed": 0.2}
    at, fast = _speeds_up_to_the_curve(sim_rig, look)
    straight = [v for s, v in fast if 0.15 < s < at - 0.25]
    assert straight and min(straight) > 0.25  # the top speed on the straight: no slow-down there
    # the axle still on the straight, the camera sees the bend: slowing, at curve_speed where the curve starts
    before = [v for s, v in fast if at - 0.06 < s < at]
    assert before and max(before) < 0.25
    assert next(v for s, v in fast if s >= at) < 0.21
    curve = [v for s, v in fast if at + 0.1 < s < at + 0.3]
    assert curve and max(curve) <= 0.2 + 1e-9
    # without look_ahead the robot meets the curve at the top speed (less the error slow-down)
    _, blind = _speeds_up_to_the_curve(sim_rig, None)
    assert min(v for s, v in blind if at - 0.1 < s < at) > 0.24


def test_with_wheel_limit_no_wheel_is_asked_for_more_than_the_top_speed_in_a_curve(sim_rig) -> None:
    """A TurtleBot3's wheels top out at 0.26 m/s: turning at the top speed asks the outer wheel for more."""
    def worst(limit: bool) -> float:
        commands: list = []
        _speeds_up_to_the_curve(sim_rig, None, wheel_limit=limit, commands=commands)
        return max(abs(v) / 0.26 + abs(w) / 1.82 for v, w in commands)  # the outer wheel over its top speed

    assert worst(False) > 1.1  # the curve at 0.26 m/s: the outer wheel asked for 10% over its limit or more
    assert worst(True) <= 1.0 + 1e-9


def test_a_delivery_turn_runs_at_the_full_rate_and_brakes_at_the_set_deceleration(sim_rig) -> None:
    from behaviours.motion import OdometryTurn

    def turn(decel: float | None) -> tuple[float, float, float]:
        rig = sim_rig(LAB, seed=1)
        node = OdometryTurn("Turn", math.radians(90), 1.82, decel)
        start, t0, rates = rig.hal.odometry().theta, rig.hal.now(), []
        status = rig.run(node, seconds=5.0, until=lambda r: rates.append(r.hal._drive.body_velocity[1]) or False)
        assert status == Status.SUCCESS
        took = rig.hal.now() - t0
        rig.run(DriveFor("Settle", 0.0, 0.5), seconds=1.0)  # the wheels coast to a stop
        return took, math.degrees(wrap_angle(rig.hal.odometry().theta - start)), max(rates)

    took, turned, top = turn(6.0)
    assert top > 1.78  # the full rate (the drive's acceleration limit and motor lag get it there)
    assert took < 1.3 and turned == pytest.approx(90.0, abs=1.0)
    old_took, old_turned, _ = turn(None)  # the proportional slow-down creeps the last 25 degrees
    assert old_took > took + 0.3 and old_turned == pytest.approx(90.0, abs=1.0)


def test_lab_reads_and_double_checks_a_patch_on_the_move_and_crosses_it_at_the_top_speed(sim_rig) -> None:
    """lab.yaml: no creep stop at a patch; the double-check's readings come at the top speed and are right."""
    from behaviours.localize import DoubleCheck

    rig = sim_rig(LAB, seed=3)
    tree = compile_mission(rig.mission).root
    rig.setup(tree)
    check = next(n for n in tree.iterate() if isinstance(n, DoubleCheck))
    cross = next(n for n in tree.iterate() if isinstance(n, CrossPatch))
    reading, crossing = [], []

    def watch(r) -> bool:
        at = (r.hal.last_command[0], r.hal._drive.body_velocity[0])
        (reading if check.status == Status.RUNNING else crossing if cross.status == Status.RUNNING else []).append(at)
        return len(r.state.updates) >= 2 and cross.status != Status.RUNNING

    rig.run(tree, seconds=20.0, stop_on_completion=False, until=watch)
    assert [(u.reading, u.true_office) for u in rig.state.updates] == [("green", 0), ("orange", 1)]
    # read twice at the top speed: no creep (the wheels still catching up from the line follower's pace)
    assert len(reading) >= 6 and {v for v, _ in reading} == {0.26} and min(v for _, v in reading) > 0.19
    assert len(crossing) >= 20 and {v for v, _ in crossing[5:]} == {0.26} and min(v for _, v in crossing[5:]) > 0.25


def test_a_stains_episode_opens_a_new_one_for_the_patch_it_runs_into() -> None:
    """Judged a stain, the episode's other colour held for enter_frames is a patch of its own; on a
    patch that was read as an office (or for a single odd frame) the episode stays one."""
    def episodes(readings: list[str], stain_after: int | None) -> int:
        tracker = PatchTracker(enter_frames=2, clear_frames=3)
        for i, colour in enumerate(readings):
            tracker.observe(colour)
            if i == stain_after:
                tracker.judged_stain(readings[i])
        return tracker.episode

    stain_then_patch = ["green", "green", "green", "nothing", "nothing", "blue", "blue", "blue"]
    assert episodes(stain_then_patch, stain_after=2) == 2
    assert episodes(stain_then_patch, stain_after=None) == 1  # an office read green: one patch
    assert episodes(["green", "green", "green", "blue", "green", "green"], stain_after=2) == 1  # one odd frame
    assert episodes(["green", "green", "nothing", "nothing", "nothing", "blue", "blue"], stain_after=1) == 2
