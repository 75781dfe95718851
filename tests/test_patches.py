"""Patches without a colour model, and lap labels from the map's structure (issue 11, items 1 and 2)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from pale_labs import COURSE_LAB, COURSE_LAB_NEUTRAL_FLOOR, random_pale_lab
from perception.calibration import Episode, LapFrame, LapMismatch, calibrate_lap, label_episodes
from perception.lap import PATCH, LapReader
from perception.normalise import Background
from perception.patches import PatchDetector

from perception.config import Band, ColourReading, LineDetector

ROOT = Path(__file__).resolve().parents[1]

FLOOR = np.array([170.0, 166.0, 156.0])  # slightly warm
TAPE = np.array([66.0, 64.0, 62.0])


def frame(floor=FLOOR, tape=TAPE, patch=None, patch_rows=0, tape_cols=(280, 360), vignetting=0.25, seed=0):
    """640x480: floor, a vertical tape, the top ``patch_rows`` rows a patch (hiding the tape), vignetting, noise."""
    image = np.empty((480, 640, 3), np.float64)
    image[:] = floor
    image[:, tape_cols[0]:tape_cols[1]] = tape
    if patch_rows:
        image[:patch_rows] = patch
    v, u = np.mgrid[0:480, 0:640]
    r2 = ((u - 319.5) ** 2 + (v - 239.5) ** 2) / (319.5**2 + 239.5**2)
    image *= (1.0 - vignetting * r2)[..., None]
    image += np.random.default_rng(seed).normal(0.0, 3.0, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def primed_detector():
    bg = Background(FLOOR * 0.97, TAPE, 0.05)
    bg.floor_readings = bg.line_readings = 1
    detector = PatchDetector(bg, Band(rows=[0.35, 0.65]))
    for k in range(3):
        detector.observe(frame(seed=k))
        detector.learn_floor()
    return detector


PALE = {  # 10-25 units from the floor: brighter, darker, tinted, near grey
    "bright near-grey": FLOOR + 14,
    "lavender grey": np.array([182.0, 178.0, 192.0]),
    "dark grey": FLOOR - 18,
    "beige": np.array([192.0, 184.0, 150.0]),
    "greyish green": np.array([150.0, 162.0, 146.0]),
}


@pytest.mark.parametrize("name", sorted(PALE))
def test_a_pale_patch_entering_from_the_far_edge_is_a_patch_whatever_its_colour(name) -> None:
    detector = primed_detector()
    seen = []
    for rows in range(0, 481, 24):  # the patch comes into view from the top and covers the image
        seen.append(detector.observe(frame(patch=PALE[name], patch_rows=rows, seed=rows)).patch)
    assert not any(seen[:5])  # the colour band (rows 168-312) is not reached yet
    assert all(seen[-8:])  # band covered, then the whole image: still a patch


@pytest.mark.parametrize("gain", [1.12, 1.25, 0.8, 0.5])
def test_a_light_step_changes_the_whole_image_at_once_and_is_no_patch(gain) -> None:
    detector = primed_detector()
    for k in range(10):
        reading = detector.observe(frame(FLOOR * gain, TAPE * gain, seed=k))
        assert not reading.patch and not reading.in_view
    assert reading.step  # every strip departs with the tape in view: the light, not a patch


def test_a_light_step_where_no_tape_shows_is_no_patch_either() -> None:
    detector = primed_detector()
    no_tape = (0, 0)
    for k in range(3):
        assert not detector.observe(frame(tape_cols=no_tape, seed=k)).patch  # a gap in the tape: floor only
    for k in range(5):  # then the light jumps: everything departs at once, nothing entered from an edge
        assert not detector.observe(frame(FLOOR * 1.2, tape_cols=no_tape, seed=10 + k)).patch


def test_the_lap_reader_takes_a_bright_grey_patch_for_a_patch_not_for_floor() -> None:
    reader = LapReader(LineDetector(band=Band(rows=[0.8, 1.0]), max_chroma=40, min_contrast=40),
                       ColourReading(band=Band(rows=[0.35, 0.65])))
    decisions = []
    for k in range(20):
        decisions.append(reader.read(frame(seed=k), k * 0.05))
    patch = FLOOR + 14
    for rows in range(0, 481, 24):
        decisions.append(reader.read(frame(patch=patch, patch_rows=rows, seed=rows), 1.0 + rows / 480))
    assert PATCH not in decisions[:20] and decisions[-6:] == [PATCH] * 6
    assert np.allclose(reader.background.floor, FLOOR, atol=12)  # the patch was not taken for the floor


# ------------------------------------------------------------------ labels by structure

LAB_MAP = ["green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"]
#: Normalised colours of a pale lab whose "blue" reads purple (hue about 285 degrees).
PURPLE_BLUE = {"green": [0.8, 0.98, 0.85], "orange": [1.35, 0.92, 0.8], "yellow": [1.25, 1.2, 0.95],
               "blue": [1.3, 1.1, 1.38]}


def episodes(order, colours, jitter=0.01, seed=0):
    rng = np.random.default_rng(seed)
    return [Episode(10 * j, 10 * j + 8, float(j), float(j) + 0.4, np.array(colours[c]) + rng.normal(0, jitter, 3))
            for j, c in enumerate(order)]


def test_a_lab_whose_blue_looks_purple_is_accepted_because_its_structure_fits() -> None:
    eps = episodes([*LAB_MAP, LAB_MAP[0]], PURPLE_BLUE)
    first, notes = label_episodes(eps, LAB_MAP, 0)
    assert first == 0 and [e.label for e in eps] == [*LAB_MAP, LAB_MAP[0]]
    assert any("looks purple" in n and "structure fits" in n for n in notes)


def test_structure_not_names_places_a_lap_that_starts_elsewhere() -> None:
    order = [LAB_MAP[(5 + j) % 12] for j in range(13)]
    colours = {"green": PURPLE_BLUE["blue"], "orange": PURPLE_BLUE["green"], "yellow": PURPLE_BLUE["orange"],
               "blue": PURPLE_BLUE["yellow"]}  # every hue name wrong: only the structure can place it
    first, notes = label_episodes(episodes(order, colours), LAB_MAP, 0)
    assert first == 5 and notes[0] == "the lap's first patch matched office 5, not map.start_before (0)"


def test_names_break_a_tie_and_a_purple_blue_is_still_blue() -> None:
    offices = ["green", "orange", "blue", "yellow"]  # every colour different: every shift groups alike
    first, _ = label_episodes(episodes(["blue", "yellow", "green", "orange", "blue"], PURPLE_BLUE), offices, 0)
    assert first == 2


def test_two_assignments_that_fit_equally_are_named_with_the_patches_that_tell_them_apart() -> None:
    offices = ["green", "green", "orange", "orange"]  # shifts 0 and 2 (and 1 and 3) group the patches alike
    grey = {"green": [0.82, 0.84, 0.83], "orange": [1.2, 1.18, 1.2]}  # near grey: hues tell nothing
    with pytest.raises(LapMismatch) as info:
        label_episodes(episodes(["green", "orange", "orange", "green", "green"], grey), offices, 0)
    text = info.value.problems[0]
    assert "fits the map equally well starting at office 1 or 3" in text and "map.start_before (0)" in text
    assert "patch 1 (at 0.0 s) would be green or orange" in text
    _, notes = label_episodes(episodes(["green", "green", "orange", "orange", "green"], grey), offices, 0)
    assert any("equally well starting at office 0 or 2" in n and "took map.start_before (0)" in n for n in notes)


def test_a_lap_with_a_patch_swapped_is_still_refused_naming_it() -> None:
    offices = ["green", "orange", "blue", "yellow"]
    with pytest.raises(LapMismatch) as info:
        label_episodes(episodes(["green", "blue", "orange", "yellow", "green"], PURPLE_BLUE | {
            "orange": [1.4, 0.85, 0.6], "blue": [0.7, 0.9, 1.4]}), offices, 0)
    assert any("patch 2" in p and "office 1" in p for p in info.value.problems)


def test_a_grey_patch_frame_is_labelled_by_the_detector_not_by_its_presence() -> None:
    floor, tape = np.array([170.0, 166.0, 156.0]), np.array([66.0, 64.0, 62.0])
    frames, t = [], 0.0
    for k in range(200):
        on = (k // 40) % 2 == 1  # patches of grey 15 units brighter than the floor: presence ~0
        frames.append(LapFrame(t, (floor + 15) if on else 0.7 * floor + 0.3 * tape, floor, tape, None, on))
        t += 0.05
    offices = ["green", "green"]
    cal = calibrate_lap(frames, offices, 0)
    assert len(cal.episodes) == 2 and all(e.label == "green" for e in cal.episodes)


# ------------------------------------------------------------------ pale labs, end to end


def pale_mission(folder: Path, name: str, sim: dict) -> Path:
    from missions.testing import deep_merge

    data = yaml.safe_load((ROOT / "missions" / "lab_calibrated.yaml").read_text())
    sim = copy.deepcopy(sim)
    lens = sim.get("camera", {})  # the optics are the robot's camera (robot.camera), not the simulator's
    robot_camera = {k: lens.pop(k) for k in ("hfov_deg",) if k in lens}
    if "pitch_deg" in lens:
        robot_camera["mount"] = {"pitch_deg": lens.pop("pitch_deg")}
    data = deep_merge(data, {"sim": sim, "robot": {"camera": robot_camera}})
    data["colours"]["file"] = f"calibration/{name}.yaml"
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def calibrate_and_run(folder: Path, name: str, sim: dict, seed: int = 1) -> dict:
    from missions.loader import load_mission

    from missions.commands import calibrate as cal
    from hal.sim.backend import SimBackend
    from hal.sim.worlds import build_world
    from missions.compiler import compile_mission
    from missions.runner import run_mission

    path = pale_mission(folder, name, sim)
    mission = load_mission(path, calibration_required=False)

    def backend(m, s):
        return SimBackend(build_world(list(m.colours), m.start_before, m.spec.sim, m.base_dir), m.spec.sim, seed=s)

    frames, lap = cal.drive_lap(mission, backend(mission, 3))
    calibration = cal.fit(mission, frames)
    cal.save(mission, calibration, {"kind": "sim", "mission": str(path), "seed": 3, "lighting": "x"}, lap=lap)
    assert calibration.accuracy["labels_match_truth"] == "13/13"
    mission = load_mission(path)
    return run_mission(compile_mission(mission), backend(mission, seed)).summary()


@pytest.mark.parametrize("palette", [COURSE_LAB, COURSE_LAB_NEUTRAL_FLOOR], ids=["tinted-floor", "neutral-floor"])
def test_a_pale_course_lab_calibrates_in_one_lap_and_delivers_exactly_the_targets(palette, tmp_path: Path) -> None:
    summary = calibrate_and_run(tmp_path, "pale", {"palette": palette})
    assert summary["outcome"] == "completed" and sorted(summary["delivered"]) == [4, 6, 8]
    assert summary["false_deliveries"] == [] and summary["missed_targets"] == []


#: Drawn once, with this seed, after the detector and matcher were tuned on other draws.
HELD_OUT_SEED = 20250611


def test_a_held_out_random_pale_lab_calibrates_and_delivers(tmp_path: Path) -> None:
    """The second draw: it calibrated but delivered only 6, until the colour models stopped pooling the
    flicker of the lap's first patches (tests/test_random_lab_fixes.py). One lab only, it takes a lap and a
    run; many random labs are benchmarks/random_labs.py's (sim.randomize)."""
    rng = np.random.default_rng(HELD_OUT_SEED)
    sims = [random_pale_lab(rng) for _ in range(2)]
    summary = calibrate_and_run(tmp_path, "held_out_1", sims[1])
    assert summary["outcome"] == "completed" and sorted(summary["delivered"]) == [4, 6, 8]
    assert summary["false_deliveries"] == []
