"""DYNAMIXEL Protocol 2.0 packets: building, byte stuffing, framing and checking. No I/O.

Instruction packet: ``FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H``;
a status packet has ``INST = 0x55`` followed by an error byte. LEN counts everything after
itself. Inside INST..PARAM every ``FF FF FD`` is sent as ``FF FF FD FD`` (byte stuffing),
so a header can never appear inside a packet; the CRC covers the stuffed bytes.
Source: the ROBOTIS e-manual, Protocol 2.0 (emanual.robotis.com/docs/en/dxl/protocol2/).
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import Iterable, Mapping

from hal.real.dynamixel.crc import crc16
from hal.real.dynamixel.errors import CorruptPacket, HardwareAlert, StatusError

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 252
#: Longest LEN we accept while framing; anything longer is line noise, not a packet.
MAX_LENGTH = 4096

_STUFF_FROM = b"\xff\xff\xfd"
_STUFF_TO = b"\xff\xff\xfd\xfd"


class Instruction(enum.IntEnum):
    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93
    FAST_BULK_READ = 0x9A


#: Bit 7 of the status error byte: the device has latched a hardware fault.
ALERT = 0x80

#: Error numbers (bits 0-6 of the status error byte).
ERROR_NAMES = {
    1: "result fail",
    2: "instruction error (instruction not supported)",
    3: "CRC error",
    4: "data range error",
    5: "data length error",
    6: "data limit error",
    7: "access error (read-only or undefined address, or EEPROM written with torque on)",
}


def stuff(body: bytes) -> bytes:
    """Insert the stuffing byte after every ``FF FF FD`` (the pattern cannot overlap itself)."""
    return body.replace(_STUFF_FROM, _STUFF_TO)


def unstuff(body: bytes) -> bytes:
    return body.replace(_STUFF_TO, _STUFF_FROM)


def _frame(device_id: int, body: bytes) -> bytes:
    stuffed = stuff(body)
    head = HEADER + bytes([device_id]) + struct.pack("<H", len(stuffed) + 2) + stuffed
    return head + struct.pack("<H", crc16(head))


def encode_instruction(device_id: int, instruction: int, params: bytes = b"") -> bytes:
    """The bytes of one instruction packet, stuffed, with its CRC."""
    if not (0 <= device_id <= MAX_ID or device_id == BROADCAST_ID):
        raise ValueError(f"DYNAMIXEL ID must be 0..{MAX_ID} or {BROADCAST_ID} (broadcast), got {device_id}")
    return _frame(device_id, bytes([instruction]) + bytes(params))


def encode_status(device_id: int, error: int, params: bytes = b"") -> bytes:
    """The bytes of one status packet (what a device sends back)."""
    return _frame(device_id, bytes([Instruction.STATUS, error]) + bytes(params))


# ------------------------------------------------------------------ parameters


def read_params(address: int, length: int) -> bytes:
    return struct.pack("<HH", address, length)


def write_params(address: int, data: bytes) -> bytes:
    return struct.pack("<H", address) + bytes(data)


def sync_read_params(address: int, length: int, ids: Iterable[int]) -> bytes:
    return struct.pack("<HH", address, length) + bytes(ids)


def sync_write_params(address: int, length: int, data_by_id: Mapping[int, bytes]) -> bytes:
    out = bytearray(struct.pack("<HH", address, length))
    for device_id, data in data_by_id.items():
        if len(data) != length:
            raise ValueError(f"sync write of {length} bytes: ID {device_id} has {len(data)}")
        out.append(device_id)
        out += data
    return bytes(out)


def pack_int(value: int, size: int) -> bytes:
    """Little-endian two's complement of ``value`` in ``size`` (1, 2 or 4) bytes."""
    if not -(1 << (8 * size - 1)) <= value < (1 << (8 * size)):
        raise ValueError(f"{value} does not fit in {size} byte(s)")
    return (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def unpack_int(data: bytes, *, signed: bool = False) -> int:
    return int.from_bytes(data, "little", signed=signed)


# --------------------------------------------------------------------- framing


@dataclass(frozen=True)
class Packet:
    """One framed packet. For a status packet ``error`` is the error byte and ``params``
    the data after it; for an instruction packet ``error`` is None."""

    device_id: int
    instruction: int
    params: bytes
    error: int | None
    raw: bytes

    @property
    def is_status(self) -> bool:
        return self.instruction == Instruction.STATUS

    @property
    def alert(self) -> bool:
        return self.error is not None and bool(self.error & ALERT)

    @property
    def error_number(self) -> int:
        return 0 if self.error is None else self.error & 0x7F


class PacketReader:
    """Splits a byte stream into packets.

    ``feed`` bytes as they arrive, then call ``next_packet`` until it returns None. Bytes
    before a header are skipped. A packet whose CRC does not match raises
    :class:`CorruptPacket` once, and its bytes are dropped so reading can go on.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()

    def feed(self, data: bytes) -> None:
        self._buffer += data

    def clear(self) -> None:
        self._buffer.clear()

    @property
    def pending(self) -> int:
        return len(self._buffer)

    def next_packet(self) -> Packet | None:
        buf = self._buffer
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # keep a possible partial header at the end
                keep = next((k for k in (3, 2, 1) if buf.endswith(HEADER[:k])), 0)
                del buf[: len(buf) - keep]
                return None
            if start:
                del buf[:start]
            if len(buf) < 7:
                return None
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > MAX_LENGTH:
                del buf[:1]  # not a real header: resynchronise
                continue
            total = 7 + length
            if len(buf) < total:
                return None
            raw = bytes(buf[:total])
            del buf[:total]
            expected = crc16(raw[:-2])
            received = raw[-2] | (raw[-1] << 8)
            if expected != received:
                raise CorruptPacket(
                    f"packet from ID {raw[4]} has CRC {received:#06x}, expected {expected:#06x} (line noise?)"
                )
            body = unstuff(raw[7:-2])
            instruction = body[0]
            if instruction == Instruction.STATUS:
                if len(body) < 2:
                    raise CorruptPacket(f"status packet from ID {raw[4]} has no error byte")
                return Packet(raw[4], instruction, bytes(body[2:]), body[1], raw)
            return Packet(raw[4], instruction, bytes(body[1:]), None, raw)


def decode(data: bytes) -> Packet:
    """Exactly one packet from ``data`` (tests and logs)."""
    reader = PacketReader()
    reader.feed(data)
    packet = reader.next_packet()
    if packet is None or reader.pending:
        raise CorruptPacket(f"expected exactly one packet in {data.hex(' ')}")
    return packet


def check_status(packet: Packet, device_id: int, *, allow_alert: bool = False) -> Packet:
    """Raise unless ``packet`` is a clean status packet from ``device_id``.

    An error number raises :class:`StatusError`; the Alert bit raises
    :class:`HardwareAlert` unless ``allow_alert`` (used to read the fault register itself).
    """
    if not packet.is_status:
        raise CorruptPacket(f"expected a status packet from ID {device_id}, got instruction {packet.instruction:#04x}")
    if packet.device_id != device_id:
        raise CorruptPacket(f"expected a status packet from ID {device_id}, got one from ID {packet.device_id}")
    number = packet.error_number
    if number:
        name = ERROR_NAMES.get(number, f"unknown error {number}")
        raise StatusError(f"ID {device_id} answered with error {number}: {name}", device_id=device_id, error=number)
    if packet.alert and not allow_alert:
        raise HardwareAlert(
            f"ID {device_id} reports a hardware alert (status Alert bit set); its Hardware Error Status "
            "says why, and a motor in this state has switched its torque off until rebooted",
            device_id=device_id,
        )
    return packet
