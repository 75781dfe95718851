"""ROBOTIS's own ``dynamixel-sdk`` as an oracle for our Protocol 2.0 bytes and our emulators.

Two independent implementations agreeing is the check: the packets our codec builds are the
bytes the SDK's Protocol2PacketHandler builds, the status packets we frame parse in the SDK's
``rxPacket`` (CRC, byte stuffing, error byte), and what the SDK frames decodes with our
``PacketReader``. Then the SDK's client (its PortHandler on the emulator's pseudo-terminal)
talks to our XM430 and OpenCR emulators as it would to the real devices.

Where the two disagree, the SDK was checked against the e-manual and is the one that is off
(dynamixel-sdk 4.1.0, the same in DynamixelSDK main): its ``txPacket`` calls ``addStuffing``
but drops the result whenever stuffing lengthens the packet (``addStuffing`` rebinds its
argument to a new list), so it sends ``FF FF FD`` in a parameter unstuffed; and its
in-place ``removeStuffing`` reads bytes it has already shifted, which garbles a few rare
payloads (found here: ``FF FF FD FF FD FD``). The tests below hold our bytes to the SDK's
own ``addStuffing``/``updateCRC`` there, and say so.
"""

from __future__ import annotations

import itertools
import struct
import time

import pytest
from emulators.opencr import OpenCREmulator
from emulators.rig import wait_for
from emulators.xm430 import XM430PairEmulator
from hypothesis import given, settings
from hypothesis import strategies as st

dynamixel_sdk = pytest.importorskip("dynamixel_sdk")
from dynamixel_sdk import (  # noqa: E402
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkRead,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)
from dynamixel_sdk import port_handler as sdk_port_handler  # noqa: E402

from hal.real.dynamixel.crc import crc16  # noqa: E402
from hal.real.dynamixel.protocol import (  # noqa: E402
    HEADER,
    Instruction,
    PacketReader,
    decode,
    encode_instruction,
    encode_status,
    pack_int,
    read_params,
    sync_read_params,
    sync_write_params,
    unstuff,
    write_params,
)

STUFFED = b"\xff\xff\xfd\xfd"


class FakePort:
    """The PortHandler methods Protocol2PacketHandler calls, over two byte buffers: what the
    SDK writes is kept in ``written``; ``reply`` is what it reads back (then it times out)."""

    def __init__(self, reply: bytes = b"") -> None:
        self.is_using = False
        self.written = b""
        self.incoming = bytearray(reply)

    def clearPort(self) -> None:
        pass  # the reply stands for bytes that arrive after the instruction went out

    def writePort(self, packet) -> int:
        self.written += bytes(packet)
        return len(packet)

    def readPort(self, length: int) -> bytes:
        out = bytes(self.incoming[:length])
        del self.incoming[:length]
        return out

    def getBaudRate(self) -> int:
        return 1_000_000

    def setPacketTimeout(self, packet_length: int) -> None:
        pass

    def setPacketTimeoutMillis(self, msec: float) -> None:
        pass

    def isPacketTimeout(self) -> bool:
        return not self.incoming


@pytest.fixture
def ph():
    return PacketHandler(2.0)


def h(text: str) -> bytes:
    return bytes.fromhex(text)


# ------------------------------------------------------------ bytes both ways


def test_the_sdk_builds_our_ping_and_parses_our_reply(ph):
    port = FakePort(encode_status(1, 0, h("06 04 26")))
    assert ph.ping(port, 1) == (0x0406, COMM_SUCCESS, 0)
    assert port.written == encode_instruction(1, Instruction.PING) == h("FF FF FD 00 01 03 00 01 19 4E")


def test_the_sdk_builds_our_read_and_parses_our_reply(ph):
    port = FakePort(encode_status(1, 0, pack_int(-1234, 4)))
    value, result, error = ph.read4ByteTxRx(port, 1, 132)
    assert (result, error) == (COMM_SUCCESS, 0) and value == (-1234) & 0xFFFFFFFF
    assert port.written == encode_instruction(1, Instruction.READ, read_params(132, 4))


