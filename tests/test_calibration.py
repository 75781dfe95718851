"""Colour calibration from one lap: `mission calibrate`, the calibrated classifier, adaptation and fit."""

from __future__ import annotations

import contextlib
import copy
import io
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.commands import calibrate as cal
from missions.commands.cli import mission_main
from missions.compiler import compile_mission
from missions.loader import LoadedMission, load_mission
from missions.runner import run_mission
from missions.testing import deep_merge
from perception.calibrated import ColourDecider
from perception.calibration import (
    LapFrame,
    LapMismatch,
    calibrate_lap,
    double_checks,
    smoothed,
)
from perception.colour import NOTHING
from perception.normalise import STEP_FRAMES, Background, normalise

ROOT = Path(__file__).resolve().parents[1]
MAP = ["green", "orange", "blue", "yellow"]
#: A small loop with four offices, the lab's camera, controller and (washed-out) palette.
SMALL = {
    "map": {"offices": MAP, "start_before": 0},
    "targets": [2],
    "perception": {"line": {"max_chroma": 40}},
    "stop_when": {"time_s": 90},
    "sim": {"world": {"kind": "generated", "width_m": 2.4, "height_m": 1.4, "corner_radius_m": 0.4,
                      "patch_length_m": 0.3},
            "camera": {"vignetting": 0.3}, "lighting": {"preset": "fluorescent"}},
}


def small_mission(folder: Path, name: str = "small.yaml", **overrides: object) -> Path:
    """Write the small mission (calibrated colours from calibration/<name>) into ``folder``."""
    data = deep_merge(yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text()), copy.deepcopy(SMALL))
    data["sim"]["lighting"] = copy.deepcopy(SMALL["sim"]["lighting"])  # not merged with the lab's changes
    data["colours"] = {"method": "calibrated", "file": f"calibration/{name}"}
    data["localization"]["measurement_model"] = "calibration"
    data = deep_merge(data, overrides)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def calibrate_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = mission_main(["calibrate", *args])
    return code, out.getvalue(), err.getvalue()


def simulate(mission: LoadedMission, seed: int = 1):
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    return run_mission(compile_mission(mission), SimBackend(world, mission.spec.sim, seed=seed)).summary()


