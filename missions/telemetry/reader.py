"""Read a run log back, including one cut off by a crash or SIGKILL.

Reading is linear (mcap's ``StreamReader``) so that a file without its summary and footer
(the end of a killed run) still yields every message up to the cut.

A hostile or corrupt file is bounded: no record longer than ``MAX_LOG_RECORD_BYTES``, no
chunk decompressed past ``MAX_LOG_CHUNK_BYTES`` (read through a capped stream, whatever
sizes its header claims), at most ``MAX_LOG_MESSAGES`` messages kept, and camera frames
streamed rather than kept (:func:`iter_messages`, :meth:`LoggedRun.frames`) unless asked for.
A record that cannot be read ends the reading there, as a cut-off file does (README, Limits).
"""

from __future__ import annotations

import dataclasses
import io
import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from hal.image_limits import MAX_FRAME_PIXELS, decode_image
from missions.errors import RunLogError
from missions.limits import MAX_LOG_CHUNK_BYTES, MAX_LOG_MESSAGES, MAX_LOG_RECORD_BYTES
from missions.telemetry import channels as ch
from missions.telemetry.paths import resolve_run

#: What a file cut in the middle of a record raises while being read.
_CUT_OFF = (McapError, struct.error, EOFError, ValueError, zstandard.ZstdError, UnicodeDecodeError, KeyError,
            MemoryError)


class _Corrupt(ValueError):
    """A record this reader refuses: past a limit, or not what a run log holds."""


@dataclass
class LoggedRun:
    """A run log's messages, decoded, per topic, in the order they were written."""

    path: Path
    topics: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    #: True when the file ended with the MCAP footer (the run ended and the log was closed).
    complete: bool = False
    #: Why reading stopped early, for a cut-off file.
    cut_off: str = ""

    #: False when camera frames were read without their image data (``read_log(frames=False)``).
    frame_data: bool = True

    def messages(self, channel: ch.Channel) -> list[dict[str, Any]]:
        return self.topics.get(channel.topic, [])

    def frames(self) -> "dict[int, dict[str, Any]] | StreamedFrames":
        """Camera frames by seq: kept ones, or (``frames=False``) streamed from the file in seq order."""
        if self.frame_data:
            return {m["seq"]: m for m in self.messages(ch.CAMERA)}
        return StreamedFrames(self.path, [m["seq"] for m in self.messages(ch.CAMERA)])

    def one(self, channel: ch.Channel) -> dict[str, Any] | None:
        found = self.messages(channel)
        return found[0] if found else None

    @property
    def start(self) -> dict[str, Any]:
        start = self.one(ch.RUN_START)
        if start is None:
            raise RunLogError(f"{self.path}: the log has no /run/start message; it is not a run-mission log")
        return start

    @property
    def end(self) -> dict[str, Any] | None:
        return self.one(ch.RUN_END)

    @property
    def world(self) -> dict[str, Any] | None:
        return self.one(ch.WORLD)

    def events(self, kind: str | None = None) -> list[dict[str, Any]]:
        return [e for e in self.messages(ch.EVENTS) if kind is None or e["kind"] == kind]

    def series(self, channel: ch.Channel, key: str) -> np.ndarray:
        """One field of a per-tick channel as a float array (None -> NaN)."""
        values = [m.get(key) for m in self.messages(channel)]
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    @property
    def duration_s(self) -> float:
        ticks = self.messages(ch.CMD)
        return float(ticks[-1]["t"]) if ticks else 0.0


def read_log(run: str | Path, *, frames: bool = True) -> LoggedRun:
    """Read every message of a run log (a file, or the newest log in a folder).

    ``frames=False`` keeps camera frames without their image data (``seq``, ``t``, ``format``):
    what `mission report` and a streamed replay need, in bounded memory.
    """
    path = resolve_run(run)
    out = LoggedRun(path, frame_data=frames)
    kept = 0
    limit = f"{MAX_LOG_MESSAGES:,}".replace(",", " ")
    for topic, message in iter_messages(path, cut_off=out):
        if topic == ch.CAMERA.topic:
            if not frames:
                message = {k: v for k, v in message.items() if k != "data"}
        else:
            kept += 1
            if kept > MAX_LOG_MESSAGES:
                raise RunLogError(f"{path}: the run log holds more than {limit} messages besides camera frames, "
                                  "the most that are read (README, Limits)")
        out.topics.setdefault(topic, []).append(message)
    out.start  # noqa: B018 - raises RunLogError for an MCAP file that is not a run log
    return out