def test_the_sdk_builds_our_write_and_parses_our_reply(ph):
    port = FakePort(encode_status(2, 0))
    assert ph.write1ByteTxRx(port, 2, 64, 1) == (COMM_SUCCESS, 0)
    assert port.written == encode_instruction(2, Instruction.WRITE, write_params(64, b"\x01"))
    port = FakePort(encode_status(1, 0))
    assert ph.write4ByteTxRx(port, 1, 104, -200) == (COMM_SUCCESS, 0)
    assert port.written == encode_instruction(1, Instruction.WRITE, write_params(104, pack_int(-200, 4)))


def test_our_error_byte_reaches_the_sdk_unchanged(ph):
    port = FakePort(encode_status(1, 0x80 | 0x06))
    result, error = ph.write4ByteTxRx(port, 1, 104, 999)
    assert (result, error) == (COMM_SUCCESS, 0x86)
    assert "Hardware error" in ph.getRxPacketError(error)


def test_a_corrupt_crc_of_ours_is_corrupt_for_the_sdk_too(ph):
    good = encode_status(1, 0, pack_int(5, 4))
    port = FakePort(good[:-1] + bytes([good[-1] ^ 0x01]))
    _, result, _ = ph.read4ByteTxRx(port, 1, 132)
    assert result == COMM_RX_CORRUPT


def test_sync_write_and_sync_read_are_the_same_bytes(ph):
    port = FakePort()
    group = GroupSyncWrite(port, ph, 104, 4)
    assert group.addParam(1, list(pack_int(150, 4))) and group.addParam(2, list(pack_int(-150, 4)))
    assert group.txPacket() == COMM_SUCCESS
    assert port.written == encode_instruction(
        0xFE, Instruction.SYNC_WRITE, sync_write_params(104, 4, {1: pack_int(150, 4), 2: pack_int(-150, 4)}))

    port = FakePort(encode_status(1, 0, pack_int(11, 4)) + encode_status(2, 0, pack_int(-22, 4)))
    group = GroupSyncRead(port, ph, 132, 4)
    assert group.addParam(1) and group.addParam(2)
    assert group.txRxPacket() == COMM_SUCCESS
    assert port.written == encode_instruction(0xFE, Instruction.SYNC_READ, sync_read_params(132, 4, [1, 2]))
    assert group.getData(1, 132, 4) == 11 and group.getData(2, 132, 4) == (-22) & 0xFFFFFFFF


def test_a_bulk_read_frames_the_same(ph):
    port = FakePort(encode_status(1, 0, h("77 00")) + encode_status(2, 0, h("24")))
    group = GroupBulkRead(port, ph)
    assert group.addParam(1, 144, 2) and group.addParam(2, 146, 1)
    assert group.txRxPacket() == COMM_SUCCESS
    params = struct.pack("<BHH", 1, 144, 2) + struct.pack("<BHH", 2, 146, 1)
    assert port.written == encode_instruction(0xFE, Instruction.BULK_READ, params)
    assert group.getData(1, 144, 2) == 0x77 and group.getData(2, 146, 1) == 0x24


def sdk_framed(ph, frame: bytes) -> bytes:
    """``frame`` stuffed by the SDK's own addStuffing, with the SDK's CRC: what its txPacket
    means to send."""
    packet = ph.addStuffing(list(frame))
    length = packet[5] | packet[6] << 8
    packet = packet[:7 + length]
    crc = ph.updateCRC(0, packet, len(packet) - 2)
    return bytes(packet[:-2]) + bytes([crc & 0xFF, crc >> 8])


def unstuffed_frame(ph, packet: bytes) -> bytes:
    """Our packet as the SDK's txPacket sends it: LEN and CRC over the unstuffed body."""
    body = unstuff(packet[7:-2])
    head = packet[:5] + struct.pack("<H", len(body) + 2) + body
    crc = ph.updateCRC(0, list(head), len(head))
    return head + bytes([crc & 0xFF, crc >> 8])


