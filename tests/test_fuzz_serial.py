"""Garbage on the serial line: random bytes, truncated and oversized packets, against the
DYNAMIXEL Protocol 2.0 parser (hal.real.dynamixel.protocol) and the link that uses it, the
latter on a pseudo-terminal with an emulated device that answers with the garbage.

The promise: the parser only ever returns packets whose CRC is right or raises
CorruptPacket, keeps a bounded buffer and finds every real packet between noise; the link
only ever returns a real answer or raises a CommunicationError within its deadline, and
talks normally again as soon as the device does.
"""

from __future__ import annotations

import time

import pytest
from emulators.pty_device import PtyDevice
from emulators.wire import Received, crc16_bitwise, status_packet
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hal.real.dynamixel.errors import CorruptPacket
from hal.real.dynamixel.link import DynamixelLink
from hal.real.dynamixel.protocol import MAX_LENGTH, Packet, PacketReader
from missions.errors import CommunicationError

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
MODEL, FIRMWARE = 1020, 46  # an XM430-W350's ping answer


def crc_ok(raw: bytes) -> bool:
    return crc16_bitwise(raw[:-2]) == (raw[-2] | (raw[-1] << 8))


def drain(reader: PacketReader, limit: int) -> tuple[list[Packet], int]:
    """Every packet the reader can give now, and how many CorruptPacket it raised on the way."""
    packets, corrupt = [], 0
    for _ in range(limit + 2):  # each call consumes bytes or stops: more calls would mean a loop
        try:
            packet = reader.next_packet()
        except CorruptPacket:
            corrupt += 1
            continue
        if packet is None:
            return packets, corrupt
        packets.append(packet)
    raise AssertionError("next_packet() neither returned None nor consumed the buffer")


def chunks(data: bytes, sizes: list[int]) -> list[bytes]:
    out, i = [], 0
    for size in sizes or [len(data) or 1]:
        out.append(data[i:i + size])
        i += size
    if i < len(data):
        out.append(data[i:])
    return out


# ------------------------------------------------------------------- parser


@FUZZ
@given(st.binary(max_size=3000), st.lists(st.integers(1, 97), max_size=40))
def test_random_bytes_give_only_checked_packets_or_corrupt_packet_errors(data: bytes, sizes: list[int]) -> None:
    reader = PacketReader()
    for chunk in chunks(data, sizes):
        reader.feed(chunk)
        packets, _ = drain(reader, len(data))
        assert all(crc_ok(p.raw) for p in packets)
        assert reader.pending <= 7 + MAX_LENGTH  # at most one packet's worth waits for its end


statuses = st.tuples(st.integers(0, 252), st.integers(0, 0xFF),
                     st.binary(max_size=40) | st.just(b"\xff\xff\xfd\xff\xff\xfd"))
noise = st.binary(max_size=60).map(lambda b: b.replace(b"\xff", b"\x00"))  # no 0xFF: cannot start a header


@FUZZ
@given(st.lists(st.tuples(noise, statuses), min_size=1, max_size=6), st.lists(st.integers(1, 29), max_size=60))
def test_every_packet_between_noise_is_read_in_order(stream: list[tuple[bytes, tuple[int, int, bytes]]],
                                                     sizes: list[int]) -> None:
    wire = b"".join(junk + status_packet(*s) for junk, s in stream)
    reader, got = PacketReader(), []
    for chunk in chunks(wire, sizes):
        reader.feed(chunk)
        packets, corrupt = drain(reader, len(wire))
        assert corrupt == 0
        got += packets
    assert [(p.device_id, p.error, p.params) for p in got] == [s for _, s in stream]