@pytest.fixture(scope="module")
def lap(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """`mission calibrate small.yaml --sim` under fluorescent light: (the mission, what it printed)."""
    folder = tmp_path_factory.mktemp("calibrated")
    mission = small_mission(folder)
    code, out, err = calibrate_cli(str(mission), "--sim", "--seed", "3")
    assert code == 0, err
    return mission, out


# ------------------------------------------------------------------ the command


def test_calibrate_writes_the_file_the_mission_references_with_date_source_and_accuracy(lap) -> None:
    mission, out = lap
    file = mission.parent / "calibration" / "small.yaml"
    text = file.read_text()
    data = yaml.safe_load(text)
    assert text.startswith(f"# Colour calibration for {mission}, written by `mission calibrate` on {data['created']}")
    assert data["source"] == {"kind": "sim", "mission": str(mission), "seed": 3, "lighting": "fluorescent"}
    assert data["accuracy"]["labels_match_truth"] == "5/5"  # a lap: offices 0-3 and office 0 again
    assert data["accuracy"]["double_checks_right"] == 1.0
    assert [p["office"] for p in data["lap"]["patches"]] == [0, 1, 2, 3, 0]
    assert "the lap matches the map" in out and f"wrote {file}" in out
    for colour, row in data["measurement_model"].items():
        assert sum(row.values()) == pytest.approx(1.0, abs=1e-9)
        assert min(row.values()) > 0.0  # smoothed: no reading is ever impossible
        assert max(row, key=row.get) == colour
    loaded = load_mission(mission)  # and the mission now loads with it
    assert loaded.spec.localization.measurement_model == data["measurement_model"]


@pytest.mark.parametrize("light", [{"preset": "night"}, {"preset": "sunny", "changes": [
    {"at_s": 2, "preset": "cloudy", "ramp_s": 5}, {"at_s": 8, "preset": "night"}]}], ids=["night", "drift"])
def test_calibrated_under_one_light_the_mission_delivers_under_another(lap, light) -> None:
    mission_file, _ = lap
    data = yaml.safe_load(mission_file.read_text())
    data["sim"]["lighting"] = light
    other = mission_file.parent / "other_light.yaml"
    other.write_text(yaml.safe_dump(data, sort_keys=False).replace("calibration/other_light.yaml", "x"))
    summary = simulate(load_mission(other), seed=4)
    assert summary["outcome"] == "completed" and summary["delivered"] == [2]
    assert summary["false_deliveries"] == [] and summary["missed_targets"] == []
    fit = summary["calibration_fit"]
    assert fit["fits"] is True and fit["message"] == "readings fit the calibration"
    assert fit["floor_change"][1] < 0.75  # the floor got darker and the classifier followed it


def test_the_run_summary_says_when_readings_stop_fitting_the_calibration(lap) -> None:
    mission_file, _ = lap
    data = yaml.safe_load(mission_file.read_text())
    data["sim"]["palette"]["orange"] = [150, 110, 170]  # the orange patches were replaced by purple ones
    data["stop_when"]["time_s"] = 30.0
    changed = mission_file.parent / "repainted.yaml"
    changed.write_text(yaml.safe_dump(data, sort_keys=False))
    summary = simulate(load_mission(changed), seed=2)
    fit = summary["calibration_fit"]
    assert fit["fits"] is False and fit["first_unfit_s"] is not None
    assert "stopped fitting the calibration" in fit["message"] and "mission calibrate" in fit["message"]
    assert summary["false_deliveries"] == []


def record_lap_video(mission: LoadedMission, path: Path, seed: int = 5) -> None:
    """Drive a simulated lap and keep every new frame in a video file, as a robot recording would."""
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 20.0, (320, 240))  # a smaller recording
    seen = [-1]

    def keep(state, _t):
        if state.frame is not None and state.frame.seq != seen[0]:
            seen[0] = state.frame.seq
            small = cv2.resize(state.frame.image, (320, 240), interpolation=cv2.INTER_AREA)
            writer.write(cv2.cvtColor(small, cv2.COLOR_RGB2BGR))

    import dataclasses

    from behaviours.state import PatchTracker
    from missions.compiler import new_state

    state = dataclasses.replace(new_state(mission), targets=())
    state.tracker = PatchTracker(enter_frames=2, clear_frames=3)
    result = run_mission(cal.lap_tree(mission), SimBackend(world, mission.spec.sim, seed=seed), state=state,
                         on_tick=keep)
    writer.release()
    assert result.outcome == "completed", result.reason


