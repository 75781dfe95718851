"""Fixes for failures found on random labs (benchmarks/random_labs.py, sim.randomize), each with its lab."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from test_perception_rendered import pose_along

from hal.sim.backend import FloorRenderer, Optics
from hal.sim.camera import PinholeCamera
from hal.sim.lighting import LightingSchedule, NoiseBank
from hal.sim.randomize import exposure_gain
from hal.sim.worlds import build_world
from missions.loader import load_mission_text
from perception.line import detect_line

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "lab_calibrated.yaml"


def random_lab(seed: int):
    data = yaml.safe_load(MISSION.read_text())
    data["sim"]["randomize"] = {"seed": seed}
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), f"random lab {seed}", base_path=MISSION,
                                calibration_required=False)
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    camera = PinholeCamera.from_spec(mission.spec.sim.camera)
    sim = mission.spec.sim
    optics = Optics(sim.camera.vignetting, 30.0, lambda: (0.18, 0.0))  # vignetting and motion blur at cruise speed
    renderer = FloorRenderer(world, camera, tuple(int(c) for c in sim.palette["floor"]), optics)
    noise = NoiseBank(camera.height, camera.width, sim.noise_sigma, np.random.default_rng(0))
    return mission, world, renderer, noise


def test_a_narrow_blurred_tape_under_dim_light_is_still_the_line() -> None:
    """Random lab 7: a 17 mm tape 94 grey levels darker than the floor, under the mission's cloudy
    light, shows a dip of only ~40 in the line band once the optics blur it; with min_contrast 40
    the calibration lap lost the line ("line lost for more than 4 s") on the first straight."""
    mission, world, renderer, noise = random_lab(7)
    t = 40.0  # where the lap lost it: the cloudy light, the exposure as it was then
    light = LightingSchedule(mission.spec.sim.lighting).light(t).scaled(gain=exposure_gain(mission.spec.sim.randomize)(t))
    lost = 0
    poses = [pose_along(world, s) for s in np.arange(0.2, world.loop_length_m, 0.25)]
    on_tape = [p for p in poses if world.office_label.size and _off_patch(world, p)]
    for pose in on_tape:
        lost += not detect_line(renderer.render(pose, light, noise, 0), mission.spec.perception.line).found
    assert len(on_tape) > 20 and lost <= 0.05 * len(on_tape)


def _off_patch(world, pose) -> bool:
    """No patch within 0.35 m of the robot (the line band sees bare floor and tape)."""
    return all(np.hypot(pose[0] - p.centre_xy[0], pose[1] - p.centre_xy[1]) > 0.35 for p in world.patches)


def test_the_floor_beside_a_pale_patch_brighter_than_it_is_not_the_line() -> None:
    """The pale course lab at min_contrast 25: on a patch brighter than the floor the band's floor level is
    the patch's, so the floor seen beside the patch, cut by the image's edge, is a one-sided dip of ~30
    levels; the robot steered to it and drove the loop backwards. A dip cut by the edge counts from 40."""
    from perception.config import LineDetector

    cfg = LineDetector.model_validate({"method": "robust", "band": {"rows": [0.8, 1.0]}, "smoothing_px": 9,
                                       "min_contrast": 25, "max_chroma": 40})
    image = np.empty((480, 640, 3), np.uint8)
    image[:] = (176, 184, 168)  # a near-grey green patch over the band (it hides the tape) ...
    image[:, 560:] = (150, 146, 138)  # ... and the floor beside it, 30 levels darker, at the image's edge
    assert not detect_line(image, cfg).found
    image[:, 300:330] = (150, 146, 138)  # the same darkness with brighter pixels on both sides is the line
    found = detect_line(image, cfg)
    assert found.found and abs(found.position_px - 314.5) < 2


def test_a_faint_tape_is_still_followed_while_the_light_changes_colour() -> None:
    """Random lab 18: a 15 mm tape blurred to ~35 levels below the floor; as the fluorescent light gave
    way to daylight (blue up, red down, a few percent), its pixels, normalised against the tape followed
    a moment before, left the grey line, were refused as tape and never taken again: the tape reference
    froze, the floor dimmed down to it and every patch reading blew up (the lap did not match the map)."""
    from perception.config import ColourReading, LineDetector
    from perception.line import LineObservation
    from perception.normalise import Background

    floor, tape = np.array([150.0, 154.0, 140.0]), np.array([116.0, 120.0, 108.0])
    line_cfg = LineDetector.model_validate({"method": "robust", "band": {"rows": [0.8, 1.0]}})
    colour_cfg = ColourReading.model_validate({"band": {"rows": [0.35, 0.65]}})
    background = Background(floor, tape, 0.05)
    line = LineObservation(True, 320.0, 35.0, 24.0)
    rng = np.random.default_rng(0)
    for k in range(200):
        gain = np.array([1.0 - 0.15 * k / 200, 1.0 - 0.1 * k / 200, 1.0 + 0.1 * k / 200])  # towards daylight, dimmer
        image = np.empty((480, 640, 3))
        image[:] = floor * gain
        image[:, 308:332] = tape * gain
        image = np.clip(image + rng.normal(0.0, 2.0, image.shape), 0, 255).astype(np.uint8)
        background.observe(image, colour_cfg, line_cfg, line)
    assert np.allclose(background.floor, floor * gain, atol=4.0)  # followed with a lag of a few levels
    assert np.allclose(background.line, tape * gain, atol=4.0), background.line_readings  # the tape too


def _flicker_lap(flicker_patches: int, amplitude: float = 0.09):
    """A lap's frames (the lab map, 13 patches) of random lab 6's colours: orange a pale yellow's
    brightness 8% down, the same hue. The light flickers (frame to frame, +-amplitude) over the first
    ``flicker_patches`` patches, floor and patches alike, then is steady."""
    from perception.calibration import LapFrame

    offices = ["green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange",
               "yellow"]
    floor, tape = np.array([126.0, 133.0, 133.0]), np.array([79.0, 85.0, 86.0])
    normalised = {"green": [0.645, 0.952, 0.749], "orange": [1.193, 0.99, 0.58], "yellow": [1.493, 1.177, 0.788],
                  "blue": [0.622, 1.091, 1.331]}
    raw = {k: tape + np.array(v) * (floor - tape) for k, v in normalised.items()}
    rng = np.random.default_rng(1)
    frames, t, k = [], 0.0, 0
    for j, name in enumerate([*offices, offices[0]]):
        for on in [False] * 12 + [True] * 30:
            gain = 1.0 + (amplitude * (1 if k % 2 else -1) if j < flicker_patches else 0.0)
            rgb = (raw[name] if on else 0.93 * floor + 0.07 * tape) * gain + rng.normal(0.0, 0.3, 3)
            frames.append(LapFrame(t, rgb, floor, tape, j % 12, on, not on, on))
            t, k = t + 0.05, k + 1
    return frames, offices, raw, floor, tape


def test_a_pale_colour_a_step_darker_than_another_is_read_once_the_flicker_stops() -> None:
    """Random lab 6: the lap began under flickering tubes. Pooled over every frame, the flickering patches
    made each colour's model wide along its brightness, and a fixed 6% brightness allowance on top made
    orange (yellow 8% darker) an explanation of yellow and back: orange never read, the run never delivered.
    The models come from patch-to-patch spread and the median patch's scatter; the flicker allowed for is
    the one the floor shows now."""
    from perception.calibrated import CalibratedClassifier
    from perception.calibration import calibrate_lap

    frames, offices, raw, floor, tape = _flicker_lap(flicker_patches=4)
    cal = calibrate_lap(frames, offices, 0)
    assert cal.accuracy["labels_match_truth"] == "13/13"
    assert cal.accuracy["per_colour"]["orange"]["double_checks_right"] >= 0.9
    assert cal.accuracy["per_colour"]["yellow"]["double_checks_right"] >= 0.9
    classifier = CalibratedClassifier(cal.model, track=False)
    assert classifier.classify(raw["orange"], on_patch=True, covered=True) == "orange"
    assert classifier.classify(raw["yellow"], on_patch=True, covered=True) == "yellow"


def test_under_flicker_a_reading_between_two_colours_is_nothing_not_the_wrong_one() -> None:
    """The flicker the floor shows now is allowed for: yellow 8% dimmed (orange's brightness) while the light
    flickers by that much is nothing; with the light steady the same reading is orange."""
    from perception.calibrated import FlickerMeter, ColourDecider
    from perception.calibration import calibrate_lap
    from perception.normalise import normalise

    frames, offices, raw, floor, tape = _flicker_lap(flicker_patches=4)
    cal = calibrate_lap(frames, offices, 0)
    meter = FlickerMeter()
    for k in range(40):
        meter.observe((0.93 * floor + 0.07 * tape) * (1.0 + 0.09 * (1 if k % 2 else -1)))
    assert meter.flicker >= 0.08
    decider = ColourDecider(cal.model)
    y = normalise(raw["yellow"] * 0.93, floor, tape)
    assert decider.decide(y, on_patch=True, covered=True, flicker=meter.flicker).colour == "nothing"
    assert decider.decide(y, on_patch=True, covered=True, flicker=0.0).colour == "orange"


def test_a_patch_under_flicker_beating_with_the_frame_rate_is_read_on_every_frame() -> None:
    """Random labs 6, 20, 60, 80: fluorescent tubes beating with the frame rate make consecutive frames
    alternate in brightness; normalised against the floor a pale patch swings ~3x that, and every other
    frame fell between two colours and read nothing. The patch tracker needs two colour frames in a row,
    so office 1 was never entered, the hidden tape counted as a lost line and the searches began. Deep on
    a patch (covered), a frame that names nothing is read again as its mean with the frame before."""
    from perception.calibrated import CalibratedClassifier
    from perception.calibration import calibrate_lap

    frames, offices, raw, floor, tape = _flicker_lap(flicker_patches=0)  # calibrated under a steady light
    classifier = CalibratedClassifier(calibrate_lap(frames, offices, 0).model, track=False)
    single = CalibratedClassifier(calibrate_lap(frames, offices, 0).model, track=False)
    read, alone = [], []
    for k in range(20):
        rgb = raw["orange"] * (1.0 + (0.05 if k % 2 else -0.05))  # the tubes' beat, +-5% frame to frame
        read.append(classifier.classify(rgb, on_patch=True, covered=True))
        alone.append(single.classify(rgb, on_patch=True, covered=False))  # at the patch's edge: frames alone
    assert alone.count("nothing") >= 8  # the case: every other frame, read alone, names nothing ...
    assert read[1:] == ["orange"] * 19  # ... and the pair names the patch
    assert "yellow" not in read + alone



def test_a_blue_just_off_the_floor_is_read_where_the_patch_covers_the_band() -> None:
    """Random lab 69 (its calibration lap, tests/fixtures/random_lab_69_calibration.yaml): its blue is 10.5
    RGB units from the floor, the envelope's least. The patch detector saw offices 8 and 9's patches over the
    whole band, but the reading, about (121, 130, 138.5) on a tracked floor of (119.3, 127.3, 128.9), was
    explained by floor and tape about as well as by blue, so it named nothing: the patch was never entered,
    the hidden tape counted as a lost line and the run timed out. Where the detector sees the band covered,
    neither floor nor tape is in it, so they are no explanation; at a patch's edge they still are, and the
    floor itself still reads nothing."""
    from missions.calibration_file import load_calibration
    from perception.calibrated import CalibratedClassifier

    model = load_calibration(Path(__file__).parent / "fixtures" / "random_lab_69_calibration.yaml").to_model()

    def read(rgb: list[float], covered: bool) -> str:
        classifier = CalibratedClassifier(model, track=False)
        classifier.background.floor = np.array([119.28, 127.26, 128.93])  # as followed on the run
        classifier.background.line = np.array([48.89, 54.31, 55.57])
        return classifier.classify(np.array(rgb), on_patch=True, covered=covered)

    for blue in ([121.16, 130.03, 138.53], [121.3, 129.97, 138.72]):  # two frames on office 8's patch
        assert read(blue, covered=True) == "blue"
        assert read(blue, covered=False) == "nothing"
    assert read([119.28, 127.26, 128.93], covered=True) == "nothing"


def _patch_frames(presence_in_gap: float, gap: int) -> tuple[np.ndarray, list[float], list[bool]]:
    """Normalised readings of floor, a pale patch (the detector dropping it for ``gap`` frames midway), floor."""
    from perception.normalise import presence

    floor, pale = np.array([1.0, 1.0, 1.0]), np.array([1.0, 1.0, 1.12])  # blue just off the floor
    assert 0.06 < float(presence(pale)) < 0.10  # below the threshold a reading alone counts as a patch at
    gap_reading = floor + (pale - floor) * presence_in_gap
    y = [floor] * 10 + [pale] * 12 + [gap_reading] * gap + [pale] * 12 + [floor] * 10
    detected = [False] * 10 + [True] * 12 + [False] * gap + [True] * 12 + [False] * 10
    return np.array(y), [0.05 * i for i in range(len(y))], detected


def test_a_flicker_dropout_inside_a_pale_patch_does_not_split_it_for_the_fit() -> None:
    """Random lab 69 (its blue 10.5 RGB units from the floor) with the gyro's heading: the lab's mains flicker
    hid office 4's blue from the patch detector for 4 frames running, twice, while the band still read the
    patch. The fit found three patches there, the lap's labels no longer fitted the map ("the lap does
    not match the map"), and the lab could not be calibrated. A dropout of up to MAX_DROPOUT_FRAMES whose
    readings stay as far from grey as the patch is bridged; one that reads floor is not."""
    from perception.calibration import MAX_DROPOUT_FRAMES, find_episodes

    y, times, detected = _patch_frames(1.0, 4)
    assert [(e.start, e.end) for e in find_episodes(y, times, detected)] == [(10, 38)]
    y, times, detected = _patch_frames(0.0, 4)  # floor between two patches
    assert len(find_episodes(y, times, detected)) == 2
    y, times, detected = _patch_frames(1.0, MAX_DROPOUT_FRAMES + 1)
    assert len(find_episodes(y, times, detected)) == 2


def random_lab_lap(lab: int):
    """Random lab ``lab``'s calibration lap as benchmarks/random_labs.py drives it: (mission, frames, lap)."""
    from missions.backends import open_backend
    from missions.commands import calibrate as cal

    data = yaml.safe_load(MISSION.read_text())
    data["sim"]["randomize"] = {"seed": lab}
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), f"random lab {lab}", base_path=MISSION,
                                calibration_required=False)
    frames, lap = cal.drive_lap(mission, open_backend(mission, name="sim", seed=lab + 5000))
    return mission, frames, lap


