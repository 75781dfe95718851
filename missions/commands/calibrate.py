"""`mission calibrate`: learn a mission's colours from one lap and write its calibration file.

The lap is driven with the mission's own line following and patch crossing (on the backend
the CLI hands in: the robot, or the simulator with --sim), or read from a recording: a
run-mission log with camera frames, a video file or a folder of images. Labels come from the map (:mod:`perception.calibration`);
the file (:mod:`missions.calibration_file`) records the date, the source and the accuracy.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import cv2
import numpy as np
import py_trees

from behaviours.record_lap import RecordLap
from behaviours.state import PatchTracker
from hal.base import Backend
from hal.image_limits import UNREADABLE, check_video, read_frame_file
from hal.sim.config import Lighting
from localization.odometry import spacing_from_lap
from missions.calibration_file import calibration_data, write_calibration
from missions.compiler import (
    CompiledMission,
    cross_branch,
    new_state,
    node,
    stale_camera_guard,
)
from missions.errors import CalibrationError, MissionError, RunLogError, UsageError
from missions.loader import LoadedMission
from missions.runner import RunResult, run_mission
from perception.calibration import Calibration, LapFrame, LapMismatch, calibrate_lap
from perception.classifiers import LoadedCalibration
from perception.lap import LapReader

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm")
#: The lap gives up after this long when the mission sets no stop_when.time_s.
DEFAULT_LAP_LIMIT_S = 600.0


@dataclass(frozen=True)
class CalibrateResult:
    calibration: Calibration
    path: Path
    data: dict[str, Any]
    referenced: bool  # does the mission already use this file?
    reference: str  # the file as the mission would name it
    replaced: bool = False  # a file was there and has been overwritten
    tracked: bool = False  # ... and git tracks it (a shipped calibration: `git checkout` brings it back)


# ------------------------------------------------------------------------ the lap


def lap_tree(mission: LoadedMission) -> CompiledMission:
    """Record frames while following the line and crossing patches, until the lap is complete."""
    spec = mission.spec
    record = node(mission, "RecordLap", "Record lap", max_time_s=spec.stop_when.time_s or DEFAULT_LAP_LIMIT_S)
    drive = py_trees.composites.Selector("Drive", memory=False, children=[
        stale_camera_guard(mission), cross_branch(mission), node(mission, "FollowLine", "Follow line")])
    root = py_trees.composites.Sequence("Calibration lap", memory=False, children=[record, drive])
    return CompiledMission(mission, root)


def drive_lap(mission: LoadedMission, backend: Backend) -> tuple[list[LapFrame], RunResult]:
    """Drive one lap on ``backend`` (the robot stops at the end whatever happens)."""
    compiled = lap_tree(mission)
    state = dataclasses.replace(new_state(mission), targets=())
    result = run_mission(compiled, backend, state=state)
    record = compiled.root.children[0]
    assert isinstance(record, RecordLap)
    if result.outcome == "interrupted":
        raise KeyboardInterrupt
    if result.outcome != "completed":
        raise CalibrationError(f"the calibration lap failed: {result.reason}")
    return record.reader.frames, result


def read_recording(mission: LoadedMission, path: Path) -> list[LapFrame]:
    """Frames of a recorded lap: a run log (.mcap) with its camera frames, a video file, or a
    folder of images at the camera's rate."""
    spec = mission.spec
    reader = LapReader(spec.perception.line, spec.perception.colour)
    pd = spec.patch_detection
    tracker = PatchTracker(enter_frames=pd.enter_frames, clear_frames=pd.clear_frames)
    images = _logged_frames(path) if path.suffix.lower() == ".mcap" else _images(path, spec.robot.camera.fps)
    for stamp, image in images:
        tracker.observe(reader.read(image, stamp, on_patch=tracker.on_patch))
    if not reader.frames:
        raise CalibrationError(f"{path}: no frame showed the floor and the tape; expected a recording of one lap")
    return reader.frames