@pytest.fixture(scope="module")
def video(lap, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("video") / "lap.avi"
    record_lap_video(load_mission(lap[0]), path)
    return path


def test_a_recorded_video_of_a_lap_calibrates_like_the_lap_itself(lap, video, tmp_path: Path) -> None:
    mission_file, _ = lap
    out = tmp_path / "from_video.yaml"
    code, printed, err = calibrate_cli(str(mission_file), "--from", str(video), "--out", str(out))
    assert code == 0, err
    from_video, from_lap = yaml.safe_load(out.read_text()), yaml.safe_load(
        (mission_file.parent / "calibration" / "small.yaml").read_text())
    assert from_video["source"] == {"kind": "recording", "mission": str(mission_file), "path": str(video)}
    assert from_video["accuracy"]["labels_match_truth"] is None  # a video has no ground truth
    for colour in MAP:  # JPEG compression and another drive, same colours
        assert np.allclose(from_video["classes"][colour]["mean"], from_lap["classes"][colour]["mean"], atol=0.06)
    assert "to use it, set in the mission" in printed  # the mission references another file


def test_a_lap_that_does_not_match_the_map_is_refused_naming_the_patch(lap, video, tmp_path: Path) -> None:
    other = small_mission(tmp_path, "swapped.yaml", map={"offices": ["green", "blue", "orange", "yellow"]})
    code, printed, err = calibrate_cli(str(other), "--from", str(video))
    assert code == 1 and printed == ""
    assert "the lap does not match the map" in err and "office 1" in err and "Traceback" not in err
    assert not (tmp_path / "calibration" / "swapped.yaml").exists()


def test_a_run_log_with_camera_frames_is_a_recording_too(lap, tmp_path: Path) -> None:
    """A lap recorded by run-mission (frames logged at the tick rate) calibrates the mission."""
    import json
    import subprocess
    import sys

    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())  # hand-measured colours, neutral light
    data = deep_merge(data, {k: v for k, v in copy.deepcopy(SMALL).items() if k != "sim"})
    data["sim"]["world"] = SMALL["sim"]["world"]
    data["sim"]["lighting"] = {"preset": "neutral"}
    data["localization"]["deliver_confidence"] = 1.0  # never delivers: no turns in the recording
    data["stop_when"] = {"all_delivered": False, "laps": 1.3, "time_s": 60}
    data["log"] = {"frames_hz": 20, "frame_width": 320}
    recorded = tmp_path / "record.yaml"
    recorded.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = subprocess.run([sys.executable, "-m", "missions.commands.cli", str(recorded), "--sim", "--seed", "2", "--json",
                           "--quiet", "--log", str(tmp_path / "runs")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    log = json.loads(proc.stdout)["log"]
    out = tmp_path / "from_log.yaml"
    code, printed, err = calibrate_cli(str(lap[0]), "--from", log, "--out", str(out))
    assert code == 0, err
    data = yaml.safe_load(out.read_text())
    assert [p["office"] for p in data["lap"]["patches"]][:5] == [0, 1, 2, 3, 0]
    assert data["source"]["path"] == log


def test_bad_usage_and_missing_recordings_are_clean_errors(lap, tmp_path: Path) -> None:
    code, _, err = calibrate_cli(str(lap[0]), "--from", str(tmp_path / "nothing.avi"))
    assert code == 1 and "no such file or folder" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as usage:
        calibrate_cli(str(lap[0]), "--seed", "x")
    assert usage.value.code == 2


def test_the_calibrated_lab_round_delivers_at_night_and_localizes_within_four_offices() -> None:
    """The 12-office lab map, calibrated under fluorescent light (the shipped file), run at night."""
    path = ROOT / "missions" / "lab_calibrated.yaml"
    data = yaml.safe_load(path.read_text())
    data["sim"]["lighting"] = {"preset": "night"}
    from missions.loader import load_mission_text

    summary = simulate(load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{path} (night)", base_path=path), 3)
    assert summary["outcome"] == "completed" and summary["delivered"] == [4, 6, 8]
    assert [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8] and summary["false_deliveries"] == []
    assert summary["offices_to_localize"] <= 4
    assert summary["calibration_fit"]["fits"] is True


# --------------------------------------------------------------- pure fitting


FLOOR, TAPE = np.array([180.0, 172.0, 160.0]), np.array([70.0, 68.0, 66.0])
TRUE = {"green": [0.6, 0.95, 0.65], "orange": [1.35, 0.65, 0.33], "blue": [0.5, 0.72, 1.1], "yellow": [1.2, 1.2, 0.65]}


def synthetic_lap(order: list[str], gain: float = 1.0, frames_per_patch: int = 30, gap: int = 40) -> list[LapFrame]:
    """Frames of a lap past ``order``'s patches: floor-and-tape readings between, edges at both ends."""
    rng = np.random.default_rng(0)
    floor, tape = FLOOR * gain, TAPE * gain
    background = 0.7 * floor + 0.3 * tape
    frames, t = [], 0.0
    for colour in [*order, None]:
        for _ in range(gap):
            frames.append(LapFrame(t, background + rng.normal(0, 0.3, 3), floor, tape))
            t += 0.05
        if colour is None:
            break
        patch = np.array(TRUE[colour]) * (floor - tape) + tape
        for k in range(frames_per_patch):
            a = min(1.0, (k + 1) / 4, (frames_per_patch - k) / 4)  # entering and leaving the band
            frames.append(LapFrame(t, a * patch + (1 - a) * background + rng.normal(0, 0.3, 3), floor, tape))
            t += 0.05
    return frames


def test_labels_come_from_the_map_order_and_the_model_from_the_patches() -> None:
    offices = ["green", "orange", "green", "yellow", "blue"]
    calibration = calibrate_lap(synthetic_lap([*offices, "green"], gain=0.6), offices, 0)
    assert [(e.office, e.label) for e in calibration.episodes] == [(i % 5, offices[i % 5]) for i in range(6)]
    for colour, model in calibration.model.classes.items():
        assert np.allclose(model.mean, TRUE[colour], atol=0.02)
    assert calibration.detection["wrong_colour_frames"] == 0  # edges never read as another colour
    assert calibration.detection["background_read_as_colour"] == 0


def test_a_lap_starting_elsewhere_is_matched_and_noted() -> None:
    offices = ["green", "orange", "blue", "yellow"]
    calibration = calibrate_lap(synthetic_lap(["blue", "yellow", "green", "orange", "blue"]), offices, 0)
    assert calibration.first_office == 2
    assert calibration.notes == ["the lap's first patch matched office 2, not map.start_before (0)"]


def test_a_lap_that_does_not_fit_the_map_names_each_patch_that_does_not() -> None:
    offices = ["green", "orange", "green", "yellow", "blue"]
    with pytest.raises(LapMismatch) as info:
        calibrate_lap(synthetic_lap(["green", "orange", "blue", "yellow", "green", "green"]), offices, 0)
    assert any("patch 3" in p and "office 2" in p for p in info.value.problems)
    with pytest.raises(LapMismatch, match="saw 3 patches on the lap but the map has 5 offices"):
        calibrate_lap(synthetic_lap(["green", "orange", "green"]), offices, 0)


def test_the_measurement_model_is_the_confusion_matrix_plus_one_never_zero() -> None:
    counts = {"green": {"green": 8, "blue": 0, NOTHING: 1}, "blue": {"green": 2, "blue": 7, NOTHING: 0}}
    table = smoothed(counts, ["green", "blue"])
    assert table["green"] == pytest.approx({"green": 0.75, "blue": 1 / 12, NOTHING: 1 / 6}, abs=1e-6)
    assert table["blue"] == pytest.approx({"green": 0.25, "blue": 2 / 3, NOTHING: 1 / 12}, abs=1e-6)
    assert all(sum(row.values()) == 1.0 for row in table.values())  # exactly, as mission files require


def test_double_checks_are_taken_after_entry_like_the_runner_does() -> None:
    g, n, b = "green", NOTHING, "blue"
    # entry after two equal colours; then blocks of three frames, majority each
    assert double_checks([n, g, b, g, g, g, g, b, b, b, g, n], readings=3, enter_frames=2) == [g, b]
    assert double_checks([n, g, n, g, n], readings=3, enter_frames=2) == [NOTHING]  # never entered


# ------------------------------------------------------------ the classifier


@pytest.fixture(scope="module")
def decider() -> ColourDecider:
    offices = ["green", "orange", "green", "yellow", "blue"]
    return ColourDecider(calibrate_lap(synthetic_lap([*offices, "green"]), offices, 0).model)


@settings(max_examples=300, deadline=None)
@given(colour=st.sampled_from(sorted(TRUE)), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0),
       noise=st.tuples(*[st.floats(-0.03, 0.03)] * 3))
def test_an_edge_mixture_is_its_own_colour_or_nothing_never_another(decider, colour, a, b, noise) -> None:
    """Straddling an edge the band mixes the patch with floor and tape: never a confident wrong colour."""
    patch, floor, tape = np.array(TRUE[colour]), np.ones(3), np.zeros(3)
    mix = a * patch + (1 - a) * (b * floor + (1 - b) * tape) + np.array(noise)
    assert decider.decide(mix).colour in (colour, NOTHING)


def test_pure_colours_are_read_and_floor_tape_and_unknown_colours_are_nothing(decider) -> None:
    for colour, y in TRUE.items():
        assert decider.decide(np.array(y)).colour == colour
        assert decider.decide(np.array(y) * 0.92).colour == colour  # a flicker-darkened frame
    for y in ([1, 1, 1], [0, 0, 0], [0.7, 0.7, 0.7], [1.3, 1.3, 1.3], [1.0, 0.4, 1.2], [0.2, 0.9, 1.4]):
        assert decider.decide(np.array(y, dtype=float)).colour == NOTHING


@settings(max_examples=100, deadline=None)
@given(gain=st.tuples(*[st.floats(0.3, 1.6)] * 3), offset=st.tuples(*[st.floats(0.0, 30.0)] * 3),
       colour=st.sampled_from(sorted(TRUE)))
def test_light_level_cast_and_glare_drop_out_of_the_normalised_reading(gain, offset, colour) -> None:
    g, o = np.array(gain), np.array(offset)
    patch = np.array(TRUE[colour]) * (FLOOR - TAPE) + TAPE
    lit = normalise(g * patch + o, g * FLOOR + o, g * TAPE + o)
    assert np.allclose(lit, TRUE[colour], atol=1e-9)


# ------------------------------------------------------------- following the light


def frame(floor: np.ndarray, tape: np.ndarray, patch_rows: int = 0, patch: np.ndarray | None = None) -> np.ndarray:
    """640x480: floor with a 160-px tape down the middle; the top ``patch_rows`` rows a patch."""
    image = np.empty((480, 640, 3), np.uint8)
    image[:] = np.clip(floor, 0, 255).astype(np.uint8)
    image[:, 240:400] = np.clip(tape, 0, 255).astype(np.uint8)
    if patch_rows:
        image[:patch_rows] = np.clip(patch, 0, 255).astype(np.uint8)
    return image


@pytest.fixture
def tracker():
    from perception.config import Band, ColourReading, LineDetector
    from perception.line import LineObservation

    colour, line = ColourReading(band=Band(rows=[0.35, 0.65])), LineDetector(band=Band(rows=[0.8, 1.0]))
    seen = LineObservation(True, 320.0, 100.0, 160.0)
    bg = Background(FLOOR, TAPE, 0.05)
    return bg, (lambda image: bg.observe(image, colour, line, seen))


def test_a_patch_edge_sweeping_through_the_band_does_not_move_the_floor(tracker) -> None:
    bg, observe = tracker
    observe(frame(FLOOR, TAPE))
    blue = np.array(TRUE["blue"]) * (FLOOR - TAPE) + TAPE
    for rows in range(170, 320, 10):  # the patch comes into view from the top
        observe(frame(FLOOR, TAPE, rows, blue))
    assert np.allclose(bg.floor, FLOOR, rtol=0.01) and np.allclose(bg.line, TAPE, rtol=0.02)


def test_a_light_step_is_followed_once_it_has_lasted(tracker) -> None:
    bg, observe = tracker
    observe(frame(FLOOR, TAPE))
    dim = np.array([0.5, 0.45, 0.4])  # lamps only: darker and warmer
    for _ in range(STEP_FRAMES - 1):
        observe(frame(FLOOR * dim, TAPE * dim))
    assert np.allclose(bg.floor, FLOOR, rtol=0.01)  # not yet: it could be a patch edge
    for _ in range(STEP_FRAMES + 20):
        observe(frame(FLOOR * dim, TAPE * dim))
    assert np.allclose(bg.floor, FLOOR * dim, rtol=0.02) and np.allclose(bg.line, TAPE * dim, rtol=0.05)
    assert bg.steps >= 1


def test_a_light_step_under_flickering_tubes_is_followed(tracker) -> None:
    """Fluorescent tubes: frames alternate 6% brighter and darker. The step's frames then never agreed
    to within 3%, so the floor stayed at the light before the step for good (lab_calibrated.yaml with a
    0.64 step: office 4 met 5 s later read as nothing, delivered a lap late). No trend between the
    two halves of the frames is what tells a step from a patch edge sweeping through."""
    bg, observe = tracker
    observe(frame(FLOOR, TAPE))
    dim = np.array([0.64, 0.65, 0.66])
    for k in range(2 * STEP_FRAMES):
        flicker = 1.06 if k % 2 else 0.94
        observe(frame(FLOOR * dim * flicker, TAPE * dim * flicker))
    assert np.allclose(bg.floor, FLOOR * dim, rtol=0.03) and bg.steps >= 1


def test_a_patch_edge_sweeping_through_under_flicker_does_not_move_the_floor(tracker) -> None:
    """The control: with flicker on top, the patch edge (a trend) is still no step."""
    bg, observe = tracker
    observe(frame(FLOOR, TAPE))
    blue = np.array(TRUE["blue"]) * (FLOOR - TAPE) + TAPE
    for k, rows in enumerate(range(170, 320, 10)):
        flicker = 1.06 if k % 2 else 0.94
        observe(frame(FLOOR * flicker, TAPE * flicker, rows, blue * flicker))
    assert np.allclose(bg.floor, FLOOR, rtol=0.07)
