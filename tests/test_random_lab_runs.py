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


def _on_covering_patch(sim_rig):
    """lab.yaml's long straight, followed until the patch detector sees the patch over the band."""
    rig = sim_rig(LAB, seed=1, overrides=LONG_STRAIGHT)
    follow = build("FollowLine", "Follow line", rig.context)
    covered = lambda r: r.perceive.patch is not None and r.perceive.patch.covered and r.state.tracker.on_patch  # noqa: E731
    rig.run(follow, seconds=20.0, until=covered, stop_on_completion=False)
    assert covered(rig)
    rig.hal.stop()
    return rig


def _read_off_the_model(rig, frames: int) -> None:
    """``frames`` frames on the spot whose colour the classifier does not name (the reading is unchanged)."""
    import dataclasses

    from perception.colour import NOTHING

    classifier = rig.perceive.classifier
    real = classifier.classify_detail
    classifier.classify_detail = lambda *a, **k: dataclasses.replace(real(*a, **k), colour=NOTHING)
    try:
        for _ in range(frames):
            rig.tick(py_trees.behaviours.Success("Wait"))
    finally:
        classifier.classify_detail = real


def test_after_a_delivery_turn_a_patch_read_just_off_its_model_is_not_left(sim_rig) -> None:
    """Random lab 42: after the delivery turn at office 6 (an orange 11.8 RGB units from the floor) the
    reading sat just off the colour model, 'nothing' on most frames, while the patch detector still saw
    the patch over the whole band. Three 'nothing's ended the episode; the robot, on the patch with the
    tape hidden, took the line for lost and the search failed. After a delivery on it, a patch that still
    covers the band and reads as it did (here: the very same reading) is not left; bare floor still ends it."""
    from behaviours.state import DeliveryRecord

    rig = _on_covering_patch(sim_rig)
    episode = rig.state.tracker.episode
    rig.state.pending = DeliveryRecord(office=1, confidence=1.0, time=rig.hal.now(), true_office=1)
    for _ in range(4):  # the delivery holds the patch (the turn itself is not needed here)
        rig.tick(py_trees.behaviours.Success("Deliver"))
    rig.state.pending = None
    _read_off_the_model(rig, 10)
    assert rig.state.tracker.on_patch and rig.state.tracker.episode == episode
    for _ in range(160):  # drive on along the tape (0.8 m): off the patch past its end
        rig.hal.command(0.1, 0.0)
        rig.tick(py_trees.behaviours.Success("Drive"))
        if not rig.state.tracker.on_patch:
            break
    assert not rig.state.tracker.on_patch and rig.state.tracker.episode == episode


def test_without_a_delivery_a_patch_read_as_no_colour_is_left(sim_rig) -> None:
    """The hold above is for the patch a delivery turned on: elsewhere 'nothing' ends the episode as before
    (a dimmed patch read as no colour is driven off like floor: test_faults' dim step)."""
    rig = _on_covering_patch(sim_rig)
    _read_off_the_model(rig, 10)
    assert not rig.state.tracker.on_patch
