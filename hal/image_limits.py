"""How big an image this code will decode, and its size read from the header before decoding.

A 2.7 MB PNG of one colour can hold 30000 x 30000 pixels: decoding it takes 2.7 GB, and the
floor built from it many times that. So every image a file names (a floor image, a Gazebo
ground texture, a frame of an image folder, a video or a run log) has its width and height
read from its header first, and is refused above a pixel budget before a byte is decoded:

- :data:`MAX_IMAGE_PIXELS` for a floor image (it is resampled to at most 5 mm per pixel and
  may be stretched up to 4:1, so the floor stays within the 16 million pixels of
  ``missions.checks.MAX_FLOOR_PX``);
- :data:`MAX_FRAME_PIXELS` for a camera frame (a 4K UHD video; frames are resized to the
  mission's camera size as they are read).

OpenCV's own decoder limit (``OPENCV_IO_MAX_IMAGE_PIXELS``, read once when cv2 is first
imported) is set to the larger of the two by :func:`limit_opencv`, which ``hal/__init__.py``
calls before anything imports cv2: an image format whose header we do not parse is still
refused by the decoder itself. The header parser knows PNG, JPEG, BMP, TIFF, WebP and the
Netpbm formats (PBM, PGM, PPM, PAM).
"""

from __future__ import annotations

import io
import os
import struct
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

if TYPE_CHECKING:
    import numpy as np

#: Largest floor image (or Gazebo ground texture), in pixels: e.g. 2000 x 2000.
MAX_IMAGE_PIXELS = 4_000_000
#: Largest camera frame read from a video, an image folder or a run log: 3840 x 2160 (4K UHD).
MAX_FRAME_PIXELS = 3840 * 2160
#: Largest width or height of any image.
MAX_IMAGE_SIDE = 16_384
#: What OpenCV's decoders are told (environment variables read when cv2 is imported).
OPENCV_LIMITS = {
    "OPENCV_IO_MAX_IMAGE_PIXELS": max(MAX_IMAGE_PIXELS, MAX_FRAME_PIXELS),
    "OPENCV_IO_MAX_IMAGE_WIDTH": MAX_IMAGE_SIDE,
    "OPENCV_IO_MAX_IMAGE_HEIGHT": MAX_IMAGE_SIDE,
}

#: How far into a file we look for a JPEG's frame header (EXIF thumbnails come first).
_JPEG_SCAN_BYTES = 4 * 1024 * 1024


#: OpenCV worker threads of every process that imports hal (the simulator, replay, the robot).
#: Every per-frame operation is small (a 160x120 warp, a few passes over 640x480, band means):
#: a second thread's hand-off costs about what it saves, and on cores shared with sweeps (one
#: run per core) or other work it only competes for them (benchmarks/sim_speed.py). One thread
#: also makes the results independent of the core count: ``cv2.mean`` sums in per-thread
#: blocks, so its last digit would differ between a run and its replay on another machine.
#: NumPy's BLAS is left at its default: our matrix products are 3x3 to 16x3, far below the size
#: at which OpenBLAS starts threads (its threads stay idle; checked per thread in /proc).
OPENCV_THREADS = 1


def limit_opencv_threads() -> None:
    """Run OpenCV on :data:`OPENCV_THREADS` threads (imports cv2: call after :func:`limit_opencv`)."""
    import cv2

    cv2.setNumThreads(OPENCV_THREADS)


def limit_opencv() -> None:
    """Set OpenCV's decoder limits (they only take effect if cv2 is not imported yet)."""
    for name, value in OPENCV_LIMITS.items():
        os.environ.setdefault(name, str(value))


