"""A crossing that comes off its patch beside the tape: the search's sweep must reach the tape.

Turning in place, lab.yaml's line band (the bottom 15% of the image, 0.067-0.086 m ahead of the axle)
sweeps tape up to about 0.12 m from the axle. A heading gone wrong on the patch (wheels slipping
unseen by the encoders while crossing it or turning to deliver at it), or a stain lying on a curve
that the crossing drives straight over, leaves the tape 0.13-0.3 m to one side. The search now also
looks along the image's far edge (0.18-0.19 m ahead), which reaches about 0.21 m, and creeps towards
tape seen there. Each test is one soak run written out literally; the slips with odometry's heading
from the wheels (``robot.heading: wheels``, as on bare XM430s, and as the simulator had it when these
were soak runs): with the TurtleBot3's IMU heading the gyro sees the slip's turn and the crossing
stays on the tape (tests/test_faults.py), so these searches are then not needed.
"""

from __future__ import annotations

from test_faults import assert_failed_cleanly, assert_recovered, events
from test_faults import run_lab as run_lab_with

WHEELS = {"robot": {"heading": "wheels"}}


def test_a_slip_while_crossing_a_patch_is_recovered_by_the_far_sweep() -> None:
    """Wheel-slip soak seed 20: the left wheel slips 29% for 3.1 s from 26.3 s, while the robot crosses
    office 4's patch; the crossing comes off it 0.14 m beside the tape. Before, the sweep in place saw
    nothing, the drive on went 0.5 m further off, and the mission failed."""
    slip = {"at_s": 26.34, "duration_s": 3.136, "left": -0.294, "right": -0.056}
    result, hal = run_lab_with({"wheel_slips": [slip]}, WHEELS, targets=[4, 6, 8], seed=20)
    assert_recovered(result, hal)  # every target, no false delivery, within limits, stopped
    assert events(result, "crossing_lost_line") and events(result, "search_done")[0][1]["found"] is True


def test_a_stain_on_a_curve_is_crossed_along_the_tape_and_the_line_never_lost() -> None:
    """Stain soak seed 4: an orange stain on the tape 55% of the way from office 3 to office 4, where the
    tape bends. Holding the robot's heading, the straight crossing ended 0.14 m beside the tape, out of reach
    of the sweep in place, and only the far edge's sweep found it; along the tangent of the tape seen up to
    the stain (tests/test_crossing_after_corner.py) it stays on the tape (no stain soak seed of 1-60 now
    loses the line on a crossing; 5 did)."""
    stain = {"after_office": 3, "at": 0.545, "colour": "orange"}
    result, hal = run_lab_with({"false_patches": [stain]}, targets=[4, 6, 8], seed=4)
    assert_recovered(result, hal)
    assert not events(result, "crossing_lost_line") and not events(result, "search_started")


def test_a_search_beyond_reach_fails_cleanly_and_says_it_drove_on() -> None:
    """Wheel-slip soak seed 19: the slip (1.3 s from 10.0 s, the right wheel 45% slower) yaws the robot on a
    patch so far that the crossing comes off it beside the tape, beyond both bands' reach. The mission fails,
    stopped, and the reason says the drive on was tried too (it used to read as if it had not). (Seed 33,
    which this test used before, now recovers: the crossing follows the tangent of the bent trail.)"""
    slip = {"at_s": 10.01, "duration_s": 1.299, "left": 0.071, "right": -0.453}
    result, hal = run_lab_with({"wheel_slips": [slip]}, WHEELS, targets=[4, 6, 8], seed=19)
    assert_failed_cleanly(result, hal, "swept 90 deg each way and drove 0.5 m on")
    assert events(result, "search_started")[-1][1]["legs"][-1] == "ahead"


def test_a_camera_slower_than_the_tick_creeps_to_the_far_sighting_without_jerking() -> None:
    """Slip seed 20 with a 10 fps camera (the tree ticks at 20 Hz): the far edge's sighting is held until
    the next frame, as the line band's is. It used to count only on the tick a frame arrived, so the robot
    crept towards the tape on one tick and turned in place on the next: 54 switches between the two in
    one search (2 at 30 fps, where every tick has a new frame)."""
    slip = {"at_s": 26.34, "duration_s": 3.136, "left": -0.294, "right": -0.056}
    result, hal = run_lab_with({"wheel_slips": [slip]}, {"robot": {"camera": {"fps": 10}, "heading": "wheels"}}, targets=[4, 6, 8],
                               seed=20)
    assert_recovered(result, hal)
    start, end = events(result, "search_started")[0][0], events(result, "search_done")[0][0]
    kinds = ["turn" if v == 0.0 and w != 0.0 else "creep" if v > 0.0 else "other"
             for t, v, w in hal.command_log if start <= t <= end]
    switches = sum(1 for a, b in zip(kinds, kinds[1:]) if {a, b} == {"turn", "creep"})
    assert switches <= 10, switches
