"""The device side of Protocol 2.0, written independently of hal.real.dynamixel on purpose."""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
STATUS = 0x55
BROADCAST = 0xFE


def crc16_bitwise(data: bytes) -> int:
    """CRC-16, polynomial 0x8005, initial 0, MSB first, one bit at a time."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def add_stuffing(body: bytes) -> bytes:
    out = bytearray()
    for byte in body:
        out.append(byte)
        if byte == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def remove_stuffing(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if body[i] == 0xFD and i >= 2 and body[i - 2] == 0xFF and body[i - 1] == 0xFF \
                and i + 1 < len(body) and body[i + 1] == 0xFD:
            i += 1  # drop the stuffing byte
        i += 1
    return bytes(out)


def status_packet(device_id: int, error: int, params: bytes = b"") -> bytes:
    body = add_stuffing(bytes([STATUS, error]) + params)
    length = len(body) + 2
    head = HEADER + bytes([device_id, length & 0xFF, length >> 8]) + body
    crc = crc16_bitwise(head)
    return head + bytes([crc & 0xFF, crc >> 8])


@dataclass(frozen=True)
class Received:
    """One instruction packet as the device received it."""

    time: float
    raw: bytes
    device_id: int
    instruction: int
    params: bytes
    crc_ok: bool


def split_packets(buffer: bytearray, now: float) -> list[Received]:
    """Take every complete packet off the front of ``buffer``."""
    out = []
    while True:
        start = buffer.find(HEADER)
        if start < 0:
            del buffer[: max(0, len(buffer) - 3)]
            return out
        del buffer[:start]
        if len(buffer) < 7:
            return out
        length = buffer[5] | (buffer[6] << 8)
        if len(buffer) < 7 + length:
            return out
        raw = bytes(buffer[: 7 + length])
        del buffer[: 7 + length]
        crc_ok = crc16_bitwise(raw[:-2]) == (raw[-2] | (raw[-1] << 8))
        body = remove_stuffing(raw[7:-2])
        out.append(Received(now, raw, raw[4], body[0] if body else -1, bytes(body[1:]), crc_ok))
