"""Random labs that lost the line after a good calibration lap (benchmarks/random_labs.py, issue 11).

Labs 6, 80 and 48 (picam-v2, tilts 62-79 degrees, tapes 23-50 mm) all lost the line at office 1, the first
orange patch, about 6 s in: under the lab's flickering tubes the patch's reading swings frame to frame
between orange and a reading the colour model calls nothing, so the patch tracker never entered the
patch, the tape vanished under it and the line searches took over. The line detector was right (no tape
shows on a patch); what ended the runs was the search: see each test. (The flicker itself is the colour
reading's to handle; with the flicker switched off all three labs deliver at HEAD.) The searches are ticked here on a
stand-in robot whose odometry is exact (no simulator, no images), so each case takes milliseconds.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import py_trees

from behaviours.config import LineSearch
from behaviours.search import SearchLine
from behaviours.state import LineSighting, MissionState
from hal.base import Odometry
from perception.line import LineObservation

Status = py_trees.common.Status
DT = 0.05  # the missions' 20 Hz tick
WIDTH = 640


class Robot:
    """Just what SearchLine uses of a backend: a clock, exact odometry, velocity commands."""

    def __init__(self) -> None:
        self.x = self.y = self.theta = self.t = 0.0
        self.v = self.w = 0.0

    def now(self) -> float:
        return self.t

    def odometry(self) -> Odometry:
        return Odometry(self.x, self.y, self.theta, self.t)

    def command(self, linear: float, angular: float) -> None:
        self.v, self.w = linear, angular

    def stop(self) -> None:
        self.v = self.w = 0.0

    def step(self) -> None:
        self.x += self.v * math.cos(self.theta) * DT
        self.y += self.v * math.sin(self.theta) * DT
        self.theta += self.w * DT
        self.t += DT

    def drive_straight(self, metres: float, speed: float = 0.05) -> None:
        """What line following does while the line is lost: straight on, slowly."""
        self.x += metres * math.cos(self.theta)
        self.y += metres * math.sin(self.theta)
        self.t += metres / speed


def rig() -> tuple[Robot, MissionState, SearchLine]:
    robot = Robot()
    state = MissionState(filter=None, targets=(4, 6, 8), n_offices=12)  # type: ignore[arg-type]
    state.frame = SimpleNamespace(image=np.zeros((2, WIDTH, 3), np.uint8))
    search = SearchLine("Search", LineSearch())  # lab_calibrated.yaml's: back 0.3 m, 0.05 m/s, 90 deg, 0.6 rad/s
    search.setup(hal=robot, state=state)
    return robot, state, search


def see(state: MissionState, robot: Robot, position_px: float | None) -> None:
    """This tick's frame: the tape at ``position_px`` (a 23 mm tape, ~165 px wide), or no line."""
    if position_px is None:
        state.line = LineObservation(False, None, 20.0, 0.0)
        return
    state.line = LineObservation(True, position_px, 60.0, 165.0)
    state.line_seen = LineSighting(robot.t, robot.odometry(), position_px, WIDTH)


def tick(robot: Robot, search: SearchLine, seconds: float, line=lambda robot: None, state=None) -> Status:
    """Tick ``search`` for up to ``seconds`` (or until it ends), the frames showing ``line(robot)``."""
    for _ in range(round(seconds / DT)):
        if state is not None:
            see(state, robot, line(robot))
        search.tick_once()
        if search.status != Status.RUNNING:
            return search.status
        robot.step()
    return search.status


def lose_the_line_at_a_patch(robot: Robot, state: MissionState, search: SearchLine) -> None:
    """Followed along x to x = 0, where a patch the colours did not name hides the tape; straight on 4 s,
    search: back to x = 0, where the sweep sees the tape before the patch again; lost again there, 4 s on."""
    see(state, robot, 330.0)
    robot.drive_straight(0.2)
    see(state, robot, None)
    assert tick(robot, search, 20.0, lambda r: 320.0 if r.x <= 1e-3 else None, state) == Status.SUCCESS
    robot.drive_straight(0.2)
    see(state, robot, None)


def test_a_search_cut_short_by_a_patch_reading_goes_on_and_is_not_a_third_loss() -> None:
    """Random labs 6 and 80: the second search drove on past the place (0.5 m); the patch's far part read
    orange twice, the patch branch took over (a double check, 'nothing'), and when it handed back, the new
    search counted as the third loss at the same place and the mission failed at once, 0.3 m on with
    0.2 m of the drive on still to go. The tape showed again 0.1 m further on. The search goes on now."""
    robot, state, search = rig()
    lose_the_line_at_a_patch(robot, state, search)
    assert tick(robot, search, 3.0, state=state) == Status.RUNNING  # driving on past the place
    assert robot.x > 0.3
    search.stop(Status.INVALID)  # the patch branch takes over: a double check creeps on a little
    robot.drive_straight(0.045, speed=0.1)
    see(state, robot, None)
    status = tick(robot, search, 30.0, lambda r: 320.0 if r.x > 0.6 else None, state)  # with the sweep 0.3 m on
    assert state.failure is None, state.failure
    assert status == Status.SUCCESS and 0.6 < robot.x < 0.65
    assert [d.get("resumed", False) for _, kind, d in state.events if kind == "search_started"] == [False, False, True]


