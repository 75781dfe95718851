"""Hostile and oversized files (issue 15): a 1 KB mission or a 3 MB image must not take the machine down.

The commands run in a child process under a 1 GB address-space limit (a Raspberry Pi's
memory), so a blow-up fails the test instead of the machine; each must end with exit 2,
one located line that says the limit, well under 300 MB and a few seconds.
"""

from __future__ import annotations

import io
import json
import re
import struct
import sys
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
import zstandard
from memory_limit import memory_limit, run_limited
from time_limit import time_limit

from hal.errors import CameraError, ConfigError
from hal.image_limits import (
    MAX_FRAME_PIXELS,
    MAX_IMAGE_PIXELS,
    OPENCV_LIMITS,
    bytes_image_size,
    check_video,
    file_image_size,
    read_image,
)
from hal.real.capture import Capture
from missions import limits
from missions.errors import MissionError, RunLogError
from missions.loader import load_mission, load_mission_text
from missions.telemetry.reader import decode_frame, iter_messages, read_log

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
LAB = ROOT / "missions" / "lab.yaml"
LAB_FLOOR = ROOT / "missions" / "lab_floor.yaml"
LOCATED = re.compile(r"^(mission|run-mission): error: \S+:\d+:\d+: .*\(README, Limits\)")
MEMORY_MB = 1024  # the robot's Raspberry Pi
PEAK_MB = 300
SECONDS = 20.0  # measured: under 2 s each on an idle machine (README, Limits); shared CI runners are slower