def image_size(stream: BinaryIO) -> tuple[int, int] | None:
    """(width, height) from an image file's header, or None if the format is not one we parse."""
    head = stream.read(32)
    try:
        if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
            return struct.unpack(">II", head[16:24])
        if head.startswith(b"\xff\xd8"):
            return _jpeg_size(stream, 2)
        if head.startswith(b"BM") and len(head) >= 26:
            width, height = struct.unpack("<ii", head[18:26])
            return abs(width), abs(height)
        if head[:4] in (b"II*\x00", b"MM\x00*"):
            return _tiff_size(stream, head[:2])
        if head.startswith(b"RIFF") and head[8:12] == b"WEBP":
            return _webp_size(head + stream.read(32))
        if len(head) >= 2 and head[0:1] == b"P" and head[1:2] in b"123456":
            return _pnm_size(head + stream.read(4096))
        if head.startswith(b"P7"):
            return _pam_size(head + stream.read(4096))
    except (struct.error, IndexError, ValueError):
        return None
    return None


def file_image_size(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """:func:`image_size` of a file (None if it cannot be opened or its format is not parsed)."""
    try:
        with open(path, "rb") as f:
            return image_size(f)
    except OSError:
        return None


def bytes_image_size(data: bytes) -> tuple[int, int] | None:
    """:func:`image_size` of an encoded image in memory (a logged camera frame)."""
    return image_size(io.BytesIO(data))


def too_big(size: tuple[int, int] | None, budget: int) -> str:
    """Why an image of ``size`` is refused under ``budget`` pixels ("" if it is not)."""
    if size is None:
        return ""
    w, h = size
    if w * h > budget or w > MAX_IMAGE_SIDE or h > MAX_IMAGE_SIDE:
        return (f"the image is {w} x {h} pixels ({w * h / 1e6:.1f} million); at most {budget / 1e6:.1f} million "
                f"pixels and {MAX_IMAGE_SIDE} per side are decoded (README, Limits): scale it down")
    return ""


def check_file(path: str | os.PathLike[str], budget: int) -> str:
    """Why the image file at ``path`` is refused ("" if its header is within ``budget`` or unknown)."""
    return too_big(file_image_size(Path(path)), budget)


def check_bytes(data: bytes, budget: int) -> str:
    """Why the encoded image ``data`` is refused ("" if its header is within ``budget`` or unknown)."""
    return too_big(bytes_image_size(data), budget)


def check_video(width: float, height: float, budget: int = MAX_FRAME_PIXELS) -> str:
    """Why a video whose frames are ``width`` x ``height`` (OpenCV's CAP_PROP_FRAME_*) is refused."""
    return too_big((int(width), int(height)), budget)


# ------------------------------------------------------------------ formats


def _jpeg_size(stream: BinaryIO, offset: int) -> tuple[int, int] | None:
    """Walk the JPEG segments to the first frame header (SOF0..SOF15 but DHT, JPG and DAC)."""
    pos = offset
    while pos < _JPEG_SCAN_BYTES:
        stream.seek(pos)
        marker = stream.read(2)
        if len(marker) < 2 or marker[0] != 0xFF:
            return None
        kind = marker[1]
        if kind == 0xFF:  # fill byte
            pos += 1
            continue
        if kind in (0x01, *range(0xD0, 0xD8)):  # standalone markers
            pos += 2
            continue
        if kind in (0xD9, 0xDA):  # end of image, start of scan: no frame header before it
            return None
        length_bytes = stream.read(2)
        if len(length_bytes) < 2:
            return None
        (length,) = struct.unpack(">H", length_bytes)
        if 0xC0 <= kind <= 0xCF and kind not in (0xC4, 0xC8, 0xCC):
            data = stream.read(5)
            height, width = struct.unpack(">HH", data[1:5])
            return width, height
        pos += 2 + length
    return None


def _tiff_size(stream: BinaryIO, order_mark: bytes) -> tuple[int, int] | None:
    """ImageWidth (256) and ImageLength (257) of the first IFD (the page OpenCV reads)."""
    order = "<" if order_mark == b"II" else ">"
    stream.seek(4)
    (ifd,) = struct.unpack(order + "I", stream.read(4))
    stream.seek(ifd)
    (count,) = struct.unpack(order + "H", stream.read(2))
    found: dict[int, int] = {}
    for entry in range(min(count, 4096)):
        tag, kind, _n, value = struct.unpack(order + "HHI4s", stream.read(12))
        if tag in (256, 257):
            found[tag] = struct.unpack(order + ("H" if kind == 3 else "I"), value[:2] if kind == 3 else value)[0]
            if len(found) == 2:
                return found[256], found[257]
    return None


def _webp_size(head: bytes) -> tuple[int, int] | None:
    chunk = head[12:16]
    if chunk == b"VP8 ":
        width, height = struct.unpack("<HH", head[26:30])
        return width & 0x3FFF, height & 0x3FFF
    if chunk == b"VP8L":
        b = head[21:25]
        width = 1 + (((b[1] & 0x3F) << 8) | b[0])
        height = 1 + (((b[3] & 0x0F) << 10) | (b[2] << 2) | ((b[1] & 0xC0) >> 6))
        return width, height
    if chunk == b"VP8X":
        width = 1 + int.from_bytes(head[24:27], "little")
        height = 1 + int.from_bytes(head[27:30], "little")
        return width, height
    return None


def _pnm_size(head: bytes) -> tuple[int, int] | None:
    """P1..P6: magic, then width and height as decimal numbers; '#' starts a comment to the line end."""
    numbers: list[int] = []
    for line in head[2:].split(b"\n"):
        for token in line.split(b"#", 1)[0].split():
            numbers.append(int(token))
            if len(numbers) == 2:
                return numbers[0], numbers[1]
    return None


def _pam_size(head: bytes) -> tuple[int, int] | None:
    fields: dict[bytes, int] = {}
    for line in head.split(b"\n")[1:]:
        parts = line.split()
        if len(parts) == 2 and parts[0] in (b"WIDTH", b"HEIGHT"):
            fields[parts[0]] = int(parts[1])
        if parts[:1] == [b"ENDHDR"] or len(fields) == 2:
            break
    return (fields[b"WIDTH"], fields[b"HEIGHT"]) if len(fields) == 2 else None


# ------------------------------------------------------------------ decoding


def read_image(path: str | os.PathLike[str], budget: int, *, where: str = "", field: str = "") -> "np.ndarray | None":
    """The image at ``path`` as OpenCV's BGR array, or None if it is not a readable image.

    An image above ``budget`` pixels is a :class:`hal.errors.ConfigError` (naming ``field``),
    raised from its header before anything is decoded; OpenCV refusing it (its own limits,
    a corrupt file) counts as not readable.
    """
    import cv2

    from hal.errors import ConfigError

    reason = check_file(path, budget)
    if reason:
        raise ConfigError(f"{path}: {reason}", where=where, field=field)
    try:
        return cv2.imread(os.fspath(path), cv2.IMREAD_COLOR)
    except cv2.error:
        return None


#: :func:`read_frame_file`'s problem for a file no decoder reads (the other problems are sizes).
UNREADABLE = "not a readable image"


def read_frame_file(path: str | os.PathLike[str]) -> "tuple[np.ndarray | None, str]":
    """One frame of an image folder as (BGR image, ""), or (None, why it is refused: above
    :data:`MAX_FRAME_PIXELS` from its header, or not readable). The camera's folder source and
    ``mission calibrate --from FOLDER`` read frames this way and word the problem their own way."""
    too_big_reason = check_file(path, MAX_FRAME_PIXELS)  # from the header, before decoding
    if too_big_reason:
        return None, too_big_reason
    image = read_image(path, MAX_FRAME_PIXELS)
    return image, ("" if image is not None else UNREADABLE)


def decode_image(data: bytes, budget: int = MAX_FRAME_PIXELS) -> "np.ndarray | None":
    """An encoded image in memory as BGR, or None if it is not readable; ValueError (saying the
    limit) above ``budget`` pixels, from its header, before decoding."""
    import cv2
    import numpy as np

    reason = check_bytes(data, budget)
    if reason:
        raise ValueError(reason)
    try:
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    except cv2.error:
        return None