@FUZZ
@given(st.integers(MAX_LENGTH + 1, 0xFFFF), st.integers(0, 2), noise, statuses)
def test_an_impossible_length_is_skipped_and_the_next_packet_still_reads(length: int, lost: int, junk: bytes,
                                                                       status: tuple[int, int, bytes]) -> None:
    """An oversized length field (line noise after a header) must not swallow what follows."""
    fake = b"\xff\xff\xfd\x00\x01" + length.to_bytes(2, "little")
    reader = PacketReader()
    reader.feed(fake + junk + status_packet(*status))
    packets, _ = drain(reader, 10_000)
    assert [(p.device_id, p.error, p.params) for p in packets] == [status]


@FUZZ
@given(statuses, st.data())
def test_a_truncated_packet_then_silence_leaves_nothing_but_a_partial_packet(status: tuple[int, int, bytes],
                                                                           data: st.DataObject) -> None:
    wire = status_packet(*status)
    cut = data.draw(st.integers(0, len(wire) - 1))
    reader = PacketReader()
    reader.feed(wire[:cut])
    assert drain(reader, len(wire)) == ([], 0)
    assert reader.pending <= cut


# --------------------------------------------------------------------- link


class GarbageDevice(PtyDevice):
    """A one-motor bus (ID 1) that answers the next requests with scripted bytes, then normally."""

    def __init__(self) -> None:
        super().__init__()
        self.script: list[bytes] = []

    def ids_for(self, device_id: int) -> list[int]:
        return [1] if device_id in (1, 0xFE) else []

    def handle(self, packet: Received) -> list[tuple[int, int, bytes]]:
        return [(1, 0, MODEL.to_bytes(2, "little") + bytes([FIRMWARE]))] if packet.device_id in (1, 0xFE) else []

    def _answer(self, packet: Received) -> list[bytes]:
        with self.lock:
            if self.script:
                reply = self.script.pop(0)
                return [reply] if reply else []
        return super()._answer(packet)


@pytest.fixture(scope="module")
def bus():
    device = GarbageDevice().start()
    link = DynamixelLink(device.path, timeout_s=0.03, retries=2)
    link.open()
    yield device, link
    link.close()
    device.stop()


good_ping = status_packet(1, 0, MODEL.to_bytes(2, "little") + bytes([FIRMWARE]))
replies = st.one_of(
    st.binary(min_size=1, max_size=200),  # line noise
    st.integers(0, len(good_ping) - 1).map(lambda k: good_ping[:k]),  # truncated
    st.integers(MAX_LENGTH + 1, 0xFFFF).map(lambda n: good_ping[:5] + n.to_bytes(2, "little") + good_ping[7:]),
    st.integers(8, 4000).map(lambda n: good_ping[:5] + n.to_bytes(2, "little") + good_ping[7:]),  # waits in vain
    st.integers(0, len(good_ping) - 1).map(lambda k: good_ping[:k] + bytes([good_ping[k] ^ 0x10]) + good_ping[k + 1:]),
    st.just(status_packet(2, 0, b"\x00\x00\x00")),  # someone else answers
    st.just(status_packet(1, 0, b"\x01")),  # the right device, the wrong length
    st.binary(max_size=30).map(lambda b: good_ping + b),  # the answer, then noise
    st.binary(max_size=30).map(lambda b: b.replace(b"\xff", b"") + good_ping),  # noise, then the answer
)


@settings(max_examples=30, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(replies, min_size=1, max_size=3))
def test_the_link_answers_or_raises_a_communication_error_in_time_then_recovers(bus, script: list[bytes]) -> None:
    device, link = bus
    with device.lock:
        device.script = list(script) + [b""] * (link.retries + 1 - len(script))  # garbage for every attempt
    deadline = (link.retries + 1) * (link.timeout_s + 0.05) + 0.5
    t0 = time.monotonic()
    try:
        assert link.ping(1) == (MODEL, FIRMWARE)  # the answer was in there after all
    except CommunicationError:
        pass
    assert time.monotonic() - t0 < deadline
    with device.lock:
        device.script = []
    assert link.ping(1) == (MODEL, FIRMWARE)  # and it talks normally at once
