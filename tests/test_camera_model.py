"""One camera of truth (robot.camera: optics and mount, or a preset), line following in floor metres
through it, and the Raspberry Pi camera pipeline that keeps the lens's whole field of view."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from behaviours.config import LineFollowing
from behaviours.motion import FollowLine
from hal.camera_model import CameraModel, focal_px, vfov_deg
from hal.config import CameraDevice, RobotSpec
from hal.errors import CameraError
from hal.real.capture import (
    Capture,
    imx219_field,
    libcamera_pipeline,
    libcamera_request,
    libcamera_test_command,
)
from hal.real.diagnose import _check_field_of_view
from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission, load_mission_text
from missions.runner import run_mission
from perception.colour import read_floor
from perception.config import Band, ColourReading

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"


def lab_with(tmp_path: Path, camera: dict, name: str = "lab.yaml") -> Path:
    data = yaml.safe_load(LAB.read_text())
    data["robot"]["camera"] = {**data["robot"]["camera"], **camera}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ------------------------------------------------------------ declared once


def test_presets_fill_in_what_is_not_given_and_explicit_keys_win() -> None:
    pi = CameraDevice(preset="picam-v2", mount={"pitch_deg": 60})
    assert pi.hfov_deg == 62.2 and (pi.mount.x_m, pi.mount.z_m, pi.mount.pitch_deg) == (0.13, 0.09, 60.0)
    course = CameraDevice(preset="course-sim")
    assert course.hfov_deg == 86.0 and course.mount.pitch_deg == 90.0
    assert CameraDevice(preset="picam-v2", hfov_deg=60.0).hfov_deg == 60.0
    assert vfov_deg(640, 480, 62.2) == pytest.approx(48.8, abs=0.2)  # the 4:3 full field: the sensor's 48.8


@pytest.mark.parametrize("preset", [["lol", "lol"], {"name": "picam-v2"}, 3])
def test_a_preset_that_is_not_a_name_is_a_located_error_not_a_traceback(preset: object) -> None:
    """The mission fuzzer's find: a list for robot.camera.preset reached the preset table's lookup
    (``list in dict``: TypeError, a traceback) before the field's validation could say what it wants."""
    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    data["robot"]["camera"]["preset"] = preset
    text = yaml.safe_dump(data, sort_keys=False)
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "lab.yaml", base_path=ROOT / "missions" / "lab.yaml")
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.strip().startswith("preset:"))
    message = str(info.value)
    where = re.match(r"lab\.yaml:(\d+):\d+: robot\.camera\.preset: ", message)
    assert where and int(where.group(1)) in (line, line + 1), message  # the key's line, or its value's below it
    assert "picam-v2" in message and "course-sim" in message  # what would have been accepted


def test_the_simulator_renders_the_robot_camera(tmp_path: Path) -> None:
    mission = load_mission(lab_with(tmp_path, {"preset": "picam-v2", "mount": {"pitch_deg": 70}}))
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    sim = SimBackend(world, mission.spec.sim)  # the sim section alone: the camera came with it
    assert sim.camera.f == pytest.approx(focal_px(640, 62.2))
    assert sim.camera.pitch_deg == 70.0 and sim.camera.x_m == 0.13


@pytest.mark.parametrize("key, moved", [("hfov_deg", "robot.camera.hfov_deg"), ("pitch_deg", "robot.camera.mount.pitch_deg")])
def test_camera_keys_under_sim_camera_are_a_located_error(tmp_path: Path, key: str, moved: str) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["sim"]["camera"] = {"vignetting": 0.1, key: 62.2}
    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(MissionError) as err:
        load_mission(path)
    text = str(err.value)
    assert f"sim.camera.{key}" in text and moved in text and re.search(r"old\.yaml:\d+:\d+", text)


def test_the_shipped_missions_declare_no_camera_under_sim() -> None:
    for path in sorted((ROOT / "missions").glob("*.yaml")):
        camera = (yaml.safe_load(path.read_text()).get("sim") or {}).get("camera") or {}
        assert set(camera) <= {"vignetting"}, path.name


# ------------------------------------------------------------ metres on the floor


