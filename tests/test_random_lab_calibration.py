"""Random labs whose calibration lap was refused as not matching the map (issue 11, items 2 and 6).

Labs 4, 18, 42, 66, 72 and 900020 of benchmarks/random_labs.py: pale orange and yellow drift over
the lap (exposure drift, the light changing, vignetting, tilt) by about as much as they differ, so
one patch of the lap reads between the two colours, or a little nearer the other one, and the lap
was refused although its structure fits the map by a factor of 10 or more over any other start.
The recorded laps (tests/fixtures: each patch's median normalised reading, and one whole lap's
frames) are labelled here without driving them again.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import perception.calibration as calibration_module
from perception.calibration import (
    Episode,
    LapFrame,
    LapMismatch,
    calibrate_lap,
    label_episodes,
)

FIXTURES = Path(__file__).resolve().parent / "fixtures"
LAPS = json.loads((FIXTURES / "random_lab_laps.json").read_text())["labs"]
#: missions/lab_calibrated.yaml's map (start_before 0).
LAB_MAP = ["green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"]


def recorded(lab: str, replace: dict[int, int] | None = None) -> tuple[list[Episode], np.ndarray]:
    """The lab's patch episodes as the lap read them (``replace``: patch index -> read like this patch)."""
    patches = LAPS[lab]["patches"]
    episodes = []
    for j, p in enumerate(patches):
        colour = patches[(replace or {}).get(j, j)]["colour"]
        episodes.append(Episode(p["frames"][0], p["frames"][1], p["t"][0], p["t"][1], np.array(colour),
                                true_office=p["true_office"]))
    return episodes, np.array(LAPS[lab]["tape_ratio"])


def lap_frames(d: np.lib.npyio.NpzFile) -> list[LapFrame]:
    """A recorded lap's frames (tests/fixtures/*_lap.npz: -1 for an unknown office or verdict)."""

    def opt(v: int) -> bool | None:
        return None if v < 0 else bool(v)

    return [LapFrame(float(t), rgb.astype(np.float64), floor.astype(np.float64), line.astype(np.float64),
                     None if office < 0 else int(office), opt(int(patch)), opt(int(clean)), bool(covered))
            for t, rgb, floor, line, office, patch, clean, covered in
            zip(d["t"], d["rgb"], d["floor"], d["line"], d["true_office"], d["patch"], d["clean"], d["covered"])]


@pytest.mark.parametrize("lab", sorted(LAPS, key=int))
def test_a_lap_whose_structure_fits_the_map_is_labelled_by_it_though_one_patch_reads_between_two_colours(lab) -> None:
    episodes, tape_ratio = recorded(lab)
    first, _ = label_episodes(episodes, LAB_MAP, 0, tape_ratio=tape_ratio)
    assert first == 0
    assert [e.office for e in episodes] == [j % 12 for j in range(len(episodes))]
    assert [e.office for e in episodes] == [e.true_office for e in episodes]  # the simulator's truth


@pytest.mark.parametrize("lab, patch, like", [
    ("72", 3, 6),  # lab 72's drifting yellow at office 3, read right inside its orange patches instead
    ("4", 7, 6),   # lab 4's yellow at office 7 (orange and yellow closest of all six labs) read as its orange
    ("18", 4, 5),  # a blue read as the green after it
])
def test_a_patch_that_reads_like_another_colours_patches_is_still_refused(lab, patch, like) -> None:
    episodes, tape_ratio = recorded(lab, {patch: like})
    with pytest.raises(LapMismatch) as info:
        label_episodes(episodes, LAB_MAP, 0, tape_ratio=tape_ratio)
    assert any(f"patch {patch + 1} " in p and f"office {patch}" in p for p in info.value.problems), info.value.problems


@pytest.mark.parametrize("lab", ["72", "66"])
def test_the_recorded_lap_against_a_map_with_an_office_changed_is_refused(lab) -> None:
    for office, colour in [(4, "green"), (0, "blue"), (2, "orange")]:
        wrong = list(LAB_MAP)
        wrong[office] = colour
        episodes, tape_ratio = recorded(lab)
        with pytest.raises(LapMismatch):
            label_episodes(episodes, wrong, 0, tape_ratio=tape_ratio)


def test_the_whole_recorded_lap_of_lab_72_calibrates_with_the_maps_labels() -> None:
    """Lab 72's lap, frame by frame (was: patch 4 reads like orange, but the map has yellow at office 3)."""
    frames = lap_frames(np.load(FIXTURES / "random_lab_72_lap.npz"))
    calibration = calibrate_lap(frames, LAB_MAP, 0, readings=3, enter_frames=2)
    assert calibration.first_office == 0 and calibration.accuracy["labels_match_truth"] == "13/13"
    assert calibration.accuracy["per_colour"]["yellow"]["patches"] == 3
    assert calibration.accuracy["double_checks_right"] >= 0.97


def drawn_lap(name: str) -> tuple[list[LapFrame], list[str], int]:
    """A recorded lap of a drawn world (benchmarks/random_labs.py --drawings), frame by frame, with its map."""
    d = np.load(FIXTURES / name)
    return lap_frames(d), [str(c) for c in d["offices"]], int(d["start_before"])


def test_a_first_patch_met_before_the_floor_settled_is_matched_on_the_laps_last_patch(monkeypatch) -> None:
    """Drawing 72 starts 0.3 m before a pale orange, met 14 floor frames in: read against a floor still
    leaning on the lap's first frame, it was taken for yellow and the lap refused. The lap comes round to
    that office again; when that first patch alone does not fit, the last patch now stands for it."""
    frames, offices, start = drawn_lap("drawing_72_lap.npz")
    calibration = calibrate_lap(frames, offices, start, readings=3, enter_frames=2)
    assert calibration.first_office == start
    assert calibration.accuracy["labels_match_truth"] == f"{len(offices) + 1}/{len(offices) + 1}"
    assert [e.office for e in calibration.episodes] == [(start + j) % len(offices) for j in range(len(offices) + 1)]
    assert any("patch 1 (at 1.0 s), met 14 floor frames after the start" in n for n in calibration.notes)
    monkeypatch.setattr(calibration_module, "SETTLED_FLOOR_FRAMES", 0)  # the first crossing judged as it was read
    with pytest.raises(LapMismatch, match=r"patch 1 \(at 1\.0 s\) reads like the patches taken for yellow"):
        calibrate_lap(frames, offices, start, readings=3, enter_frames=2)


@pytest.mark.parametrize("lab, patch, like", [("72", 3, 6), ("4", 7, 6)])
def test_with_the_first_patch_skipped_the_others_are_still_judged_and_named_by_their_place(lab, patch, like) -> None:
    episodes, tape_ratio = recorded(lab)
    first, _ = label_episodes(episodes, LAB_MAP, 0, tape_ratio=tape_ratio, skipped=1)
    assert first == 0 and [e.office for e in episodes] == [e.true_office for e in episodes]
    episodes, tape_ratio = recorded(lab, {patch: like})
    with pytest.raises(LapMismatch) as info:
        label_episodes(episodes, LAB_MAP, 0, tape_ratio=tape_ratio, skipped=1)
    assert any(f"patch {patch + 1} " in p and f"office {patch}" in p for p in info.value.problems), info.value.problems
