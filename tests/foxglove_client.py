"""A minimal Foxglove WebSocket client (protocol foxglove.websocket.v1) over the `websockets` package.

Used by tests/test_live.py in-process, and as a child process that a test kills mid-run:
``python tests/foxglove_client.py ws://127.0.0.1:PORT /belief /camera/compressed``.
"""

from __future__ import annotations

import json
import struct
import sys
import time
from typing import Any

from websockets.sync.client import ClientConnection, connect

#: The protocol's names: foxglove-sdk >= 0.x speaks it as foxglove.sdk.v1 (the same messages as
#: foxglove.websocket.v1, which older servers and the Foxglove app also accept).
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01


class FoxgloveClient:
    def __init__(self, url: str, *, timeout_s: float = 10.0, max_queue: int | None = 16) -> None:
        self.ws: ClientConnection = connect(url, subprotocols=SUBPROTOCOLS, open_timeout=timeout_s,
                                            max_queue=max_queue, max_size=None).__enter__()
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self.server_info: dict[str, Any] | None = None
        self._subs: dict[int, str] = {}

    def wait_for_channels(self, topics: list[str], timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not all(t in self.channels for t in topics):
            self._handle(self.ws.recv(timeout=max(0.01, deadline - time.monotonic())))

    def subscribe(self, *topics: str) -> None:
        self.wait_for_channels(list(topics))
        subs = []
        for topic in topics:
            sub_id = len(self._subs) + 1
            self._subs[sub_id] = topic
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def messages(self, timeout_s: float):
        """(topic, log time ns, decoded JSON) of each message until the server closes or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                raw = self.ws.recv(timeout=max(0.01, deadline - time.monotonic()))
            except TimeoutError:
                return
            except Exception:  # the server stopped: the run ended
                return
            decoded = self._handle(raw)
            if decoded is not None:
                yield decoded

    def _handle(self, raw: Any) -> tuple[str, int, Any] | None:
        if isinstance(raw, str):
            msg = json.loads(raw)
            if msg.get("op") == "serverInfo":
                self.server_info = msg
            elif msg.get("op") == "advertise":
                for channel in msg["channels"]:
                    self.channels[channel["topic"]] = channel
            return None
        if raw[0] != MESSAGE_DATA:
            return None
        sub_id, log_ns = struct.unpack_from("<IQ", raw, 1)
        return self._subs.get(sub_id, "?"), log_ns, json.loads(raw[13:])

    def close(self) -> None:
        self.ws.close()


if __name__ == "__main__":
    client = FoxgloveClient(sys.argv[1])
    client.subscribe(*sys.argv[2:])
    for count, _ in enumerate(client.messages(120.0), start=1):
        if count == 1:
            print("receiving", flush=True)
