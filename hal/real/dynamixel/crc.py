"""The CRC-16 of DYNAMIXEL Protocol 2.0.

Polynomial 0x8005 (x^16 + x^15 + x^2 + 1), initial value 0, no reflection, no final XOR;
computed over the stuffed packet from the first header byte to the last parameter and
sent low byte first. A table makes it one lookup per byte, as in ROBOTIS's SDK.
"""

from __future__ import annotations

POLYNOMIAL = 0x8005


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = (crc << 1) ^ POLYNOMIAL if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _make_table()


def crc16(data: bytes, crc: int = 0) -> int:
    """CRC of ``data``, continuing from ``crc`` (0 for a fresh packet)."""
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ _TABLE[((crc >> 8) ^ byte) & 0xFF]
    return crc