def alias_bomb(levels: int = 9, width: int = 10) -> str:
    """The billion laughs: each level an anchored list of ``width`` aliases of the level below."""
    lines = ["a0: &a0 [" + ", ".join(['"lol"'] * width) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + f"\nname: *a{levels - 1}\n"


def merge_bomb(levels: int = 9, width: int = 10) -> str:
    """The same with merge keys: each mapping merges ``width`` copies of the one below."""
    lines = ["m0: &m0 {x: 1}"]
    lines += [f"m{i}: &m{i} {{<<: [" + ", ".join([f"*m{i - 1}"] * width) + "]}" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def png_bomb(width: int = 30000, height: int = 30000) -> bytes:
    """A PNG whose header says ``width`` x ``height`` (a decoder allocates that before reading pixels)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    rows = zlib.compress((b"\x00" + b"\xb0\xac\xa0" * width) * 16, 9)  # the first rows; one colour compresses well
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", rows) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("hostile")
    files = {"alias": base / "alias_bomb.yaml", "merge": base / "merge_bomb.yaml", "image": base / "image_bomb.yaml"}
    files["alias"].write_text(alias_bomb())
    files["merge"].write_text(merge_bomb())
    (base / "bomb.png").write_bytes(png_bomb())
    files["image"].write_text(LAB_FLOOR.read_text().replace("image: worlds/lab_floor.png", "image: bomb.png"))
    return files


COMMANDS = {
    "mission check": lambda f: [str(BIN / "mission"), "check", str(f)],
    "run-mission --sim": lambda f: [str(BIN / "run-mission"), str(f), "--sim", "--no-log"],
    "mission calibrate --sim": lambda f: [str(BIN / "mission"), "calibrate", str(f), "--sim"],
}


@pytest.mark.parametrize("bomb", ["alias", "merge", "image"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_bomb_ends_quickly_with_one_located_line_in_little_memory(hostile: dict[str, Path], tmp_path: Path,
                                                                      bomb: str, command: str) -> None:
    result = run_limited(COMMANDS[command](hostile[bomb]), memory_mb=MEMORY_MB, timeout_s=60, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.code == 2, result
    assert len(lines) == 1 and LOCATED.match(lines[0]), result.stderr
    assert result.peak_mb < PEAK_MB, result
    assert result.seconds < SECONDS, result


# ------------------------------------------------------------------ YAML


def _load(text: str) -> MissionError:
    with time_limit(5.0, "loading"), memory_limit(300):
        with pytest.raises(MissionError) as caught:
            load_mission_text(text, "h.yaml", base_path=LAB)
    return caught.value


@pytest.mark.parametrize("text, expected", [
    (alias_bomb(), "more than 20 000 nodes"),
    (merge_bomb(), "more than 20 000 nodes"),
    ("a: &a [1, *a]\n", "inside the node it repeats"),
    ("a: &a {b: *a}\n", "inside the node it repeats"),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nests 33 levels deep"),
    ("a:\n" + "".join(" " * i + "- \n" for i in range(0, 200)), "nests 33 levels deep"),
    ("a: &x " + "[" * 20 + "1" + "]" * 20 + "\nb: " + "[" * 20 + "*x" + "]" * 20 + "\n", "through an alias"),
    ("name: " + "9" * 5000 + "\n", "cannot read this value"),
    ("name: 2001-13-45\n", "cannot read this value"),
])
def test_hostile_yaml_is_refused_at_its_place(text: str, expected: str) -> None:
    error = _load(text)
    assert expected in str(error)
    assert re.match(r"^h\.yaml:\d+:\d+: ", str(error)), str(error)


def test_aliases_and_merge_keys_within_the_budget_still_work() -> None:
    from missions.yaml_positions import load_with_positions

    text = LAB.read_text().replace("  floor: [178, 172, 160]", "  floor: &floor [178, 172, 160]", 1)
    text = text.replace("    floor:  [178, 172, 160]", "    floor: *floor", 1)
    assert "*floor" in text
    mission = load_mission_text(text, "ok.yaml", base_path=LAB)
    assert list(mission.spec.sim.palette["floor"]) == [178, 172, 160]
    # a key that overrides a merged one is not a duplicate; errors inside point where the value is written
    data, positions = load_with_positions("base: &b {kp: 1, kd: 4}\nx: {<<: *b, kp: 2}\n", "m.yaml")
    assert data["x"] == {"kp": 2, "kd": 4}
    assert positions.where(("x", "kp")) == "m.yaml:2:17"
    assert positions.where(("x", "kd")) == "m.yaml:1:22"


def test_a_file_past_the_size_limit_is_refused_without_reading_it_all(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * limits.MAX_MISSION_BYTES + "\n")
    with pytest.raises(MissionError, match="larger than 262 144 bytes"):
        load_mission(big)


@pytest.mark.parametrize("field, count, expected", [
    (("map", "offices"), limits.MAX_OFFICES + 1, "1 001 offices; at most 1 000"),
    (("sim", "lighting", "changes"), limits.MAX_LIGHTING_CHANGES + 1, "lighting changes; at most 500"),
    (("sim", "faults", "kidnaps"), limits.MAX_FAULTS + 1, "101 kidnaps; at most 100"),
    (("sim", "faults", "missed_patches"), limits.MAX_MISSED_PATCHES + 1, "9 missed patches; at most 8"),
])
def test_counts_past_their_limit_are_refused_with_the_limit(field: tuple[str, ...], count: int, expected: str) -> None:
    doc = yaml.safe_load(LAB.read_text())
    node = doc
    for part in field[:-1]:
        node = node.setdefault(part, {})
    item = {"office": 0} if field[-1] == "missed_patches" else {"at_s": 1, "to_office": 1} \
        if field[-1] == "kidnaps" else {"at_s": 1} if field[-1] == "changes" else "blue"
    node[field[-1]] = [item] * count
    error = _load(yaml.safe_dump(doc, sort_keys=False))
    assert expected in str(error) and error.field == ".".join(field), str(error)


# ------------------------------------------------------------------ images


@pytest.mark.parametrize("ext", ["png", "jpg", "bmp", "tif", "webp", "ppm", "pgm"])
def test_the_header_gives_the_size_of_every_format_opencv_writes(tmp_path: Path, ext: str) -> None:
    image = np.zeros((37, 53) if ext == "pgm" else (37, 53, 3), np.uint8)
    path = tmp_path / f"x.{ext}"
    cv2.imwrite(str(path), image)
    assert file_image_size(path) == (53, 37)
    ok, data = cv2.imencode(f".{ext}", image)
    assert ok and bytes_image_size(data.tobytes()) == (53, 37)


def test_an_oversized_image_is_refused_before_decoding(tmp_path: Path) -> None:
    path = tmp_path / "bomb.png"
    path.write_bytes(png_bomb())
    with memory_limit(300), pytest.raises(ConfigError, match="30000 x 30000 pixels"):
        read_image(path, MAX_IMAGE_PIXELS, field="sim.world.image")
    assert check_video(3840, 2160) == "" and "7680 x 4320" in check_video(7680, 4320)


def test_opencv_is_told_the_same_limit() -> None:
    import os
    for name, value in OPENCV_LIMITS.items():
        assert os.environ[name] == str(value)
    assert OPENCV_LIMITS["OPENCV_IO_MAX_IMAGE_PIXELS"] == max(MAX_IMAGE_PIXELS, MAX_FRAME_PIXELS)


def test_an_image_folder_with_an_oversized_frame_fails_the_camera(tmp_path: Path) -> None:
    (tmp_path / "0001.png").write_bytes(png_bomb(5000, 5000))
    camera = Capture(tmp_path, timeout_s=2.0)
    with memory_limit(400), pytest.raises(CameraError, match="5000 x 5000 pixels"):
        camera.start()


def test_a_frame_no_decoder_reads_is_named_by_the_camera_and_by_calibrate(tmp_path: Path) -> None:
    """The camera's image folder and `mission calibrate --from FOLDER` read frames through one
    helper (hal.image_limits.read_frame_file), so both name the file and say why."""
    from hal.image_limits import UNREADABLE, read_frame_file
    from missions.commands.calibrate import _images
    from missions.errors import CalibrationError

    broken = tmp_path / "0001.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)  # a PNG signature, then nothing readable
    assert read_frame_file(broken) == (None, UNREADABLE)
    with pytest.raises(CameraError, match=f"image {broken}: {UNREADABLE}"):
        Capture(tmp_path, timeout_s=2.0).start()
    with pytest.raises(CalibrationError, match=f"{broken}: {UNREADABLE}"):
        list(_images(tmp_path, fps=10.0))


# ------------------------------------------------------------------ run logs


def _log(path: Path, extra: bytes = b"") -> None:
    """A tiny run log: /run/start and three camera frames; with ``extra`` (a hostile record) after
    them instead of the log's end."""
    import base64

    from mcap.writer import Writer
    buffer = io.BytesIO()
    writer = Writer(buffer, use_chunking=False)
    writer.start("x", "test")
    schema = writer.register_schema("s", "jsonschema", b"{}")
    start = writer.register_channel("/run/start", "json", schema)
    camera = writer.register_channel("/camera/compressed", "json", schema)
    writer.add_message(start, 0, json.dumps({"mission": "m"}).encode(), 0)
    ok, jpeg = cv2.imencode(".jpg", np.zeros((8, 8, 3), np.uint8))
    for seq in range(3):
        frame = {"seq": seq, "t": seq * 0.1, "format": "jpeg", "data": base64.b64encode(jpeg.tobytes()).decode()}
        writer.add_message(camera, seq, json.dumps(frame).encode(), seq)
    messages = buffer.getvalue()
    writer.finish()
    path.write_bytes(messages + extra if extra else buffer.getvalue())


def _chunk(uncompressed_size: int, compressed: bytes, compression: bytes = b"zstd") -> bytes:
    body = struct.pack("<QQQI", 0, 0, uncompressed_size, 0) + struct.pack("<I", len(compression)) + compression
    body += struct.pack("<Q", len(compressed)) + compressed
    return b"\x06" + struct.pack("<Q", len(body)) + body


@pytest.mark.parametrize("record", [
    b"\x05" + struct.pack("<Q", 2**40) + b"tiny",  # a message claiming a terabyte
    _chunk(2**40, b"\x00" * 16),  # a chunk claiming to unpack to a terabyte
    _chunk(1000, zstandard.ZstdCompressor().compress(b"\x00" * (200 * 1024 * 1024))),  # a zstd bomb
    _chunk(4, b"\x00\x00\x00\x00", b"brotli"),
])
def test_a_hostile_record_ends_the_reading_there_in_bounded_memory(tmp_path: Path, record: bytes) -> None:
    path = tmp_path / "hostile.mcap"
    _log(path, record)
    with time_limit(10.0, "reading"), memory_limit(300):
        log = read_log(path)
    assert log.start == {"mission": "m"} and len(log.topics["/camera/compressed"]) == 3
    assert log.cut_off and not log.complete


def test_frames_are_streamed_and_oversized_ones_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _log(path)
    log = read_log(path, frames=False)
    assert "data" not in log.messages(read_log.__globals__["ch"].CAMERA)[0]
    frames = log.frames()
    assert 2 in frames and frames.get(2)["seq"] == 2 and frames.get(0)["seq"] == 0
    assert [m["seq"] for _, m in iter_messages(path, ("/camera/compressed",))] == [0, 1, 2]
    import base64
    bomb = {"seq": 7, "data": base64.b64encode(png_bomb()).decode()}
    with memory_limit(300), pytest.raises(RunLogError, match="camera frame 7: the image is 30000 x 30000"):
        decode_frame(bomb, path)
    with pytest.raises(RunLogError, match="not a base64 image"):
        decode_frame({"seq": 1, "data": "%%%"}, path)


def test_a_file_that_is_not_mcap_is_a_clean_error(tmp_path: Path) -> None:
    path = tmp_path / "junk.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\xff" * 100)
    with pytest.raises(RunLogError):
        read_log(path)
