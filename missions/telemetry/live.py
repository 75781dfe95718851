"""Watch a run live: the run log's channels served over the Foxglove WebSocket protocol.

``run-mission MISSION --live [HOST:]PORT`` starts a :class:`LiveServer` beside the run log.
The `foxglove-sdk` package (``pip install 'mission-runner[live]'``) speaks the protocol
(subprotocol ``foxglove.websocket.v1``); the channels, schema names and JSON Schemas are the
MCAP log's (:mod:`missions.telemetry.channels`), so a Foxglove layout made on a log works live.

The control loop never waits for it: the log hands over each message's JSON bytes (already
made for the file) and, for the camera, a reference to the newest frame; both go into bounded
slots (a full queue drops its oldest message) that one background thread publishes. That
thread compresses the newest frame to JPEG at most ``camera_hz`` times a second and skips the
frames it could not keep up with. A client that connects, stalls or disconnects only touches
that thread and the SDK's own per-client queues (which drop a slow client's oldest messages):
nothing flows back into the run.
"""

from __future__ import annotations

import base64
import collections
import threading
import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from missions.errors import UsageError
from missions.telemetry import channels as ch

DEFAULT_HOST = "127.0.0.1"
#: Messages queued for the publishing thread; past this the oldest are dropped (the run goes on).
QUEUE = 4096
#: Channels sent once at the start: sent again to each client that subscribes later.
LATCHED = (ch.RUN_START.topic, ch.WORLD.topic, ch.TREE.topic)
EVERY_INTERFACE = ("0.0.0.0", "::", "")

INSTALL_HINT = "--live needs the foxglove-sdk package: pip install 'mission-runner[live]' (or pip install foxglove-sdk)"


@dataclass(frozen=True)
class Address:
    host: str
    port: int

    @property
    def every_interface(self) -> bool:
        return self.host in EVERY_INTERFACE


def parse_address(text: str) -> Address:
    """``PORT`` (on localhost) or ``HOST:PORT`` (``[::1]:PORT`` for an IPv6 host)."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    host = host.strip("[]")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise UsageError(f"--live: expected [HOST:]PORT with a port from 0 to 65535, got {text!r}")
    return Address(host if sep else DEFAULT_HOST, number)


class LiveServer:
    """A Foxglove WebSocket server fed from the run log; ``put`` and ``frame`` never block."""

    def __init__(self, address: Address, *, name: str = "mission-runner", camera_hz: float = 15.0,
                 frame_width: int = 320, jpeg_quality: int = 70) -> None:
        try:
            import foxglove
        except ImportError:
            raise UsageError(INSTALL_HINT) from None
        self._foxglove = foxglove
        self.address = address
        self.camera_hz = camera_hz
        self.frame_width = frame_width
        self.jpeg_quality = jpeg_quality
        self._context = foxglove.Context()
        self._channels: dict[str, Any] = {}
        for channel in ch.ALL:
            schema = foxglove.Schema(name=channel.schema_name, encoding="jsonschema", data=channel.schema_bytes())
            self._channels[channel.topic] = foxglove.Channel(channel.topic, schema=schema, message_encoding="json",
                                                             context=self._context)
        self._queue: collections.deque[tuple[str, int, bytes]] = collections.deque(maxlen=QUEUE)
        self._latched: dict[str, tuple[int, bytes]] = {}
        self._resend: collections.deque[str] = collections.deque(maxlen=64)
        self._frame: tuple[np.ndarray, int, float, int] | None = None  # image, log ns, t, seq
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.published = 0
        self.frames_sent = 0
        self.dropped = 0
        outer = self

        class Listener(foxglove.ServerListener):  # type: ignore[misc, name-defined]
            def on_subscribe(self, client: Any, channel: Any) -> None:
                if channel.topic in LATCHED:
                    outer._resend.append(channel.topic)
                    outer._wake.set()

        try:
            self._server = foxglove.start_server(name=name, host=address.host or "0.0.0.0", port=address.port,
                                                 context=self._context, server_listener=Listener())
        except Exception as exc:  # the SDK's own error: port taken, bad host
            raise UsageError(f"--live {address.host}:{address.port}: cannot listen ({exc})") from None
        self.port = int(self._server.port)
        self._thread = threading.Thread(target=self._publish_loop, name="foxglove-live", daemon=True)
        self._thread.start()

    # ------------------------------------------------------- the run's side: never blocks

    def put(self, topic: str, log_ns: int, data: bytes) -> None:
        """One message of the run log (its JSON bytes), to publish soon."""
        if topic in LATCHED:
            self._latched[topic] = (log_ns, data)
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1
        self._queue.append((topic, log_ns, data))
        self._wake.set()

    def frame(self, image: np.ndarray, log_ns: int, t: float, seq: int) -> None:
        """The newest camera frame; an older one not yet sent is skipped."""
        self._frame = (image, log_ns, t, seq)
        self._wake.set()

    # ------------------------------------------------------------- the publishing thread

    def _publish_loop(self) -> None:
        last_frame = -float("inf")
        while not self._stop.is_set():
            self._wake.wait(0.05)
            self._wake.clear()
            try:
                self._drain()
                frame = self._frame
                if frame is not None and time.monotonic() - last_frame >= 1.0 / self.camera_hz:
                    self._frame = None
                    last_frame = time.monotonic()
                    self._send_frame(*frame)
            except Exception:  # a failing client or encoder must never reach the run
                continue
        self._drain()

    def _drain(self) -> None:
        while self._resend:
            topic = self._resend.popleft()
            if topic in self._latched:
                ns, data = self._latched[topic]
                self._channels[topic].log(data, log_time=ns)
        queue = self._queue
        while queue:
            topic, ns, data = queue.popleft()
            self._channels[topic].log(data, log_time=ns)
            self.published += 1

    def _send_frame(self, image: np.ndarray, ns: int, t: float, seq: int) -> None:
        h, w = image.shape[:2]
        width = min(self.frame_width, w)
        if width != w:
            image = cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            return
        message = {"timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}, "frame_id": "camera",
                   "data": base64.b64encode(jpeg.tobytes()).decode("ascii"), "format": "jpeg", "t": round(t, 6),
                   "seq": int(seq)}
        self._channels[ch.CAMERA.topic].log(message, log_time=ns)
        self.frames_sent += 1

    # ------------------------------------------------------------------------ ending

    def close(self, linger_s: float = 0.2) -> None:
        """Publish what is queued (the run's end), then stop serving. Idempotent."""
        if self._stop.is_set():
            return
        self._wake.set()
        deadline = time.monotonic() + linger_s
        while self._queue and time.monotonic() < deadline:
            time.sleep(0.005)
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=1.0)
        try:
            self._server.stop()
        except Exception:
            pass

    def listening_line(self) -> str:
        return listening_line(self.address, self.port)


def listening_line(address: Address, port: int) -> str:
    """Where the server listens, and a warning when that is every network interface."""
    host = address.host or "0.0.0.0"
    shown = f"[{host}]" if ":" in host else host
    line = f"live: Foxglove WebSocket on ws://{shown}:{port}"
    if address.every_interface:
        return line + " - listening on EVERY network interface: anyone who can reach this machine can watch"
    if host in ("127.0.0.1", "localhost", "::1"):
        return line + " (localhost only; --live 0.0.0.0:PORT to serve the network)"
    return line
