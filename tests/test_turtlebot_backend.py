"""The ``turtlebot`` backend against an emulated OpenCR (ROS 2 firmware) on a pseudo-terminal."""

from __future__ import annotations

import math
import time

import pytest
from emulators.opencr import OpenCREmulator
from emulators.rig import drive, real_backend, robot_spec, wait_for
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.real.capture import Capture
from hal.real.opencr import firmware_wheel_lsb
from hal.real.turtlebot import TurtleBotBackend
from missions.errors import BackendError, DeviceError


def h(text: str) -> bytes:
    return bytes.fromhex(text)


# What turtlebot3_node does at start-up, plus torque on, as the OpenCR receives it.
START_UP = [
    "ff ff fd 00 c8 03 00 01 3b fa",                        # ping ID 200
    "ff ff fd 00 c8 07 00 02 02 00 04 00 bc 7f",            # read model information (2, 4 bytes)
    "ff ff fd 00 c8 07 00 02 12 00 01 00 ba 21",            # read device status (18)
    "ff ff fd 00 c8 07 00 02 2a 00 04 00 b3 df",            # read battery voltage (42)
    "ff ff fd 00 c8 1d 00 03 96 00" + " 00" * 24 + " 06 a0",  # write a zero command (150, six int32)
    "ff ff fd 00 c8 06 00 03 13 00 01 37 a7",               # first heartbeat (19 = 1)
    "ff ff fd 00 c8 06 00 03 95 00 01 4c 2d",               # torque on (149 = 1)
    "ff ff fd 00 c8 07 00 02 48 00 48 00 a7 df",            # read IMU acceleration .. wheel positions (72, 72)
]


def make(emu: OpenCREmulator, frames, **overrides) -> TurtleBotBackend:
    return real_backend("turtlebot", emu.path, frames, **overrides)


@pytest.fixture
def robot(opencr, backends):
    return backends("turtlebot", opencr)


def test_start_up_sends_exactly_the_opencr_sequence(opencr, robot):
    assert [p.raw for p in opencr.packets()] == [h(x) for x in START_UP]
    assert all(p.crc_ok for p in opencr.packets())
    assert robot.info.build == "Waffle" and robot.battery_v == pytest.approx(12.1)
    assert wait_for(lambda: opencr.torque)


def test_a_velocity_command_is_one_write_of_six_int32_at_150(opencr, robot):
    opencr.clear_recording()
    robot.command(0.15, -0.5)
    (packet,) = opencr.packets()
    assert packet.raw == h("ff ff fd 00 c8 1d 00 03 96 00 0f 00 00 00" + " 00" * 16 + " ce ff ff ff c5 f4")
    assert opencr.goal == (pytest.approx(0.15), pytest.approx(-0.5))
    assert robot.last_command == (0.15, -0.5)


def test_bad_gains_never_reach_the_wheels_beyond_their_limits(opencr, robot):
    for v, w in [(5.0, 50.0), (-3.0, 0.1), (0.26, 1.82), (float("nan"), 1e9), (0.2, -1.5)]:
        drive(robot, 0.12, v, w)
    for c in opencr.commands:
        assert abs(c.linear_raw) <= 26 and abs(c.angular_raw) <= 182
        assert max(abs(x) for x in firmware_wheel_lsb(c.linear_raw, c.angular_raw)) <= 330
    assert opencr.rejected_wheel_goals == 0  # a motor refuses goals above 330: none were sent
    assert opencr.max_wheel_lsb >= 320  # but the robot did go as fast as it may


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True))
def test_clamping_keeps_platform_and_wheel_limits_for_any_command(frames, v, w):
    backend = TurtleBotBackend(robot_spec("turtlebot", "/dev/null"), Capture(frames))  # not started
    lin, ang = backend.clamp(v, w)
    assert abs(lin) <= 0.26 and abs(ang) <= 1.82
    assert max(abs(x) for x in firmware_wheel_lsb(round(lin * 100), round(ang * 100))) <= 330
    if math.isfinite(v) and math.isfinite(w) and abs(v) <= 0.15 and abs(w) <= 0.5:
        assert lin == pytest.approx(v, abs=0.01) and ang == pytest.approx(w, abs=0.01)  # small ones pass


