"""A Protocol 2.0 device on a pseudo-terminal, with a recording and fault injection.

The code under test opens :attr:`PtyDevice.path` like any serial port. The emulator keeps
the slave end open itself, so the port survives the client closing and reopening it.
``unplug()`` closes the pty (the client's reads and writes fail, as when a USB cable is
pulled); with a ``link_path`` (a stable name like /dev/ttyACM0, here a symlink),
``replug()`` brings the port back under the same name.
"""

from __future__ import annotations

import abc
import os
import select
import threading
import time
import tty
from pathlib import Path

from emulators.wire import Received, split_packets, status_packet

TICK_S = 0.02  # the firmware's control cycle


class PtyDevice(abc.ABC):
    """Base class: subclasses answer packets in :meth:`handle` and run :meth:`cycle` every 20 ms."""

    #: A packet with a bad CRC addressed to one device gets a CRC Error status (a DYNAMIXEL
    #: motor); False: it is dropped unanswered (Dynamixel2Arduino's slave, the OpenCR).
    answers_bad_crc = True

    def __init__(self, *, link_path: str | Path | None = None) -> None:
        self.link_path = Path(link_path) if link_path is not None else None
        self.received: list[Received] = []
        self.lock = threading.RLock()
        # fault injection (set from tests)
        self.silent = False          # answer nothing
        self.drop_replies = 0        # do not answer the next N packets
        self.corrupt_replies = 0     # send the next N replies with a broken CRC
        self.corrupt_all = False     # every reply with a broken CRC
        self.error_replies: list[int] = []  # error numbers for the next replies, in order
        self.late_replies = 0        # hold the next N answers back and send each just before the next answer
        self._late: list[bytes] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._buffer = bytearray()
        self._master = -1
        self._slave = -1
        self._open_pty()

    # ----------------------------------------------------------------- pty

    def _open_pty(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.slave_name = os.ttyname(self._slave)
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.slave_name)
            tmp.replace(self.link_path)

    @property
    def path(self) -> str:
        return str(self.link_path) if self.link_path is not None else self.slave_name

    def unplug(self) -> None:
        """The USB cable is pulled: the port disappears and open handles fail."""
        with self.lock:
            if self.link_path is not None:
                self.link_path.unlink(missing_ok=True)
            master, slave, self._master, self._slave = self._master, self._slave, -1, -1
            for fd in (master, slave):
                if fd >= 0:
                    os.close(fd)
            self._buffer.clear()

    def replug(self) -> None:
        with self.lock:
            if self._master < 0:
                self._open_pty()

    @property
    def plugged(self) -> bool:
        return self._master >= 0

    # ------------------------------------------------------------- running

    def start(self) -> "PtyDevice":
        self._thread = threading.Thread(target=self._run, name=type(self).__name__, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.unplug()
        if self.link_path is not None:
            self.link_path.with_name(self.link_path.name + ".new").unlink(missing_ok=True)

    def __enter__(self) -> "PtyDevice":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        next_cycle = time.monotonic()
        while not self._stop.is_set():
            master = self._master
            timeout = max(0.0, next_cycle - time.monotonic())
            if master < 0:
                self._stop.wait(timeout or TICK_S)
            else:
                try:
                    ready, _, _ = select.select([master], [], [], timeout)
                except (OSError, ValueError):
                    ready = []
                if ready:
                    try:
                        data = os.read(master, 4096)
                    except OSError:
                        data = b""
                    if data:
                        self._on_bytes(data)
            now = time.monotonic()
            if now >= next_cycle:
                with self.lock:
                    self.cycle(now)
                next_cycle = max(next_cycle + TICK_S, now)

    def _on_bytes(self, data: bytes) -> None:
        with self.lock:
            self._buffer += data
            for packet in split_packets(self._buffer, time.monotonic()):
                self.received.append(packet)
                replies = self._answer(packet)
                for reply in replies:
                    self._send(reply)

    def _answer(self, packet: Received) -> list[bytes]:
        if self.silent:
            return []
        if not packet.crc_ok:
            ids = self.ids_for(packet.device_id)
            return [status_packet(ids[0], 0x03)] if len(ids) == 1 and self.answers_bad_crc else []
        answers = self.handle(packet)
        if not answers:
            return []
        if self.drop_replies > 0:
            self.drop_replies -= 1
            return []
        out = []
        for device_id, error, params in answers:
            if self.error_replies:
                error = self.error_replies.pop(0)
            reply = status_packet(device_id, error, params)
            if self.corrupt_all or self.corrupt_replies > 0:
                self.corrupt_replies = max(0, self.corrupt_replies - 1)
                reply = reply[:-1] + bytes([reply[-1] ^ 0x5A])
            out.append(reply)
        out, self._late = self._late + out, []
        if self.late_replies > 0:  # a device too busy to answer in time: the answer comes with the next one
            self.late_replies -= 1
            out, self._late = [], out
        return out

    def _send(self, data: bytes) -> None:
        if self._master >= 0:
            try:
                os.write(self._master, data)
            except OSError:
                pass

    # -------------------------------------------------------- subclass API

    @abc.abstractmethod
    def ids_for(self, device_id: int) -> list[int]:
        """IDs on this bus addressed by ``device_id`` (broadcast: all of them)."""

    @abc.abstractmethod
    def handle(self, packet: Received) -> list[tuple[int, int, bytes]]:
        """Apply one good packet; return the (id, error, params) of each status packet to send."""

    def cycle(self, now: float) -> None:
        """The device's periodic behaviour (every 20 ms)."""

    # ---------------------------------------------------------- recordings

    def packets(self, instruction: int | None = None) -> list[Received]:
        with self.lock:
            return [p for p in self.received if instruction is None or p.instruction == instruction]

    def clear_recording(self) -> None:
        with self.lock:
            self.received.clear()
