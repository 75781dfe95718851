"""The ``dynamixel`` backend: two emulated XM430-W210 wheel motors behind a U2D2, on a pty."""

from __future__ import annotations

import time

import pytest
from emulators.rig import drive, real_backend, robot_spec, wait_for
from emulators.xm430 import XM430PairEmulator
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.real.capture import Capture
from hal.real.diffdrive import LSB_PER_MPS, wheel_speeds
from hal.real.xm430 import XM430Backend
from missions.errors import DeviceError


def h(text: str) -> bytes:
    return bytes.fromhex(text)


START_UP = [
    "ff ff fd 00 01 03 00 01 19 4e", "ff ff fd 00 02 03 00 01 19 72",                  # ping 1, 2
    "ff ff fd 00 01 06 00 03 40 00 00 de e6", "ff ff fd 00 02 06 00 03 40 00 00 ee e5",  # torque off (64)
    "ff ff fd 00 01 06 00 03 62 00 00 76 e4", "ff ff fd 00 02 06 00 03 62 00 00 46 e7",  # bus watchdog off (98)
    "ff ff fd 00 01 07 00 02 0b 00 01 00 22 47", "ff ff fd 00 01 06 00 03 0b 00 01 47 63",  # 1: velocity mode
    "ff ff fd 00 01 07 00 02 0a 00 01 00 21 d3",                                         # 1: drive mode is normal
    "ff ff fd 00 02 07 00 02 0b 00 01 00 28 77", "ff ff fd 00 02 06 00 03 0b 00 01 77 60",  # 2: velocity mode
    "ff ff fd 00 02 07 00 02 0a 00 01 00 2b e3", "ff ff fd 00 02 06 00 03 0a 00 01 60 e0",  # 2: reverse drive
    "ff ff fd 00 01 07 00 02 2c 00 04 00 2d 35", "ff ff fd 00 02 07 00 02 2c 00 04 00 27 05",  # velocity limits
    "ff ff fd 00 fe 11 00 83 68 00 04 00 01 00 00 00 00 02 00 00 00 00 e4 d0",          # sync write goals 0
    "ff ff fd 00 01 06 00 03 40 00 01 db 66", "ff ff fd 00 02 06 00 03 40 00 01 eb 65",  # torque on
    "ff ff fd 00 01 06 00 03 62 00 0a 4a e4", "ff ff fd 00 02 06 00 03 62 00 0a 7a e7",  # bus watchdog 10 x 20 ms
    "ff ff fd 00 fe 09 00 82 62 00 26 00 01 02 29 c2",                                  # sync read 98..135
]


def make(emu: XM430PairEmulator, frames, **overrides) -> XM430Backend:
    return real_backend("dynamixel", emu.path, frames, **overrides)


@pytest.fixture
def robot(xm430, backends):
    return backends("dynamixel", xm430)


def test_start_up_configures_the_wheels_as_the_turtlebot3_setup_does(xm430, robot):
    assert [p.raw for p in xm430.packets()] == [h(x) for x in START_UP]
    assert [(m.table[11], m.table[10], m.torque, m.table[98]) for m in (xm430.left, xm430.right)] == [
        (1, 0, True, 10), (1, 1, True, 10)]
    assert all(error == 0 for *_, error in xm430.writes)


def test_a_second_start_leaves_the_eeprom_alone(xm430, robot, frames):
    robot.close()
    xm430.clear_recording()
    again = make(xm430, frames)
    again.start()
    again.close()
    assert not [w for w in xm430.writes if w[2] in (10, 11)]


def test_same_sign_goals_and_the_reversed_right_wheel_drive_the_robot_straight(xm430, robot):
    xm430.clear_recording()
    robot.command(0.2, 0.0)  # a sync write: no status packet comes back
    assert wait_for(lambda: len(xm430.packets()) == 1)
    (packet,) = xm430.packets()
    assert packet.raw == h("ff ff fd 00 fe 11 00 83 68 00 04 00 01 fc 00 00 00 02 fc 00 00 00 43 48")
    assert wait_for(lambda: xm430.body_velocity()[0] > 0.19)
    assert xm430.body_velocity()[1] == pytest.approx(0.0, abs=1e-9)
    robot.command(0.0, 1.0)
    assert wait_for(lambda: xm430.body_velocity()[1] > 0.99)  # positive = counter-clockwise, a left turn
    assert xm430.body_velocity()[0] == pytest.approx(0.0, abs=1e-9)