def follower(camera: CameraModel) -> FollowLine:
    cfg = LineFollowing.model_validate({"error": "m", "controller": {"kind": "p", "kp": 30.0}, "cruise_speed": 0.18})
    return FollowLine("follow", cfg, camera, Band(rows=[0.8, 1.0]))


def line_error(node: FollowLine, u: float) -> tuple[float, float]:
    """The follower's (error, full scale) for the line at column ``u`` of a 640x480 frame."""
    return node._error(u, 640, node._floor(u, 640, 480, node.band))


@pytest.mark.parametrize("hfov, pitch", [(86.0, 90.0), (62.2, 90.0), (62.2, 60.0), (86.0, 60.0)])
def test_the_line_error_is_the_same_floor_offset_whatever_the_lens_and_tilt(hfov: float, pitch: float) -> None:
    camera = CameraModel.from_device(CameraDevice(hfov_deg=hfov, mount={"pitch_deg": pitch}))
    node = follower(camera)
    v = (round(0.8 * 480) + 480 - 1) / 2.0  # the line band's middle row
    ahead, _ = camera.floor_point(camera.cx, v)
    for left in (-0.03, 0.0, 0.012):
        u, _ = camera.robot_to_image(np.array([ahead, left]))
        error, full_scale = line_error(node, float(u))
        assert error == pytest.approx(left, abs=2e-4)
        assert full_scale == 0.084


@pytest.mark.parametrize("hfov, pitch, z", [(86.0, 90.0, 0.09), (62.2, 60.0, 0.09), (62.2, 25.0, 0.2), (100.0, 15.0, 0.15)])
def test_one_pixels_floor_point_is_the_array_projections_bit_for_bit(hfov: float, pitch: float, z: float) -> None:
    """floor_point (Python floats, every tick) and image_to_robot (arrays) give the same bits, NaN above the horizon."""
    camera = CameraModel.from_device(CameraDevice(hfov_deg=hfov, mount={"pitch_deg": pitch, "z_m": z}))
    uv = np.random.default_rng(3).uniform([-50.0, -50.0], [690.0, 530.0], (4000, 2))
    arrays = camera.image_to_robot(uv)
    points = np.array([camera.floor_point(float(u), float(v)) for u, v in uv])
    assert np.array_equal(points, arrays, equal_nan=True)
    if pitch < 40.0:
        assert np.isnan(points).any() and not np.isnan(points).all()  # some pixels see the sky


def test_the_old_pixel_gains_are_the_metre_gains_on_the_course_camera() -> None:
    """lab.yaml's 30.5 rad/s per metre is its old 0.008 rad/s per pixel: 1 px = z/f on the floor there."""
    f = focal_px(640, 86.0)
    assert 0.008 * f / 0.09 == pytest.approx(30.5, abs=0.01)
    camera = CameraModel.from_device(CameraDevice(preset="course-sim"))
    error, _ = line_error(follower(camera), 320.0 - 10.0)
    assert error == pytest.approx((10.0 + camera.cx - 320.0) * 0.09 / f, rel=1e-9)


def test_the_floor_reading_ignores_the_blurred_edges_of_a_tape_that_fills_the_band() -> None:
    """A 62.2 degree lens straight down sees the tape over ~half the band: its blurred edges must
    not darken the floor that the colour classifier balances on."""
    rng = np.random.default_rng(1)
    x = np.arange(640)
    floor, tape = np.array([178.0, 172.0, 160.0]), np.array([70.0, 68.0, 66.0])
    edge = np.clip((np.abs(x - 320) - 150) / 80.0, 0.0, 1.0)[:, None]  # 300 px of tape, 80 px edges
    row = tape + (floor - tape) * edge
    image = np.clip(row[None] + rng.normal(0, 3, (480, 640, 3)), 0, 255).astype(np.uint8)
    reading = ColourReading(band=Band(rows=[0.35, 0.65]))
    tight = read_floor(image, reading, tight=True)
    assert np.abs(tight - floor).max() < 2.5
    assert np.abs(read_floor(image, reading) - floor).max() > 4.0  # the old reading, for contrast


def run_lab(path: Path, seed: int = 1):
    mission = load_mission(path)
    hal = open_backend(mission, name="sim", seed=seed)
    result = run_mission(compile_mission(mission), hal)
    return result.summary(), result.state