def _logged_frames(path: Path) -> Iterator[tuple[float, np.ndarray]]:
    """(time, RGB image) of each camera frame in a run-mission log (`log.frames_hz` of them a second)."""
    from missions.telemetry import channels
    from missions.telemetry.reader import decode_frame, iter_messages

    for _topic, start in iter_messages(path, (channels.RUN_START.topic,)):
        hz, tick = (start.get("log") or {}).get("frames_hz"), start.get("tick_hz")
        if isinstance(hz, (int, float)) and isinstance(tick, (int, float)) and hz < tick:
            raise CalibrationError(f"{path}: the run log holds camera frames at {hz:g} Hz, too few to see every "
                                   f"patch (the robot ticked at {tick:g} Hz); log a lap with "
                                   f"`log: {{frames_hz: {tick:g}}}` in the mission")
        break
    count = 0
    for _topic, frame in iter_messages(path, (channels.CAMERA.topic,)):  # streamed: one frame in memory
        count += 1
        t = frame.get("t")
        if not isinstance(t, (int, float)):
            raise RunLogError(f"{path}: camera frame {frame.get('seq')} has no time 't'")
        yield float(t), decode_frame(frame, path)  # RunLogError above the pixel budget, before decoding
    if count < 2:
        raise CalibrationError(f"{path}: the run log holds {count} camera frames; log a lap with "
                               "`log: {frames_hz: 20}` in the mission (frames at the tick rate)")