def test_a_resumed_drive_on_still_ends_where_the_first_would_have() -> None:
    """Going on is not starting again: with no tape anywhere the drive on stops 0.5 m from where it began,
    however it was cut, and the mission fails as before."""
    robot, state, search = rig()
    lose_the_line_at_a_patch(robot, state, search)
    start = robot.x
    tick(robot, search, 3.0, state=state)
    search.stop(Status.INVALID)
    assert tick(robot, search, 40.0, state=state) == Status.FAILURE  # with the sweep 0.3 m on (sweep_ahead_m)
    assert "0.5 m further on" in (state.failure or "")
    assert abs(robot.x - start - 0.5) < 0.01


def test_a_search_cut_short_after_the_line_showed_again_is_a_new_search() -> None:
    """The tape seen between the two searches (the patch crossed, following again): a loss soon after and
    near where the search was cut short is a new one, searched from its own last sighting."""
    robot, state, search = rig()
    lose_the_line_at_a_patch(robot, state, search)
    tick(robot, search, 3.0, state=state)
    search.stop(Status.INVALID)
    robot.drive_straight(0.2)
    see(state, robot, 320.0)  # following the line again ...
    robot.drive_straight(0.2)
    see(state, robot, None)  # ... and lost again, 0.4 m from where the search was cut, 8 s later
    tick(robot, search, DT, state=state)
    started = [d for _, kind, d in state.events if kind == "search_started"]
    assert started[-1]["legs"][0] == "back" and not started[-1].get("resumed", False)


def test_the_drive_on_past_the_place_goes_along_the_line_not_where_the_sweep_left_the_robot_pointing() -> None:
    """Random lab 48 (a 50 mm tape), at office 2 (green, unread under the flicker): the sweep found the tape
    under the camera with the robot turned 0.11 rad off it (a wide tape fills the image's middle over a
    wide angle), following had no time to turn it back (0.16 rad when the turn stopped) before the tape
    went under the patch, and the drive on past the place held that heading: 0.5 m on, the robot was 16 cm
    beside the tape, which the line band sees only within 5 cm, and the mission failed ("not found 0.5 m
    further on", 47 s). The drive on now holds the heading the line was followed at before the first
    search there."""
    robot, state, search = rig()
    see(state, robot, 340.0)  # followed along x (heading 0), the tape a little right of centre
    robot.drive_straight(0.2)
    see(state, robot, None)
    # the sweep turns right first; the wide tape is under the camera once the robot is 0.15 rad round
    assert tick(robot, search, 20.0, lambda r: 320.0 if r.theta < -0.15 else None, state) == Status.SUCCESS
    crooked = robot.theta
    assert crooked < -0.15
    robot.drive_straight(0.2)  # lost again at once: straight on, crooked
    see(state, robot, None)
    y0 = robot.y
    # no tape in this stand-in: 0.5 m on (sweeping 0.3 m on), then stop
    assert tick(robot, search, 40.0, state=state) == Status.FAILURE
    assert abs(robot.theta) < 0.03, f"drove on at {robot.theta:.2f} rad, the line runs at 0"
    assert robot.y - y0 > 0.5 * crooked / 2  # drifted less than half as far as holding the crooked heading


def test_the_time_on_a_patch_does_not_count_as_the_line_lost() -> None:
    """Random lab 43 (course-sim at 64 degrees, a 0.5 m patch): after the delivery at office 6 the crossing
    was cut short where the colour band had left the patch but the line band, lower in the image, was still
    on it (the tracker cleared, entered, cleared). The line had last shown before the patch, 8 s earlier, so
    the line counted as lost at once; the search backed the camera onto the patch, swept there and failed,
    with the tape 5 cm ahead. The clock now starts when the patch is left: line following drives on, slowly."""
    from behaviours.search import LineLost

    robot = Robot()
    state = MissionState(filter=None, targets=(4, 6, 8), n_offices=12)  # type: ignore[arg-type]
    lost = LineLost("Line lost?", 4.0)  # lab_calibrated.yaml's lost_line.timeout_s
    lost.setup(hal=robot, state=state)
    robot.t = 52.0
    see(state, robot, 320.0)  # the last frame showing the tape, at the patch's edge
    assert not lost.check()
    state.tracker.on_patch, state.tracker.episode = True, state.tracker.episode + 1  # read, delivered, crossed
    robot.t = 59.7
    assert not lost.check()
    state.tracker.on_patch = False  # off the patch (as the colour band sees it)
    see(state, robot, None)
    robot.t = 60.0
    assert not lost.check(), "the 8 s on the patch counted as the line lost"
    robot.t = 63.9
    assert not lost.check()
    robot.t = 64.05
    assert lost.check()  # 4 s off the patch without the tape: lost