def test_heartbeats_change_every_100_ms_and_the_firmware_never_times_out(opencr, robot):
    opencr.clear_recording()
    drive(robot, 0.6, 0.1, 0.0)
    beats = [value for _, value in opencr.heartbeats]
    assert 4 <= len(beats) <= 8
    assert all(a != b for a, b in zip(beats, beats[1:]))
    assert opencr.link_timeouts == 0 and opencr.goal[0] == pytest.approx(0.1)


def test_the_firmware_stops_a_robot_whose_loop_no_longer_advances(opencr, robot):
    """Commands alone keep our watchdog quiet; without advance() no heartbeat goes out."""
    end = time.monotonic() + 0.8
    while time.monotonic() < end:
        robot.command(0.1, 0.0)
        time.sleep(0.05)
    assert opencr.link_timeouts == 1 and opencr.goal == (0.0, 0.0)
    assert opencr.last_command.linear_raw == 10  # it kept receiving commands: the firmware stopped it
    drive(robot, 0.3, 0.1, 0.0)
    assert opencr.goal[0] == pytest.approx(0.1)  # heartbeats back, the next command applies


def test_the_watchdog_sends_zero_when_the_tree_stops_commanding(opencr, frames):
    robot = make(opencr, frames, command_timeout_s=0.3)
    robot.start()
    try:
        drive(robot, 0.3, 0.12, 0.2)
        last_move = opencr.last_command.time
        end = time.monotonic() + 1.0
        while time.monotonic() < end and opencr.last_command.linear_raw:
            robot.advance(0.05)  # heartbeats go on, so the firmware alone would keep driving
        robot.advance(0.2)
        zero = opencr.last_command
        assert (zero.linear_raw, zero.angular_raw) == (0, 0) and robot.watchdog.fired == 1
        assert zero.time - last_move >= 0.3
        assert opencr.link_timeouts == 0 and opencr.goal == (0.0, 0.0)
    finally:
        robot.close()


def test_close_commands_zero_and_then_switches_torque_off(opencr, robot):
    drive(robot, 0.2, 0.2, 0.0)
    robot.close()
    torque_off = h("ff ff fd 00 c8 06 00 03 95 00 00 49 ad")
    assert wait_for(lambda: opencr.packets()[-1].raw == torque_off)
    *_, zero, torque = opencr.packets()
    assert zero.raw == h(START_UP[4])
    assert wait_for(lambda: not opencr.torque) and opencr.goal == (0.0, 0.0)
    sent = len(opencr.packets())
    robot.close()  # idempotent
    assert len(opencr.packets()) == sent


@pytest.mark.parametrize("emulator,message", [
    (dict(battery_v=10.4), r"battery at 10\.40 V is below robot\.min_battery_v 11\.00 V: charge"),
    (dict(model_information=1), r"runs the Burger firmware; a Waffle Pi needs the Waffle build"),
    (dict(device_status=-1), r"wheel motors missing \(device_status -1\); check the motor cables"),
])
def test_start_refuses_an_unfit_robot_and_never_enables_torque(frames, emulator, message):
    with OpenCREmulator(**emulator) as emu:
        robot = make(emu, frames)
        with pytest.raises(DeviceError, match=message):
            robot.start()
        assert not any(on for _, on in emu.torque_writes)
        assert all((c.linear_raw, c.angular_raw) == (0, 0) for c in emu.commands)


def test_a_device_that_is_not_an_opencr_is_named(frames, opencr):
    opencr.table[0:2] = (1030).to_bytes(2, "little")  # an XM430 answering on this port
    with pytest.raises(DeviceError, match=r"model 0x0406, not an OpenCR .* is this the right port"):
        make(opencr, frames).start()


