"""Camera capture through OpenCV: replays of video files and image folders, the newest-frame
grabber, colour order, resizing, timestamps, and a clear error for every missing camera."""

from __future__ import annotations

import re
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from emulators.rig import wait_for

from hal.real.capture import Capture, libcamera_pipeline, parse_source, resolve_source
from missions.errors import CameraError


def write_folder(folder: Path, n: int, size: tuple[int, int] = (64, 48)) -> Path:
    """n frames; frame i is grey level 4*i in blue and red 200 (BGR on disk)."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        bgr = np.zeros((size[1], size[0], 3), np.uint8)
        bgr[..., 0] = 4 * i
        bgr[..., 2] = 200
        cv2.imwrite(str(folder / f"frame_{i:04d}.png"), bgr)
    return folder


def failure(cap: Capture) -> str | None:
    try:
        cap.check()
    except CameraError as exc:
        return str(exc)
    return None


def test_an_image_folder_replays_in_order_as_rgb_at_the_mission_size(tmp_path):
    cap = Capture(write_folder(tmp_path / "run", 6), width=64, height=48, fps=100)
    first = cap.start()
    try:
        assert first.seq == 0 and first.image.shape == (48, 64, 3) and first.image.dtype == np.uint8
        assert first.image[0, 0].tolist() == [200, 0, 0]  # red first: RGB, not OpenCV's BGR
        assert wait_for(lambda: cap.frames == 6)
        last = cap.latest()
        assert last.seq == 5 and last.image[0, 0, 2] == 20 and last.stamp > first.stamp
        assert wait_for(lambda: failure(cap) is not None)
        assert re.search(r"replay of .*run ended after 6 frames", failure(cap))
    finally:
        cap.close()


def test_a_video_file_replays_and_frames_are_resized_to_the_mission(tmp_path):
    path = tmp_path / "run.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 50.0, (320, 240))
    for i in range(10):
        frame = np.zeros((240, 320, 3), np.uint8)
        frame[..., 0] = 250  # blue in BGR
        frame[:, : 32 * (i + 1), 1] = 250
        writer.write(frame)
    writer.release()
    cap = Capture(str(path), width=640, height=480, fps=30)
    try:
        first = cap.start()
        assert first.image.shape == (480, 640, 3) and cap.native_size == (320, 240)
        r, g, b = first.image[240, 600].tolist()
        assert b > 200 and r < 40 and g < 40  # blue stays blue after decoding and BGR -> RGB
        assert first.image[240, 20, 1] > 200
        assert wait_for(lambda: cap.frames == 10)  # paced at the file's 50 fps
    finally:
        cap.close()


def test_the_grabber_hands_out_the_newest_frame_not_a_queued_one(tmp_path):
    cap = Capture(write_folder(tmp_path / "run", 60), width=64, height=48, fps=200)
    try:
        cap.start()
        seen = []
        while len(seen) < 4 and cap.frames < 60:
            time.sleep(0.04)  # a slow control loop: ~8 frames arrive per look
            arrived = cap.frames
            frame = cap.latest()
            seen.append(frame.seq)
            assert frame.seq >= arrived - 1  # at least as new as everything that had arrived
            assert frame.image[0, 0, 2] == 4 * frame.seq  # image and seq belong together
        assert max(np.diff(seen)) > 1  # frames in between were dropped, not queued
        assert cap.latest() is cap.latest()  # no copy per call: the same Frame until a newer one
    finally:
        cap.close()


def test_frames_are_stamped_on_the_clock_given(tmp_path):
    ticks = iter(range(1000, 2000))
    cap = Capture(write_folder(tmp_path / "run", 3), width=64, height=48, fps=100, clock=lambda: next(ticks) / 10)
    try:
        frame = cap.start()
        assert 100.0 <= frame.stamp < 200.0
    finally:
        cap.close()


def test_a_looping_replay_starts_again_instead_of_ending(tmp_path):
    cap = Capture(write_folder(tmp_path / "run", 3), width=64, height=48, fps=100, loop=True)
    try:
        cap.start()
        assert wait_for(lambda: cap.frames >= 8)
        cap.check()
    finally:
        cap.close()


def test_missing_cameras_are_clear_errors(tmp_path):
    with pytest.raises(CameraError, match="not a device index, /dev/video path, GStreamer pipeline, video file"):
        Capture(str(tmp_path / "nothing.mp4"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(CameraError, match="holds no images"):
        Capture(str(tmp_path / "empty")).start()
    with pytest.raises(CameraError, match="/dev/video97 does not exist; check the camera cable"):
        Capture("/dev/video97").start()
    with pytest.raises(CameraError, match="/dev/video97 does not exist"):
        Capture(97).start()
    with pytest.raises(CameraError, match="cannot open video device /dev/null"):
        Capture("/dev/null").start()  # there, but not a camera
    garbage = tmp_path / "notes.mp4"
    garbage.write_text("not a video")
    with pytest.raises(CameraError, match="cannot decode the video file"):
        Capture(str(garbage)).start()


def test_a_gstreamer_pipeline_needs_an_opencv_with_gstreamer():
    pipeline = "videotestsrc num-buffers=30 ! videoconvert ! video/x-raw,format=BGR ! appsink"
    cap = Capture(pipeline, width=64, height=48, timeout_s=3.0)
    if cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
        try:
            assert cap.start().image.shape == (48, 64, 3)
        finally:
            cap.close()
    else:
        with pytest.raises(CameraError, match="no GStreamer support .* python3-opencv"):
            cap.start()


def test_sources_are_classified_and_mission_relative_files_found(tmp_path):
    (tmp_path / "rec.mp4").write_bytes(b"")
    assert parse_source(0).kind == "device" and parse_source("2").value == 2
    assert parse_source("/dev/video0").kind == "device"
    assert parse_source(libcamera_pipeline(640, 480, 30)).kind == "gstreamer"
    assert "libcamerasrc" in libcamera_pipeline() and "appsink drop=true max-buffers=1" in libcamera_pipeline()
    assert resolve_source("rec.mp4", tmp_path) == str(tmp_path / "rec.mp4")
    assert resolve_source(0, tmp_path) == 0 and resolve_source("/dev/video0", tmp_path) == "/dev/video0"