@pytest.mark.parametrize("camera", [
    {"preset": "picam-v2"},  # 62.2 degrees straight down: the report of issue 11 (searches, then a failure)
    {"preset": "course-sim", "mount": {"pitch_deg": 60}},
], ids=["picam-v2-straight-down", "course-sim-60deg"])
def test_lab_delivers_with_either_lens_and_tilt_without_losing_the_line(tmp_path: Path, camera: dict) -> None:
    summary, state = run_lab(lab_with(tmp_path, camera))
    assert summary["outcome"] == "completed", summary["reason"]
    assert [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8]
    assert summary["false_deliveries"] == []
    assert not [kind for _, kind, _ in state.events if kind in ("line_lost", "search_started")]


# ------------------------------------------------------------ the real camera pipeline


def test_the_pipeline_asks_for_the_full_field_mode_and_scales_down() -> None:
    pipeline = libcamera_pipeline(640, 480, 30)
    assert libcamera_request(pipeline) == (1640, 1232)
    assert "videoscale ! video/x-raw,width=640,height=480" in pipeline and "crop" not in pipeline
    hfov, vfov, mode = imx219_field((1640, 1232))
    assert (hfov, vfov) == pytest.approx((62.2, 48.8)) and "full-field" in mode
    hfov, vfov, mode = imx219_field((640, 480))  # what asking for 640x480 gets: the centre crop
    assert hfov == pytest.approx(26.5, abs=0.5) and vfov == pytest.approx(20.0, abs=0.5)


def test_source_libcamera_is_the_full_field_pipeline_of_the_mission_camera() -> None:
    capture = Capture("libcamera", width=320, height=240, fps=15)
    assert capture.source.kind == "gstreamer"
    assert capture.source.value == libcamera_pipeline(320, 240, 15)
    assert libcamera_request(str(capture.source.value)) == (1640, 1232)


def test_readme_tests_the_camera_with_the_missions_own_caps() -> None:
    readme = (ROOT / "README.md").read_text()
    assert libcamera_test_command(640, 480, 30) in readme
    caps = libcamera_test_command(640, 480, 30).split("libcamerasrc ! ", 1)[1].split(" ! videoconvert")[0]
    assert caps in libcamera_pipeline(640, 480, 30)


class Report:
    def __init__(self) -> None:
        self.results: list[tuple[str, str, str, str]] = []

    def add(self, status: str, check: str, detail: str, fix: str = "") -> bool:
        self.results.append((status, check, detail, fix))
        return status != "FAIL"


def test_doctor_reports_the_field_of_view_and_fails_a_cropping_pipeline() -> None:
    robot = RobotSpec(camera=CameraDevice(preset="picam-v2"))
    report = Report()
    _check_field_of_view(report, robot, "libcamera")
    (status, check, detail, _), = report.results
    assert status == "ok" and check == "field of view" and "62.2 x 48.8" in detail and "1640x1232" in detail
    report = Report()
    _check_field_of_view(report, robot, "libcamerasrc ! video/x-raw,width=640,height=480 ! videoconvert ! appsink")
    (status, _, detail, fix), = report.results
    assert status == "FAIL" and "2x centre crop" in detail and "26.5 x 20.0" in detail and "1640x1232" in fix


def test_a_bad_sensor_mode_is_refused() -> None:
    with pytest.raises(ValueError):
        CameraDevice(sensor_mode="full")
    assert CameraDevice(sensor_mode="1640:1232").sensor_mode == "1640:1232"
    with pytest.raises(CameraError):
        Capture("no-such-camera-source")


# ------------------------------------------------------------ a delivery turn on a patch


def _drive(rig, linear: float, angular: float, seconds: float) -> list[float]:
    """Command, perceive, advance for ``seconds``; the patch detector's band share of each frame."""
    end, shares = rig.hal.now() + seconds, []
    while rig.hal.now() < end - 1e-9:
        rig.hal.command(linear, angular)
        rig.perceive.tick_once()
        shares.append(rig.perceive.patch.band_share)
        rig.hal.advance(rig.period)
    return shares


