"""Fixes for random-lab failures (benchmarks/random_labs.py) in the calibration lap and the runs, each with its labs."""

from __future__ import annotations

import math

import numpy as np
import py_trees

from behaviours.conditions import OnPatch
from behaviours.motion import CrossPatch
from behaviours.registry import build

Status = py_trees.common.Status
LAB = "missions/lab.yaml"
#: lab.yaml's world with two offices, starting 2 m before the first: 1.8 m of straight tape (y -1.5, heading 0).
LONG_STRAIGHT = {"map": {"offices": ["blue", "orange"]}, "targets": [1], "sim": {"start_offset_m": 2.0}}


def test_a_crossing_follows_the_tape_seen_before_the_patch_not_the_heading_at_entry(sim_rig) -> None:
    """Random labs 11 and 24 (picam-v2 at 87.7 and 62.5 degrees: the image spans 5 cm either side of the
    tape): the calibration lap failed 'patch did not end within 1 m'. The crossing held the heading the
    robot had when the patch came into view, 5.6 degrees off the tape (the line follower weaving; 3.9 after
    a curve), plus wheel slip: past the patch the camera saw bare floor without the tape, which the patch
    detector cannot tell from a patch, so the patch never ended. The crossing now steers along the straight
    the line follower saw the tape on (odometry frame). Here: follow the tape, turn 8 degrees off it, cross
    0.6 m: the robot ends on the tape (it ended 13 cm beside it)."""
    rig = sim_rig(LAB, seed=1, overrides=LONG_STRAIGHT)
    spec = rig.mission.spec
    tree = py_trees.composites.Selector("Drive", memory=False, children=[  # the mission's: its camera, its band
        py_trees.composites.Sequence("Cross", memory=True, children=[OnPatch("On patch?"),
                                                                       CrossPatch("Cross", spec.crossing)]),
        build("FollowLine", "Follow line", rig.context),
    ])
    rig.run(tree, seconds=1.0, stop_on_completion=False)  # on the tape, recording where it runs
    start = rig.hal.ground_truth().pose.theta
    while rig.hal.ground_truth().pose.theta - start < math.radians(8.0):  # turned off it (no line following)
        rig.hal.command(0.0, 0.5)
        rig.hal.advance(rig.period)
    rig.hal.stop()
    for _ in range(4):
        rig.hal.advance(rig.period)
    rig.state.tracker.on_patch = True  # a patch: the crossing drives (no Perceive: it never ends)
    end = rig.hal.ground_truth().distance_travelled_m + 0.6
    while rig.hal.ground_truth().distance_travelled_m < end:
        tree.tick_once()
        rig.hal.advance(rig.period)
    pose = rig.hal.true_pose
    assert abs(pose.y + 1.5) < 0.02, f"{abs(pose.y + 1.5):.3f} m beside the tape"
    assert abs(pose.theta) < math.radians(3.0)


def test_bare_floor_without_the_tape_after_a_patch_ends_it() -> None:
    """Random labs 11 and 24: past a patch the camera, off the tape, saw bare floor departing a little from
    the floor followed before the patch (light drift while on it: 0.15-0.3 floor-tape contrasts with a
    faint tape) and no tape, which the detector took for more patch (lab 11: 0.2 after a patch at 1.5), so
    the patch never ended. The crossing now stays on the tape (the test above); as a second line, on a
    patch a strip now has to depart at least END_SHARE of what the patch did, so the patch ends there and
    the crossing's hand-over to the line search (beyond_patch_m) can act."""
    from test_patches import FLOOR, frame, primed_detector

    detector = primed_detector()
    patch = np.array([100.0, 125.0, 190.0])  # a saturated blue: ~0.8 floor-tape contrasts from the floor
    for rows in range(0, 481, 24):  # comes into view from the top, then covers the whole view
        reading = detector.observe(frame(patch=patch, patch_rows=rows, seed=rows))
    for k in range(6):
        reading = detector.observe(frame(patch=patch, patch_rows=480, seed=100 + k))
    assert reading.patch and detector.level is not None
    drifted = FLOOR * 1.04  # the light brightened a little while on the patch (0.1 contrasts: over DEPART)
    seen = []
    for rows in range(24, 481, 24):  # leaves at the bottom: bare floor, no tape in view (off the tape's line)
        image = frame(drifted, tape_cols=(0, 0), seed=200 + rows)
        image[rows:] = frame(patch=patch, patch_rows=480, seed=300 + rows)[rows:]
        seen.append(detector.observe(image).patch)
    assert not any(seen[-6:])  # the band on bare floor: off the patch
    assert seen[0]  # (the band still on the patch while the floor comes in at the top)
