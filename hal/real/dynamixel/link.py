"""A DYNAMIXEL Protocol 2.0 link over a serial port: one transaction at a time, checked.

The port is opened with ``serial.serial_for_url``, so a device path, ``spy://`` (wire
dump) or any other pyserial URL works. Every transaction flushes stale input, sends one
instruction packet and waits a bounded time for the status packet(s). Timeouts and
corrupt packets are retried a bounded number of times; an error status from the device
is not (the device has deliberately said no). A lock makes the link safe to share
between the control loop and the watchdog thread.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Callable, Iterable, Mapping

import serial

from hal.errors import CommunicationError
from hal.real.dynamixel.errors import CorruptPacket, PacketTimeout, PortLost
from hal.real.dynamixel.protocol import (
    BROADCAST_ID,
    Instruction,
    Packet,
    PacketReader,
    check_status,
    encode_instruction,
    pack_int,
    read_params,
    sync_read_params,
    sync_write_params,
    unpack_int,
    write_params,
)

SerialFactory = Callable[..., Any]

try:  # termios.error (an EIO from tcflush on a vanished port) is not an OSError
    import termios

    PORT_ERRORS: tuple[type[BaseException], ...] = (serial.SerialException, OSError, termios.error)
except ImportError:  # not POSIX
    PORT_ERRORS = (serial.SerialException, OSError)


class DynamixelLink:
    """Ping, read and write DYNAMIXEL devices on one serial port."""

    def __init__(
        self,
        port: str,
        *,
        baudrate: int = 1_000_000,
        timeout_s: float = 0.05,
        retries: int = 2,
        serial_for_url: SerialFactory = serial.serial_for_url,
    ) -> None:
        self.port = port
        self.baudrate = baudrate
        self.timeout_s = timeout_s
        self.retries = retries
        self._serial_for_url = serial_for_url
        self._serial: Any = None
        self._reader = PacketReader()
        self._lock = threading.RLock()
        #: Transactions that needed a retry, and failed attempts in total (diagnostics).
        self.retried = 0
        self.failed_attempts = 0

    # ------------------------------------------------------------- lifecycle

    @property
    def is_open(self) -> bool:
        return self._serial is not None

    def open(self) -> None:
        with self._lock:
            if self._serial is not None:
                return
            try:
                # a short read timeout: transactions loop on their own deadline
                self._serial = self._serial_for_url(
                    self.port, baudrate=self.baudrate, timeout=0.002, write_timeout=max(self.timeout_s, 0.1)
                )
            except (*PORT_ERRORS, ValueError) as exc:
                raise PortLost(f"cannot open serial port {self.port}: {_reason(exc)}") from None
            self._reader.clear()

    def close(self) -> None:
        with self._lock:
            port, self._serial = self._serial, None
            if port is not None:
                try:
                    port.close()
                except PORT_ERRORS:
                    pass

    def __enter__(self) -> "DynamixelLink":
        self.open()
        return self

    def __exit__(self, *exc: object) -> bool:
        self.close()
        return False

    # ---------------------------------------------------------- transactions

    def transact(self, device_id: int, instruction: int, params: bytes = b"", *, replies: int = 1,
                 reply_ids: Iterable[int] | None = None, reply_length: int | None = None) -> list[Packet]:
        """Send one instruction and collect ``replies`` status packets, with bounded retries.

        ``reply_ids`` lists who must answer, in order (default: ``device_id``). The packets
        are returned unchecked for errors; the typed helpers below check them. ``reply_length``:
        the data bytes a clean answer carries; a clean status packet with another count is a late
        answer to an earlier, timed-out attempt (a busy line or device), and is passed over.
        """
        ids = list(reply_ids) if reply_ids is not None else [device_id] * replies
        packet = encode_instruction(device_id, instruction, params)
        name = _instruction_name(instruction)
        last: CommunicationError | None = None
        with self._lock:
            for attempt in range(self.retries + 1):
                try:
                    result = self._exchange(packet, ids, reply_length)
                except (PacketTimeout, CorruptPacket) as exc:
                    last = exc
                    self.failed_attempts += 1
                    continue
                if attempt:
                    self.retried += 1
                return result
        attempts = self.retries + 1
        raise type(last)(f"{name} to ID {device_id} on {self.port}: {last} "  # type: ignore[misc]
                         f"({attempts} attempt{'s' if attempts > 1 else ''})")

    def send_only(self, device_id: int, instruction: int, params: bytes = b"") -> None:
        """Send an instruction that gets no status packet (broadcast, sync write)."""
        packet = encode_instruction(device_id, instruction, params)
        with self._lock:
            self._write(packet)

    def _exchange(self, packet: bytes, ids: list[int], reply_length: int | None = None) -> list[Packet]:
        port = self._port()
        try:
            port.reset_input_buffer()
        except PORT_ERRORS as exc:
            self._lost(exc)
        self._reader.clear()
        self._write(packet)
        deadline = time.monotonic() + self.timeout_s
        out: list[Packet] = []
        while len(out) < len(ids):
            got = self._reader.next_packet()  # may raise CorruptPacket
            if got is not None:
                expected = ids[len(out)]
                if got.is_status and reply_length is not None and not got.error_number and len(got.params) != reply_length:
                    continue  # a late answer to an attempt that timed out: not this one's
                if got.is_status and got.device_id == expected:
                    out.append(got)
                elif got.is_status:
                    raise CorruptPacket(f"status packet from ID {got.device_id} while waiting for ID {expected}")
                continue  # an instruction packet echoed back (half-duplex adapters): skip it
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                waiting = ids[len(out)]
                raise PacketTimeout(f"no status packet from ID {waiting} within {self.timeout_s * 1000:.0f} ms")
            try:
                chunk = port.read(max(1, port.in_waiting))
            except PORT_ERRORS as exc:
                self._lost(exc)
            if chunk:
                self._reader.feed(chunk)
        return out

    def _write(self, packet: bytes) -> None:
        port = self._port()
        try:
            port.write(packet)
            port.flush()
        except PORT_ERRORS as exc:
            self._lost(exc)

    def _port(self) -> Any:
        if self._serial is None:
            raise PortLost(f"serial port {self.port} is not open")
        return self._serial

    def _lost(self, exc: BaseException) -> None:
        self.close()
        raise PortLost(f"serial port {self.port} failed: {_reason(exc)} (USB cable unplugged?)") from None

    # ------------------------------------------------------------ operations

    def ping(self, device_id: int) -> tuple[int, int]:
        """(model number, firmware version) of ``device_id``."""
        (status,) = self.transact(device_id, Instruction.PING, reply_length=3)
        check_status(status, device_id, allow_alert=True)  # (a clean answer of another length was passed over)
        return unpack_int(status.params[:2]), status.params[2]

    def read(self, device_id: int, address: int, length: int, *, allow_alert: bool = False) -> bytes:
        (status,) = self.transact(device_id, Instruction.READ, read_params(address, length), reply_length=length)
        check_status(status, device_id, allow_alert=allow_alert)  # (a clean answer of another length was passed over)
        return status.params

    def read_int(self, device_id: int, address: int, size: int, *, signed: bool = False,
                 allow_alert: bool = False) -> int:
        return unpack_int(self.read(device_id, address, size, allow_alert=allow_alert), signed=signed)

    def write(self, device_id: int, address: int, data: bytes, *, allow_alert: bool = False) -> None:
        (status,) = self.transact(device_id, Instruction.WRITE, write_params(address, data), reply_length=0)
        check_status(status, device_id, allow_alert=allow_alert)

    def write_int(self, device_id: int, address: int, value: int, size: int, *, allow_alert: bool = False) -> None:
        self.write(device_id, address, pack_int(value, size), allow_alert=allow_alert)

    def sync_write(self, address: int, length: int, data_by_id: Mapping[int, bytes]) -> None:
        """One Sync Write (0x83) to several devices; devices send no status packet."""
        self.send_only(BROADCAST_ID, Instruction.SYNC_WRITE, sync_write_params(address, length, data_by_id))

    def sync_read(self, address: int, length: int, ids: Iterable[int], *,
                  allow_alert: bool = False) -> dict[int, bytes]:
        """One Sync Read (0x82); every device answers in the order listed."""
        ids = list(ids)
        replies = self.transact(BROADCAST_ID, Instruction.SYNC_READ, sync_read_params(address, length, ids),
                                reply_ids=ids, reply_length=length)
        out: dict[int, bytes] = {}
        for device_id, status in zip(ids, replies):
            check_status(status, device_id, allow_alert=allow_alert)  # (answers of another length were passed over)
            out[device_id] = status.params
        return out


def _instruction_name(instruction: int) -> str:
    try:
        return Instruction(instruction).name.replace("_", " ").lower()
    except ValueError:
        return f"instruction {instruction:#04x}"


def _reason(exc: BaseException) -> str:
    """The operating system's words (pyserial repeats the port name and errno around them)."""
    errno = getattr(exc, "errno", None)
    if isinstance(errno, int):
        return os.strerror(errno)
    return str(exc) or type(exc).__name__