def test_odometry_follows_the_wheels_and_the_imu(opencr, robot):
    drive(robot, 0.5, 0.2, 0.0)
    drive(robot, 0.5, 0.0, 1.0)
    drive(robot, 0.15, 0.0, 0.0)  # stopped, so both sides are at rest when compared
    odo = robot.odometry()
    assert odo.x == pytest.approx(opencr.state.distance, abs=0.02)
    assert odo.theta == pytest.approx(opencr.state.yaw, abs=0.02)
    assert odo.theta > 0.3 and abs(odo.y) < 0.03


def test_a_robot_standing_level_reports_no_tilt_and_gravity_only(opencr, robot, frames):
    assert make(opencr, frames).imu() is None  # not started: nothing polled yet
    imu = robot.imu()  # start-up polled once
    assert imu.tilt == pytest.approx(0.0, abs=1e-3)
    assert imu.accel == pytest.approx((0.0, 0.0, 9.80665), abs=1e-4)
    drive(robot, 0.15, 0.0, 0.0)
    assert robot.imu().stamp > imu.stamp  # refreshed by every poll


def test_a_tilted_or_lifted_robot_shows_in_the_imu_and_its_heading_stays_right(opencr, robot):
    drive(robot, 0.5, 0.0, 1.0)
    drive(robot, 0.15, 0.0, 0.0)
    opencr.set_imu(math.radians(20), accel=(0.0, 3.3, 9.2))
    assert wait_for(lambda: (robot.advance(0.05), robot.imu().tilt)[1] == pytest.approx(math.radians(20), abs=1e-3),
                    timeout=1.0)
    assert robot.imu().accel == pytest.approx((0.0, 3.3, 9.2), abs=1e-4)
    drive(robot, 0.5, 0.0, 1.0)  # the firmware's cycles rewrite the orientation from the yaw ...
    drive(robot, 0.15, 0.0, 0.0)
    assert robot.imu().tilt == pytest.approx(math.radians(20), abs=1e-3)  # ... and keep the tilt
    assert opencr.state.yaw > 0.6
    assert robot.odometry().theta == pytest.approx(opencr.state.yaw, abs=0.02)  # yaw decoding unaffected


def test_a_pulled_usb_cable_is_reconnected_with_the_robot_stopped_meanwhile(frames, tmp_path):
    with OpenCREmulator(link_path=tmp_path / "ttyACM0") as emu:
        robot = make(emu, frames, reconnect={"first_delay_s": 0.05, "max_delay_s": 0.2, "give_up_s": 3.0})
        robot.start()
        try:
            drive(robot, 0.2, 0.1, 0.0)
            emu.unplug()
            drive(robot, 0.7, 0.1, 0.0)  # the tree keeps ticking; nothing raises
            assert not robot.link_up and robot.link_drops == 1
            assert emu.goal == (0.0, 0.0)  # the firmware's heartbeat timeout stopped it
            emu.clear_recording()
            emu.replug()
            assert wait_for(lambda: (drive(robot, 0.05, 0.1, 0.0), robot.link_up)[1], timeout=2.0)
            instructions = [(p.instruction, p.params[:2]) for p in emu.packets()]
            assert instructions[0] == (0x01, b"")  # ping first again
            assert (0x03, b"\x95\x00") in instructions  # torque back on
            drive(robot, 0.2, 0.1, 0.0)
            assert emu.goal[0] == pytest.approx(0.1) and robot.reconnects == 1
        finally:
            robot.close()


def test_a_link_that_stays_down_ends_the_run_with_a_clear_error(frames, tmp_path):
    with OpenCREmulator(link_path=tmp_path / "ttyACM0") as emu:
        robot = make(emu, frames, reconnect={"first_delay_s": 0.05, "max_delay_s": 0.1, "give_up_s": 0.4})
        robot.start()
        drive(robot, 0.2, 0.1, 0.0)
        emu.unplug()
        with pytest.raises(BackendError, match=r"lost the OpenCR on .*ttyACM0 and could not reconnect .* USB cable"):
            drive(robot, 2.0, 0.1, 0.0)
        robot.close()
        assert wait_for(lambda: emu.goal == (0.0, 0.0)) and emu.link_timeouts == 1  # the firmware stopped it