def test_byte_stuffing_agrees_with_the_sdks_add_stuffing(ph):
    data = h("FF FF FD 00")  # a header pattern inside the data must be sent as FF FF FD FD
    port = FakePort(encode_status(1, 0))
    assert ph.writeTxRx(port, 1, 116, 4, list(data)) == (COMM_SUCCESS, 0)
    ours = encode_instruction(1, Instruction.WRITE, write_params(116, data))
    assert ours == h("FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00") + ours[-2:]
    assert sdk_framed(ph, port.written) == ours
    # what txPacket really sent: the unstuffed frame (the SDK quirk above)
    assert port.written == unstuffed_frame(ph, ours) and STUFFED not in port.written
    assert decode(ours).params == write_params(116, data)


def test_a_stuffed_status_of_ours_parses_in_the_sdk(ph):
    reply = encode_status(1, 0, h("FF FF FD 01"))
    assert STUFFED in reply
    values, result, error = ph.readTxRx(FakePort(reply), 1, 132, 4)
    assert (result, error, bytes(values)) == (COMM_SUCCESS, 0, h("FF FF FD 01"))


def test_a_status_packet_framed_by_the_sdk_decodes_with_our_reader(ph):
    """The SDK is a master and never builds status packets, but its framing (stuffing, LEN,
    CRC) is instruction-agnostic: frame a status packet with it and read it with ours."""
    params = h("FF FF FD 02 FF FF FD")
    frame = HEADER + bytes([3]) + struct.pack("<H", len(params) + 4) + b"\x55\x00" + params + b"\x00\x00"
    framed = sdk_framed(ph, frame)
    reader = PacketReader()
    reader.feed(b"\x00\xfe" + framed)  # with some line noise before it
    packet = reader.next_packet()
    assert packet is not None and (packet.device_id, packet.error, packet.params) == (3, 0, params)
    assert framed == encode_status(3, 0, params)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(device_id=st.integers(0, 252), address=st.integers(0, 0xFFFF),
       data=st.lists(st.sampled_from([0x00, 0x01, 0xFD, 0xFF]), min_size=1, max_size=24))
def test_any_write_is_the_sdks_bytes_and_its_crc(device_id, address, data):
    ph = PacketHandler(2.0)
    port = FakePort()
    assert ph.writeTxOnly(port, device_id, address, len(data), list(data)) == COMM_SUCCESS
    ours = encode_instruction(device_id, Instruction.WRITE, write_params(address, bytes(data)))
    assert ph.updateCRC(0, list(ours), len(ours) - 2) == crc16(ours[:-2]) == int.from_bytes(ours[-2:], "little")
    assert sdk_framed(ph, port.written) == ours
    if STUFFED in ours:
        assert port.written == unstuffed_frame(ph, ours)  # the SDK's txPacket does not stuff
    else:
        assert port.written == ours
    assert decode(ours).params == write_params(address, bytes(data))


#: The one payload (of 1092: every 1..6 bytes of FF, FD, 00) the SDK's in-place
#: removeStuffing gets wrong; our reader gets it right (checked below for every payload).
SDK_MISREAD = {h("FF FF FD FF FD FD")}


def test_every_short_status_of_ours_parses_in_the_sdk():
    ph = PacketHandler(2.0)
    misread = set()
    for n in range(1, 7):
        for payload in itertools.product((0xFF, 0xFD, 0x00), repeat=n):
            params = bytes(payload)
            raw = encode_status(7, 0x80, params)
            assert decode(raw).params == params
            packet, result = ph.rxPacket(FakePort(raw), False)
            assert result == COMM_SUCCESS  # the CRC and LEN of our stuffed packet
            length = packet[5] | packet[6] << 8
            assert (packet[4], packet[8]) == (7, 0x80)
            if bytes(packet[9:9 + length - 4]) != params:
                misread.add(params)
    assert misread <= SDK_MISREAD


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(device_id=st.integers(0, 252), error=st.integers(0, 255),
       params=st.lists(st.sampled_from([0x00, 0x55, 0xFD, 0xFF]), min_size=1, max_size=24))