def _images(path: Path, fps: float) -> Iterator[tuple[float, np.ndarray]]:
    """(time, RGB image) of each frame of a video file or an image folder."""
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise CalibrationError(f"{path}: no images ({', '.join(IMAGE_SUFFIXES)}) in the folder")
        for i, file in enumerate(files):
            image, problem = read_frame_file(file)
            if image is None:
                raise (CalibrationError if problem == UNREADABLE else UsageError)(f"{file}: {problem}")
            yield i / fps, cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        return
    if not path.is_file():
        raise CalibrationError(f"{path}: no such file or folder; expected a video of one lap or a folder of images")
    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise CalibrationError(f"{path}: OpenCV cannot read this video")
        too_big = check_video(capture.get(cv2.CAP_PROP_FRAME_WIDTH), capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if too_big:  # the stream's header, before a frame is decoded
            raise UsageError(f"{path}: {too_big}")
        rate = capture.get(cv2.CAP_PROP_FPS) or fps
        i = 0
        while True:
            ok, image = capture.read()
            if not ok:
                break
            yield i / rate, cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
            i += 1
        if i == 0:
            raise CalibrationError(f"{path}: the video has no frames OpenCV can decode")
    finally:
        capture.release()


# ------------------------------------------------------------------------ the fit


def fit(mission: LoadedMission, frames: list[LapFrame]) -> Calibration:
    """Learn the colours; a lap that does not match the map is a CalibrationError naming the patches."""
    spec = mission.spec
    try:
        return calibrate_lap(frames, list(mission.colours), mission.start_before,
                             readings=spec.double_check.readings, enter_frames=spec.patch_detection.enter_frames)
    except LapMismatch as exc:
        raise CalibrationError("the lap does not match the map: " + "; ".join(exc.problems)) from None


def default_output(mission: LoadedMission) -> Path:
    """The file the mission references, else calibration/<mission name>.yaml next to it."""
    if isinstance(mission.colour_spec, LoadedCalibration):
        return Path(mission.colour_spec.path)
    return mission.base_dir / "calibration" / f"{mission.path.stem}.yaml"


def save(mission: LoadedMission, cal: Calibration, source: dict[str, Any], out: Path | None = None, *,
         lap: RunResult | None = None) -> CalibrateResult:
    """Write the calibration file (date, source, accuracy) where the mission can find it; with the
    driven ``lap``, also the distance the wheels drove from each patch to the next."""
    path = Path(out) if out is not None else default_output(mission)
    created = time.strftime("%Y-%m-%dT%H:%M:%S")
    data = calibration_data(cal, created=created, source=source, offices=list(mission.colours),
                            spacing_m=lap_spacing(lap, cal, mission.n_offices) if lap else None)
    loaded = mission.colour_spec
    referenced = isinstance(loaded, LoadedCalibration) and Path(loaded.path).resolve() == path.resolve()
    try:
        reference = str(path.resolve().relative_to(mission.base_dir.resolve()))
    except ValueError:
        reference = str(path.resolve())
    replaced, tracked = path.exists(), git_tracked(path)
    try:
        write_calibration(path, data, mission_file=str(mission.path), reference=reference)
    except OSError as exc:
        raise MissionError(f"cannot write the calibration file ({exc.strerror or exc})", where=str(path)) from None
    return CalibrateResult(cal, path, data, referenced, reference, replaced, tracked)


#: A patch the lap's tracker entered belongs to the fit's patch whose frames span its time, give or take this
#: (the event is stamped on the tick, the frame a little earlier).
EPISODE_SLACK_S = 0.2


def lap_spacing(lap: RunResult, cal: Calibration, n_offices: int) -> list[float] | None:
    """The patch spacing the calibration lap drove (localization.odometry.spacing_m: calibration), from
    the odometer where each of the fit's patches began (the first tracker episode within it: flicker can
    split a pale patch's episode); None without odometry or with another number of patches."""
    starts: list[float] = []
    taken: set[int] = set()
    for t, kind, d in lap.state.events:
        if kind != "patch_detected" or "distance_m" not in d:
            continue
        k = next((i for i, ep in enumerate(cal.episodes)
                  if ep.t0 - EPISODE_SLACK_S <= t <= ep.t1 + EPISODE_SLACK_S), None)
        if k is not None and k not in taken:
            taken.add(k)
            starts.append(d["distance_m"])
    return spacing_from_lap(starts, n_offices, cal.first_office)


def git_tracked(path: Path) -> bool:
    """Whether ``path`` is a file git tracks (False without git, outside a repository, or for a new file)."""
    import subprocess

    if not path.is_file():
        return False
    try:
        proc = subprocess.run(["git", "ls-files", "--error-unmatch", "--", path.name], cwd=path.parent,
                              capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return proc.returncode == 0


def describe_lighting(lighting: Lighting) -> str:
    """One phrase for the simulated light (the calibration file records it)."""
    text = lighting.preset or "neutral"
    if lighting.gain != 1.0 or list(lighting.cast) != [1.0, 1.0, 1.0]:
        text += f" x gain {lighting.gain:g}, cast {list(lighting.cast)}"
    if lighting.changes:
        text += f", then {len(lighting.changes)} change{'s' if len(lighting.changes) > 1 else ''}"
    return text


def report(result: CalibrateResult) -> list[str]:
    """What the user reads: the match, per-colour accuracy, the model and where it went."""
    cal, data = result.calibration, result.data
    det, acc = cal.detection, cal.accuracy
    lines = [f"calibrated {len(cal.episodes)} patches; the lap matches the map "
             f"(first patch: office {cal.first_office})"]
    lines += [f"note: {n}" for n in cal.notes]
    lines.append(f"  {'colour':<8} {'patches':>7} {'frames right':>13} {'double-checks right':>20}  normalised mean")
    for name, c in data["classes"].items():
        per = acc["per_colour"][name]
        lines.append(f"  {name:<8} {per['patches']:>7} {_pct(per['frames_right']):>13} "
                     f"{_pct(per['double_checks_right']):>20}  {c['mean']}")
    if acc.get("labels_match_truth"):
        lines.append(f"  labels agree with the simulator's truth for {acc['labels_match_truth']} patches")
    lines.append(f"  reject gate {data['gate']:g} sd, margin {data['margin']:g} sd; floor and tape read as a colour "
                 f"on {det['background_read_as_colour']} of {det['background_frames']} frames; "
                 f"wrong-colour frames on patches (edges included): {det['wrong_colour_frames']}")
    lines.append("  measurement model p(z | x):")
    for name, row in cal.measurement.items():
        lines.append("    " + f"{name:<7} " + "  ".join(f"{z} {p:.3f}" for z, p in row.items()))
    lines.append(f"wrote {result.path}" + (replaced_note(result) if result.replaced else ""))
    if not result.referenced:
        lines.append("to use it, set in the mission:  colours: {method: calibrated, file: "
                     f"{result.reference}}}  and  localization.measurement_model: calibration")
    return lines


def replaced_note(result: CalibrateResult) -> str:
    """What overwriting the file meant: said, never silent (a shipped calibration is tracked by git)."""
    if not result.tracked:
        return ", replacing the file that was there"
    return (f", replacing the file that was there, which git tracks: `git diff {result.path}` shows what changed, "
            f"`git checkout -- {result.path}` puts the committed one back")


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"