@pytest.mark.parametrize("pitch", [80.0, 90.0])
def test_a_delivery_turn_that_swings_the_camera_off_the_patch_does_not_end_it(pitch: float) -> None:
    """course-sim at 80-90 degrees sees a small floor area: a delivery turn made just inside a patch can
    show the colour band floor with tape for a frame, and then the patch again. The band is still on
    that patch; it used to count as a light step (a patch is entered only with floor in view), so the
    patch ended, the crossing stopped, and the patch's far edge coming into view read as a new patch
    (office 4 read twice: a re-localization and a lap more, 155 s instead of 72 s, seeds 1, 3, 9, 10 at
    80 degrees and 7 at 90). Frames rendered through the real camera at poses of such a turn."""
    from behaviours.registry import build
    from behaviours.state import DeliveryRecord
    from hal.sim.faults import centre_s, point_at
    from missions.testing import SimRig

    rig = SimRig.from_mission(LAB, seed=1, overrides={"robot": {"camera": {"preset": "course-sim",
                                                                             "mount": {"pitch_deg": pitch}}}})
    office = 4
    rig.hal._drive.place(point_at(rig.world, centre_s(rig.world, office) - 1.2))
    follow = build("FollowLine", "follow", rig.context)
    rig.run(follow, seconds=10.0, until=lambda r: r.state.tracker.on_patch)  # followed the line onto the patch
    assert rig.state.tracker.on_patch and rig.state.colour == rig.world.patches[office].colour

    def at(pose: tuple[float, float, float], frames: int = 3) -> None:
        rig.hal._drive.place(pose)
        for _ in range(frames):
            rig.hal.command(0.0, 0.0)
            rig.perceive.tick_once()
            rig.hal.advance(rig.period)

    on_patch = point_at(rig.world, centre_s(rig.world, office) - 0.1)  # the whole view on the patch
    at(on_patch)
    assert rig.perceive.patch.patch
    rig.state.pending = DeliveryRecord(office, 0.99, rig.hal.now(), office)  # the delivery turn
    at(point_at(rig.world, centre_s(rig.world, office) - 0.6))  # the band swung onto floor and tape
    assert rig.perceive.patch.band_share < 0.5
    at(on_patch)  # and back
    rig.state.pending = None
    at(on_patch)
    assert rig.perceive.patch.patch and rig.state.tracker.on_patch
    assert rig.state.colour == rig.world.patches[office].colour


def test_the_benchmark_resolution_runs_set_the_one_camera() -> None:
    """benchmarks/suite/cost.py's resolution() set sim.camera.width, which is refused now (optics live under
    robot.camera); lab.yaml's pixel set-point, unused with error 'm', was checked against a 160 px image."""
    from benchmarks.suite import cost

    result = cost.resolution(160, seconds=0.5)
    assert (result["width"], result["height"]) == (160, 120)
    assert result["failure"] is None and result["sim_s"] == pytest.approx(0.5)


@pytest.mark.parametrize("seed", [7, 15])
def test_lab_floor_after_a_line_search_still_delivers_office_8_on_the_first_lap(tmp_path: Path, seed: int) -> None:
    """picam-v2 straight down (benchmarks/camera_sweep.py). Seed 7: office 7's patch, crossed straight on a
    curve, leaves the robot beside the tape and a line search follows; office 8's reading then stayed at
    0.50, since office 9 is blue too, and office 8 was delivered a lap later (180 s). The drawing's patch
    spacing in the filter (lab_floor.yaml's localization.odometry) tells the two apart. Seed 15: with
    the spacing, the distance driven through a search and a lost line (1.23 m for a 1.12 m gap) re-localized
    and office 8 waited a lap (187 s); a search since the last reading now widens the distance's error."""
    data = yaml.safe_load((ROOT / "missions" / "lab_floor.yaml").read_text())
    data["robot"]["camera"] = {"preset": "picam-v2", "mount": {"pitch_deg": 90}}
    data["sim"]["world"]["image"] = str(ROOT / "missions" / data["sim"]["world"]["image"])
    path = tmp_path / "floor.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    summary, state = run_lab(path, seed=seed)
    assert [kind for _, kind, _ in state.events if kind == "search_started"]  # the situation of the report
    assert summary["outcome"] == "completed" and [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8]
    assert summary["false_deliveries"] == [] and summary["sim_time_s"] < 120, summary["sim_time_s"]