def test_any_status_of_ours_passes_the_sdks_crc_and_framing(device_id, error, params):
    ph = PacketHandler(2.0)
    raw = encode_status(device_id, error, bytes(params))
    packet, result = ph.rxPacket(FakePort(raw), False)
    assert result == COMM_SUCCESS and (packet[4], packet[8]) == (device_id, error)
    if STUFFED not in raw:
        assert bytes(packet[9:-2]) == bytes(params)


# ----------------------------------------------------- its client, our devices


@pytest.fixture
def sdk(monkeypatch):
    """The SDK's PortHandler waits 2 x LATENCY_TIMER (16 ms, an FTDI's latency) for a reply;
    the emulator shares two busy cores with the rest of the suite, so give it 100 ms."""
    monkeypatch.setattr(sdk_port_handler, "LATENCY_TIMER", 100)
    opened = []

    def open_port(path: str) -> PortHandler:
        port = PortHandler(path)
        assert port.openPort() and port.getBaudRate() == 1_000_000
        opened.append(port)
        return port

    yield open_port, PacketHandler(2.0)
    for port in opened:
        port.closePort()


def signed32(value: int) -> int:
    return struct.unpack("<i", struct.pack("<I", value))[0]


def test_the_sdk_finds_and_configures_our_xm430_motors(sdk):
    open_port, ph = sdk
    with XM430PairEmulator(firmware=44) as bus:
        port = open_port(bus.path)
        assert ph.ping(port, 1) == (1030, COMM_SUCCESS, 0)
        assert ph.broadcastPing(port) == ({1: [1030, 44], 2: [1030, 44]}, COMM_SUCCESS)
        assert ph.read1ByteTxRx(port, 2, 6) == (44, COMM_SUCCESS, 0)
        assert ph.read4ByteTxRx(port, 1, 44) == (330, COMM_SUCCESS, 0)
        for device_id in (1, 2):
            assert ph.write1ByteTxRx(port, device_id, 11, 1) == (COMM_SUCCESS, 0)  # velocity mode
        assert ph.write1ByteTxRx(port, 2, 10, 1) == (COMM_SUCCESS, 0)              # right wheel reversed
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)              # torque on
        assert ph.write1ByteTxRx(port, 1, 11, 3) == (COMM_SUCCESS, 7)              # EEPROM, torque on: access error
        assert ph.write4ByteTxRx(port, 1, 104, 331) == (COMM_SUCCESS, 6)           # beyond the velocity limit
        assert ph.read1ByteTxRx(port, 9, 6)[1] == COMM_RX_TIMEOUT                  # nobody has ID 9
    assert (bus.left.table[11], bus.right.table[10], bus.left.torque, bus.left.goal) == (1, 1, True, 0)


def test_the_sdk_drives_our_xm430_motors_with_sync_write_and_reads_them_back_with_sync_read(sdk):
    open_port, ph = sdk
    with XM430PairEmulator() as bus:
        port = open_port(bus.path)
        for device_id in (1, 2):
            assert ph.write1ByteTxRx(port, device_id, 11, 1) == (COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 2, 10, 1) == (COMM_SUCCESS, 0)
        for device_id in (1, 2):
            assert ph.write1ByteTxRx(port, device_id, 64, 1) == (COMM_SUCCESS, 0)
        goals = GroupSyncWrite(port, ph, 104, 4)
        goals.addParam(1, list(pack_int(100, 4)))
        goals.addParam(2, list(pack_int(100, 4)))
        assert goals.txPacket() == COMM_SUCCESS
        assert wait_for(lambda: bus.last_goals() == {1: 100, 2: 100})
        time.sleep(0.1)
        state = GroupSyncRead(port, ph, 128, 8)  # Present Velocity and Present Position
        state.addParam(1)
        state.addParam(2)
        assert state.txRxPacket() == COMM_SUCCESS
        assert all(state.isAvailable(i, 128, 8) for i in (1, 2))
        velocities = [signed32(state.getData(i, 128, 4)) for i in (1, 2)]
        positions = [signed32(state.getData(i, 132, 4)) for i in (1, 2)]
        v, w = bus.body_velocity()
    assert velocities == [100, 100]          # reported in each motor's own (reversed) sense
    assert positions[0] > 0 and positions[1] > 0
    assert v == pytest.approx(100 * 0.229 * 2 * 3.141592653589793 / 60 * 0.033) and w == pytest.approx(0.0)