def iter_messages(path: str | Path, topics: tuple[str, ...] = (), *,
                  cut_off: LoggedRun | None = None) -> Iterator[tuple[str, dict[str, Any]]]:
    """(topic, decoded message) of each message of the log at ``path`` (of ``topics``, if given), streamed.

    Stops at the first record that cannot be read (a cut-off or corrupt file), noting why in
    ``cut_off`` (and ``cut_off.complete`` when the file ended with its footer); a file that is
    not MCAP at all raises :class:`RunLogError`.
    """
    path = Path(path)
    try:
        stream = open(path, "rb")
    except OSError as exc:
        raise RunLogError(f"{path}: cannot read the run log ({exc.strerror or exc})") from None
    with stream:
        records = _records(stream)
        channels: dict[int, str] = {}
        first = True
        while True:
            try:
                record = next(records)
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                    continue
                if isinstance(record, Footer):
                    raise StopIteration
                if not isinstance(record, Message):
                    continue
                topic = channels.get(record.channel_id)
                if topic is None:
                    raise _Corrupt(f"a message on channel {record.channel_id}, which no channel record declared")
                if topics and topic not in topics:
                    first = False
                    continue
                message = json.loads(record.data)
                if not isinstance(message, dict):
                    raise _Corrupt(f"a {topic} message that is not a JSON object")
            except StopIteration:
                if cut_off is not None:
                    cut_off.complete = True
                return
            except _CUT_OFF as exc:
                if first:
                    raise RunLogError(f"{path}: not an MCAP run log ({exc or type(exc).__name__})") from None
                if cut_off is not None:
                    cut_off.cut_off = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                return
            first = False
            yield topic, message


def _records(stream: Any) -> Iterator[Any]:
    """The file's records with chunks opened, each record and chunk within the limits."""
    reader = StreamReader(stream, emit_chunks=True, record_size_limit=MAX_LOG_RECORD_BYTES)
    for record in reader.records:
        if isinstance(record, Chunk):
            yield from breakup_chunk(dataclasses.replace(record, compression="", data=_open_chunk(record)))
        else:
            yield record


def _open_chunk(chunk: Chunk) -> bytes:
    """A chunk's records, decompressed through a stream capped at MAX_LOG_CHUNK_BYTES + 1 bytes."""
    cap = MAX_LOG_CHUNK_BYTES
    if chunk.uncompressed_size > cap:
        raise _Corrupt(f"a chunk of {chunk.uncompressed_size} bytes; at most {cap} are read (README, Limits)")
    if chunk.compression == "zstd":
        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as source:
            data = source.read(cap + 1)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise _Corrupt(f"a chunk compressed with {chunk.compression!r}; run logs use zstd")
    if len(data) > cap:
        raise _Corrupt(f"a chunk that decompresses past {cap} bytes (README, Limits)")
    return data


class StreamedFrames:
    """Camera frames by seq, read from the log as they are asked for (in rising seq order, one pass;
    asking for an earlier one reads the file again). Holds one frame at a time."""

    def __init__(self, path: Path, seqs: list[int]) -> None:
        self.path = path
        self._seqs = set(seqs)
        self._stream: Iterator[tuple[str, dict[str, Any]]] | None = None
        self._last: dict[str, Any] | None = None

    def __contains__(self, seq: object) -> bool:
        return seq in self._seqs

    def __len__(self) -> int:
        return len(self._seqs)

    def __bool__(self) -> bool:
        return bool(self._seqs)

    def get(self, seq: int, default: Any = None) -> Any:
        if seq not in self._seqs:
            return default
        if self._last is not None and self._last["seq"] > seq:
            self._stream = None  # behind us: start again
        if self._last is not None and self._last["seq"] == seq:
            return self._last
        if self._stream is None:
            self._stream = iter_messages(self.path, (ch.CAMERA.topic,))
        for _topic, message in self._stream:
            self._last = message
            if message.get("seq") == seq:
                return message
            if isinstance(message.get("seq"), int) and message["seq"] > seq:
                break
        return default


def decode_frame(message: dict[str, Any], path: str | Path, budget: int = MAX_FRAME_PIXELS,
                 key: str = "data", what: str = "camera frame") -> np.ndarray:
    """A logged image (base64 JPEG or PNG) as RGB; a corrupt one, or one above ``budget`` pixels
    (from its header, before decoding), is a RunLogError naming the log and the frame."""
    import base64
    import binascii

    import cv2

    name = f"{what} {message.get('seq')}" if "seq" in message else what
    try:
        data = base64.b64decode(message[key], validate=True)
        image = decode_image(data, budget)
    except (KeyError, TypeError, binascii.Error) as exc:
        raise RunLogError(f"{path}: {name} is not a base64 image ({exc})") from None
    except ValueError as exc:  # above the budget, from the header
        raise RunLogError(f"{path}: {name}: {exc}") from None
    if image is None:
        raise RunLogError(f"{path}: {name} is not a readable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