def test_no_goal_beyond_the_velocity_limit_is_ever_sent(xm430, robot):
    for v, w in [(5.0, 50.0), (-1.0, 3.0), (0.26, -1.82), (float("inf"), float("nan"))]:
        drive(robot, 0.1, v, w)
    goals = [value for _, _, value, _ in xm430.goal_writes]
    assert max(abs(g) for g in goals) == 330 and all(error == 0 for *_, error in xm430.goal_writes)


def test_a_lower_velocity_limit_in_the_motor_is_respected(frames):
    with XM430PairEmulator() as emu:
        emu.right.table[44:48] = (200).to_bytes(4, "little")
        robot = make(emu, frames)
        robot.start()
        try:
            drive(robot, 0.1, 0.26, 0.0)
            assert max(abs(v) for _, _, v, _ in emu.goal_writes) == 200
            assert all(error == 0 for *_, error in emu.goal_writes)
        finally:
            robot.close()


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True))
def test_clamped_commands_are_whole_velocity_units_within_the_limit(frames, v, w):
    backend = XM430Backend(robot_spec("dynamixel", "/dev/null"), Capture(frames))  # not started
    lin, ang = backend.clamp(v, w)
    for speed in wheel_speeds(lin, ang):
        units = speed * LSB_PER_MPS
        assert abs(units) <= 330 + 1e-6 and units == pytest.approx(round(units), abs=1e-6)


def test_the_bus_watchdog_stops_the_motors_when_the_host_goes_silent(xm430, robot):
    drive(robot, 0.2, 0.15, 0.0)
    time.sleep(0.35)  # no packet at all: as if this process had died
    assert xm430.watchdog_trips == 2 and xm430.body_velocity() == (0.0, 0.0)
    robot.advance(0.05)  # the backend sees the trip, clears it and zeroes the old goal
    assert robot.bus_watchdog_trips == 1 and all(m.table[98] == 10 for m in (xm430.left, xm430.right))
    time.sleep(0.05)
    assert xm430.body_velocity() == (0.0, 0.0)  # the old goal did not come back by itself
    drive(robot, 0.1, 0.15, 0.0)
    assert xm430.body_velocity()[0] == pytest.approx(0.15, abs=0.002)


def test_a_motor_hardware_error_ends_the_run_naming_the_fault(xm430, robot):
    drive(robot, 0.1, 0.1, 0.0)
    xm430.right.hardware_error = 0x24  # overheating and overload
    with pytest.raises(DeviceError, match=r"wheel motor ID 2 has shut down .*\(overheating, overload\).* reboot"):
        drive(robot, 0.5, 0.1, 0.0)


def test_odometry_integrates_present_position(xm430, robot):
    drive(robot, 0.5, 0.2, 0.0)
    drive(robot, 0.5, 0.0, -1.2)
    drive(robot, 0.15, 0.0, 0.0)
    odo = robot.odometry()
    assert odo.x == pytest.approx(xm430.x, abs=0.01) and odo.y == pytest.approx(xm430.y, abs=0.01)
    assert odo.theta == pytest.approx(xm430.theta, abs=0.01) and odo.theta < -0.4


def test_close_zeroes_the_goals_then_switches_torque_off(xm430, robot):
    drive(robot, 0.2, 0.2, 0.3)
    robot.close()
    assert wait_for(lambda: xm430.packets()[-1].raw == h(START_UP[3]))  # torque off, motor 2
    *_, zero, off_left, off_right = xm430.packets()
    assert zero.raw == h(START_UP[15])
    assert (off_left.raw, off_right.raw) == (h(START_UP[2]), h(START_UP[3]))
    assert xm430.body_velocity() == (0.0, 0.0) and xm430.last_goals() == {1: 0, 2: 0}


def test_a_wrong_motor_model_is_named(frames, xm430):
    xm430.right.table[0:2] = (1060).to_bytes(2, "little")
    with pytest.raises(DeviceError, match="motor ID 2 .* is an XL430-W250, expected an XM430-W210"):
        make(xm430, frames).start()
    assert not xm430.left.torque and not xm430.right.torque


def test_a_motor_firmware_without_drive_mode_and_bus_watchdog_is_refused(frames):
    with XM430PairEmulator(firmware=37) as old:
        with pytest.raises(DeviceError, match="motor ID 1 .* firmware V37 is older than V38: .*Bus Watchdog"):
            make(old, frames).start()
        assert not old.left.torque and not old.right.torque
        assert [w for w in old.writes if w[2] in (10, 98)] == []  # refused before touching them