def test_the_sdk_sees_the_bus_watchdog_trip_and_an_old_firmware_lacks_it(sdk):
    open_port, ph = sdk
    with XM430PairEmulator() as bus:
        port = open_port(bus.path)
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 1, 98, 2) == (COMM_SUCCESS, 0)  # 40 ms
        assert wait_for(lambda: bus.watchdog_trips == 1)
        assert ph.read1ByteTxRx(port, 1, 98) == (0xFF, COMM_SUCCESS, 0)  # -1
        assert ph.write4ByteTxRx(port, 1, 104, 10) == (COMM_SUCCESS, 4)  # goals read-only: data range error
    with XM430PairEmulator(firmware=37) as old:
        port = open_port(old.path)
        assert ph.read1ByteTxRx(port, 1, 6) == (37, COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 1, 98, 2) == (COMM_SUCCESS, 7)  # no Bus Watchdog before V38
        assert ph.write1ByteTxRx(port, 2, 10, 1) == (COMM_SUCCESS, 7)  # nor Drive Mode


def test_the_sdk_talks_to_our_opencr_as_turtlebot3_node_does(sdk):
    open_port, ph = sdk
    with OpenCREmulator(battery_v=11.87) as opencr:
        port = open_port(opencr.path)
        assert ph.ping(port, 200) == (0x5000, COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 200, 6) == (5, COMM_SUCCESS, 0)
        assert ph.read4ByteTxRx(port, 200, 2) == (2, COMM_SUCCESS, 0)        # Waffle
        assert ph.read4ByteTxRx(port, 200, 42) == (1187, COMM_SUCCESS, 0)    # battery x 100
        assert ph.write1ByteTxRx(port, 200, 19, 7) == (COMM_SUCCESS, 0)      # heartbeat
        assert ph.write4ByteTxRx(port, 200, 150, 5) == (COMM_SUCCESS, 0)     # cmd_vel linear x, cm/s
        assert ph.write4ByteTxRx(port, 200, 2, 3) == (COMM_SUCCESS, 7)       # model information
        assert ph.write4ByteTxRx(port, 200, 180, 1) == (COMM_SUCCESS, 0)     # unregistered: accepted
        assert ph.read4ByteTxRx(port, 200, 180) == (0, COMM_SUCCESS, 0)
    assert [value for _, value in opencr.heartbeats] == [7]
    assert [(c.linear_raw, c.angular_raw) for c in opencr.commands] == [(5, 0)]


def test_the_sdk_gets_silence_where_the_opencr_firmware_answers_nothing(sdk):
    open_port, ph = sdk
    with OpenCREmulator() as opencr:
        port = open_port(opencr.path)
        assert ph.broadcastPing(port) == ({}, COMM_RX_TIMEOUT)          # broadcast ping: ignored
        assert ph.reboot(port, 200)[0] == COMM_RX_TIMEOUT                # unsupported: no status packet
        assert ph.regWriteTxRx(port, 200, 150, 4, [1, 0, 0, 0])[0] == COMM_RX_TIMEOUT
        group = GroupSyncRead(port, ph, 136, 8)
        group.addParam(200)
        assert group.txRxPacket() == COMM_RX_TIMEOUT
        assert ph.ping(port, 200) == (0x5000, COMM_SUCCESS, 0)          # and then it still answers
    assert [p.instruction for p in opencr.packets()] == [0x01, 0x08, 0x04, 0x82, 0x01]
    assert opencr.commands == []
