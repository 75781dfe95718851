"""Read a run log back, including one cut off by a crash or SIGKILL.

Reading is linear with mcap's ``NonSeekingReader`` so that a file without its summary
and footer (the end of a killed run) still yields every message up to the cut.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader

from missions.errors import RunLogError
from missions.telemetry import channels as ch
from missions.telemetry.paths import resolve_run

#: What a file cut in the middle of a record raises while being read.
_CUT_OFF = (McapError, struct.error, EOFError, ValueError, zstandard.ZstdError)


@dataclass
class LoggedRun:
    """A run log's messages, decoded, per topic, in the order they were written."""

    path: Path
    topics: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    #: True when the file ended with the MCAP footer (the run ended and the log was closed).
    complete: bool = False
    #: Why reading stopped early, for a cut-off file.
    cut_off: str = ""

    def messages(self, channel: ch.Channel) -> list[dict[str, Any]]:
        return self.topics.get(channel.topic, [])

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


def read_log(run: str | Path) -> LoggedRun:
    """Read every message of a run log (a file, or the newest log in a folder)."""
    path = resolve_run(run)
    out = LoggedRun(path)
    try:
        stream = open(path, "rb")
    except OSError as exc:
        raise RunLogError(f"{path}: cannot read the run log ({exc.strerror or exc})") from None
    with stream:
        try:
            reader = NonSeekingReader(stream)
            messages = reader.iter_messages(log_time_order=False)
            first = True
            while True:
                try:
                    _schema, channel, message = next(messages)
                except StopIteration:
                    out.complete = True
                    break
                except _CUT_OFF as exc:
                    if first and not out.topics:
                        raise RunLogError(f"{path}: not an MCAP run log ({exc or type(exc).__name__})") from None
                    out.cut_off = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                    break
                first = False
                out.topics.setdefault(channel.topic, []).append(json.loads(message.data))
        except McapError as exc:
            raise RunLogError(f"{path}: not an MCAP run log ({exc})") from None
    out.start  # noqa: B018 - raises RunLogError for an MCAP file that is not a run log
    return out
