"""DYNAMIXEL Protocol 2.0: the codec against the e-manual's own packets, and the link's
timeouts, retries and error handling against an emulated device on a pseudo-terminal."""

from __future__ import annotations

import pytest
from emulators.opencr import OpenCREmulator
from emulators.wire import crc16_bitwise
from emulators.xm430 import XM430PairEmulator
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.real.dynamixel.crc import crc16
from hal.real.dynamixel.errors import (
    CorruptPacket,
    HardwareAlert,
    PacketTimeout,
    PortLost,
    StatusError,
)
from hal.real.dynamixel.link import DynamixelLink
from hal.real.dynamixel.protocol import (
    Instruction,
    PacketReader,
    check_status,
    decode,
    encode_instruction,
    encode_status,
    pack_int,
    read_params,
    sync_read_params,
    sync_write_params,
    write_params,
)


def h(text: str) -> bytes:
    return bytes.fromhex(text)


# Instruction packets from https://emanual.robotis.com/docs/en/dxl/protocol2/ (CRC last two bytes).
EMANUAL_INSTRUCTIONS = [
    ("ping", 1, Instruction.PING, b"", "FF FF FD 00 01 03 00 01 19 4E"),
    ("broadcast ping", 0xFE, Instruction.PING, b"", "FF FF FD 00 FE 03 00 01 31 42"),
    ("read", 1, Instruction.READ, read_params(132, 4), "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    ("write", 1, Instruction.WRITE, write_params(116, pack_int(512, 4)),
     "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    ("reg write", 1, Instruction.REG_WRITE, write_params(104, pack_int(200, 4)),
     "FF FF FD 00 01 09 00 04 68 00 C8 00 00 00 AE 8E"),
    ("action", 1, Instruction.ACTION, b"", "FF FF FD 00 01 03 00 05 02 CE"),
    ("factory reset", 1, Instruction.FACTORY_RESET, b"\x01", "FF FF FD 00 01 04 00 06 01 A1 E6"),
    ("reboot", 1, Instruction.REBOOT, b"", "FF FF FD 00 01 03 00 08 2F 4E"),
    ("clear", 1, Instruction.CLEAR, h("01 44 58 4C 22"), "FF FF FD 00 01 08 00 10 01 44 58 4C 22 B1 DC"),
    ("sync read", 0xFE, Instruction.SYNC_READ, sync_read_params(132, 4, [1, 2]),
     "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    ("sync write", 0xFE, Instruction.SYNC_WRITE,
     sync_write_params(116, 4, {1: pack_int(150, 4), 2: pack_int(170, 4)}),
     "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
    ("bulk read", 0xFE, Instruction.BULK_READ, h("01 90 00 02 00 02 92 00 01 00"),
     "FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05"),
    ("bulk write", 0xFE, Instruction.BULK_WRITE, h("01 20 00 02 00 A0 00 02 1F 00 01 00 50"),
     "FF FF FD 00 FE 10 00 93 01 20 00 02 00 A0 00 02 1F 00 01 00 50 B7 68"),
]

# Status packets from the same page: (id, params, bytes).
EMANUAL_STATUS = [
    ("ping reply id 1", 1, h("06 04 26"), "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    ("ping reply id 2", 2, h("06 04 26"), "FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D"),
    ("read reply", 1, h("A6 00 00 00"), "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
    ("write reply", 1, b"", "FF FF FD 00 01 04 00 55 00 A1 0C"),
    ("sync read reply id 2", 2, h("1F 08 00 00"), "FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"),
    ("bulk read reply id 1", 1, h("77 00"), "FF FF FD 00 01 06 00 55 00 77 00 C3 69"),
    ("bulk read reply id 2", 2, h("24"), "FF FF FD 00 02 05 00 55 00 24 8B A9"),
]


@pytest.mark.parametrize("name,device_id,instruction,params,expected", EMANUAL_INSTRUCTIONS,
                         ids=[row[0] for row in EMANUAL_INSTRUCTIONS])
def test_instruction_packets_match_the_emanual_byte_for_byte(name, device_id, instruction, params, expected):
    assert encode_instruction(device_id, instruction, params) == h(expected)


@pytest.mark.parametrize("name,device_id,params,expected", EMANUAL_STATUS, ids=[row[0] for row in EMANUAL_STATUS])
def test_status_packets_of_the_emanual_decode_and_reencode(name, device_id, params, expected):
    packet = decode(h(expected))
    assert (packet.device_id, packet.error, packet.params) == (device_id, 0, params)
    assert check_status(packet, device_id) is packet
    assert encode_status(device_id, 0, params) == h(expected)


def test_crc_is_crc16_with_polynomial_8005_and_zero_init():
    assert crc16(b"123456789") == 0xFEE8
    assert crc16(b"") == 0


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_table_crc_equals_an_independent_bitwise_crc(data):
    assert crc16(data) == crc16_bitwise(data)


def test_header_pattern_in_the_data_is_stuffed_and_counted_in_length():
    packet = encode_instruction(1, Instruction.WRITE, write_params(116, h("FF FF FD 01")))
    assert packet[7:].startswith(h("03 74 00 FF FF FD FD 01"))  # one stuffing byte after FF FF FD
    assert packet[5] | (packet[6] << 8) == 1 + 2 + 5 + 2  # inst + address + stuffed data + CRC
    assert crc16(packet[:-2]) == packet[-2] | (packet[-1] << 8)  # CRC over the stuffed bytes
    assert decode(packet).params == write_params(116, h("FF FF FD 01"))


patterned = st.lists(st.sampled_from([b"\xff", b"\xfd", b"\x00", b"\xff\xff\xfd", b"\xff\xff\xfd\xfd"]) | st.binary(
    max_size=4), max_size=30).map(b"".join)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 252), st.integers(0, 0x7F), patterned)
def test_any_status_packet_survives_stuffing_and_framing(device_id, error, params):
    raw = encode_status(device_id, error, params)
    assert raw.count(h("FF FF FD 00")) == 1  # a header can never appear inside a packet
    packet = decode(raw)
    assert (packet.device_id, packet.error, packet.params) == (device_id, error, params)


def test_reader_skips_noise_and_reassembles_packets_fed_byte_by_byte():
    stream = h("00 FF 13 FF FF") + h(EMANUAL_STATUS[0][3]) + h("FF FF FD") + h(EMANUAL_STATUS[2][3])
    reader = PacketReader()
    got = []
    for byte in stream:
        reader.feed(bytes([byte]))
        while (packet := reader.next_packet()) is not None:
            got.append(packet)
    assert [p.params for p in got] == [h("06 04 26"), h("A6 00 00 00")]


def test_a_bad_crc_is_reported_once_and_the_next_packet_still_reads():
    bad = bytearray(h(EMANUAL_STATUS[0][3]))
    bad[-1] ^= 0xFF
    reader = PacketReader()
    reader.feed(bytes(bad) + h(EMANUAL_STATUS[3][3]))
    with pytest.raises(CorruptPacket, match="CRC"):
        reader.next_packet()
    assert reader.next_packet().params == b""


def test_status_errors_name_the_error_and_the_alert_bit_is_its_own_failure():
    with pytest.raises(StatusError, match="data range error") as info:
        check_status(decode(encode_status(1, 0x04)), 1)
    assert info.value.error == 4
    with pytest.raises(HardwareAlert, match="Hardware Error Status"):
        check_status(decode(encode_status(1, 0x80, b"\x01")), 1)
    assert check_status(decode(encode_status(1, 0x80, b"\x01")), 1, allow_alert=True).alert
    with pytest.raises(CorruptPacket, match="from ID 2"):
        check_status(decode(encode_status(2, 0)), 1)


# ------------------------------------------------------------------ the link


@pytest.fixture
def opencr():
    with OpenCREmulator() as emu:
        yield emu


def test_link_reads_and_writes_the_emulated_opencr(opencr):
    with DynamixelLink(opencr.path) as link:
        assert link.ping(200) == (0x5000, 5)
        assert link.read_int(200, 2, 4) == 2
        link.write_int(200, 59, 1, 1)
    assert opencr.packets()[0].raw == encode_instruction(200, Instruction.PING)


def test_no_answer_is_a_timeout_after_the_bounded_retries(opencr):
    opencr.silent = True
    with DynamixelLink(opencr.path, timeout_s=0.03, retries=2) as link:
        with pytest.raises(PacketTimeout, match=r"ping to ID 200 .* no status packet .* \(3 attempts\)"):
            link.ping(200)
    assert len(opencr.packets()) == 3


def test_a_corrupt_reply_is_retried_and_the_retry_succeeds(opencr):
    opencr.corrupt_replies = 1
    with DynamixelLink(opencr.path) as link:
        assert link.read_int(200, 42, 4) == 1210
        assert link.retried == 1
    first, second = opencr.packets()
    assert first.raw == second.raw


def test_a_late_answer_to_a_timed_out_request_is_not_taken_for_the_next_one(opencr):
    """A device too busy to answer in time (CI saw it: the emulator starved of CPU) answers the timed-out
    request together with the next one. The ping's late answer (3 data bytes) arrives first; the read must
    pass over it and take its own, not fail "read of 4 bytes at 2 from ID 200 returned 3"."""
    opencr.late_replies = 1
    with DynamixelLink(opencr.path, timeout_s=0.03, retries=0) as link:
        with pytest.raises(PacketTimeout):
            link.ping(200)
        assert link.read_int(200, 2, 4) == 2  # model information, from the read's own answer
        assert link.retried == 0


def test_corrupt_replies_every_time_fail_with_a_crc_error(opencr):
    opencr.corrupt_all = True
    with DynamixelLink(opencr.path, retries=1) as link:
        with pytest.raises(CorruptPacket, match="CRC"):
            link.read(200, 42, 4)
    assert len(opencr.packets()) == 2


def test_an_error_status_is_raised_at_once_without_retrying(opencr):
    opencr.error_replies = [0x04]
    with DynamixelLink(opencr.path) as link:
        with pytest.raises(StatusError, match="ID 200 answered with error 4: data range error"):
            link.write_int(200, 19, 1, 1)
    assert len(opencr.packets()) == 1


def test_the_opencr_sends_nothing_for_an_instruction_its_firmware_does_not_support(opencr):
    # Dynamixel2Arduino's Slave::processInst: the default case records NOT_SUPPORTED and sends nothing
    with DynamixelLink(opencr.path, timeout_s=0.05, retries=0) as link:
        for instruction, params in ((Instruction.REBOOT, b""), (Instruction.REG_WRITE, write_params(150, bytes(24))),
                                    (Instruction.CLEAR, h("01 44 58 4C 22"))):
            with pytest.raises(PacketTimeout, match="no status packet from ID 200"):
                link.transact(200, instruction, params)
        with pytest.raises(PacketTimeout):
            link.sync_read(136, 8, [200])
        assert link.ping(200) == (0x5000, 5)  # and it still talks
    assert [p.instruction for p in opencr.packets()] == [0x08, 0x04, 0x10, 0x82, 0x01]


def test_the_opencr_ignores_broadcast_even_a_ping(opencr):
    with DynamixelLink(opencr.path, timeout_s=0.05, retries=0) as link:
        for instruction, params in ((Instruction.PING, b""), (Instruction.READ, read_params(0, 2))):
            with pytest.raises(PacketTimeout):
                link.transact(0xFE, instruction, params, reply_ids=[200])
        assert len(opencr.packets()) == 2


def test_the_opencr_accepts_a_write_to_an_unregistered_address_and_changes_nothing(opencr):
    before = bytes(opencr.table)
    with DynamixelLink(opencr.path, retries=0) as link:
        link.write(200, 180, b"\x01\x02\x03\x04")   # past the last item: no error, as the slave
        link.write(200, 51, b"\x07" * 8)            # the gap between 50 and 59
        link.write(200, 150, b"\x0a\x00")           # half of cmd_vel linear x: no item lies inside
        assert link.read(200, 180, 4) == bytes(4)
        with pytest.raises(StatusError, match="access error"):
            link.write_int(200, 2, 3, 4)  # model information: the firmware's write callback refuses it
        assert link.read_int(200, 2, 4) == 2
    assert opencr.table[180:184] == before[180:184] and opencr.table[51:59] == before[51:59]
    assert opencr.table[150:154] == bytes(4) and opencr.commands == []


def test_the_opencr_drops_a_packet_with_a_bad_crc_without_answering(opencr):
    import serial

    packet = encode_instruction(200, Instruction.PING)
    with serial.Serial(opencr.path, 1_000_000, timeout=0.15) as port:
        port.write(packet[:-1] + bytes([packet[-1] ^ 0xFF]))
        assert port.read(64) == b""
        port.write(packet)
        assert decode(port.read(14)).params == h("00 50 05")
    assert [p.crc_ok for p in opencr.packets()] == [False, True]


def test_a_motor_with_a_hardware_fault_raises_an_alert_and_its_fault_can_still_be_read():
    with XM430PairEmulator() as bus:
        bus.right.hardware_error = 0x20  # overload
        with DynamixelLink(bus.path) as link:
            assert link.read_int(1, 132, 4, signed=True) == 0
            with pytest.raises(HardwareAlert):
                link.read_int(2, 132, 4)
            assert link.read_int(2, 70, 1, allow_alert=True) == 0x20


def test_a_pulled_cable_and_a_missing_port_are_port_errors(opencr, tmp_path):
    with DynamixelLink(opencr.path) as link:
        link.ping(200)
        opencr.unplug()
        with pytest.raises(PortLost, match="USB cable"):
            link.ping(200)
        assert not link.is_open
    with pytest.raises(PortLost, match=f"cannot open serial port {tmp_path}/ttyACM9"):
        DynamixelLink(str(tmp_path / "ttyACM9")).open()