@pytest.mark.parametrize("hold", [0, 1], ids=["without-the-hold", "held"])
def test_random_lab_69s_lap_counts_its_flickering_blue_once_and_calibrates(tmp_path: Path, monkeypatch, hold) -> None:
    """The whole lap of random lab 69: its tracker split office 4's patch (flicker), so it met its 13th
    episode two offices early and ended there, 11 offices round. The lap counts patches as the fit
    does, drives on to the first office again, labels all 13 as the map and the truth do, and measures
    the spacing from each of the fit's patches (the first tracker episode in it). Since the detector holds
    a pale patch through a flicker frame (perception/patches.py HOLD_FRAMES) the tracker no longer splits
    it; without the hold, the lap's own count still carries it."""
    from missions.commands import calibrate as cal
    from perception import patches

    monkeypatch.setattr(patches, "HOLD_FRAMES", hold)
    mission, frames, lap = random_lab_lap(69)
    split = [d["episode"] for _, kind, d in lap.state.events if kind == "patch_detected"]
    assert len(split) > 13 if hold == 0 else len(split) == 13  # the tracker's episodes: office 4 more than once, or once
    result = cal.save(mission, cal.fit(mission, frames), {"kind": "sim", "mission": "random lab 69", "seed": 5069, "lighting": "random"},
                      tmp_path / "c.yaml", lap=lap)
    assert result.calibration.accuracy["labels_match_truth"] == "13/13"
    spacing = result.data["spacing_m"]
    assert len(spacing) == 12 and all(0.5 < s < 4.0 for s in spacing)


def test_random_lab_900509s_calibration_lap_crosses_its_pale_blue_under_flicker(tmp_path: Path) -> None:
    """Held-out random lab 900509 (blue 10 RGB units from the floor, fluorescent flicker): on the blue the
    detector's departure fell below DEPART every other frame, one such frame ended the patch, and with the
    whole view on it the patch could not be entered again: the tape stayed hidden, the lap lost the line for
    4 s and failed. Held through one frame (HOLD_FRAMES), the lap crosses it and matches the map."""
    from missions.commands import calibrate as cal

    mission, frames, lap = random_lab_lap(900509)
    assert not any(kind == "line_lost" for _, kind, _ in lap.state.events)
    result = cal.save(mission, cal.fit(mission, frames), {"kind": "sim", "mission": "random lab 900509", "seed": 905509,
                                                          "lighting": "random"}, tmp_path / "c.yaml", lap=lap)
    assert result.calibration.accuracy["labels_match_truth"] == "13/13"
