"""``mission doctor``: a useful report against the emulated hardware, a clear one when nothing is there."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from emulators.opencr import OpenCREmulator
from emulators.rig import frame_folder
from emulators.xm430 import XM430PairEmulator

from missions.commands.cli import mission_main

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    return frame_folder(tmp_path_factory.mktemp("frames"))


def doctor(capsys, *args: str) -> tuple[int, list[str]]:
    code = mission_main(["doctor", *args])
    return code, capsys.readouterr().out.splitlines()


def line(lines: list[str], status: str, check: str) -> str:
    found = [x for x in lines if x.split()[:2] == [status, check.split()[0]] and check in x]
    assert found, "\n".join(lines)
    return found[0]


def mission_with_robot(tmp_path: Path, **robot: object) -> Path:
    data = yaml.safe_load(LAB.read_text())
    data["robot"].update(robot)
    if robot.get("backend") == "dynamixel":
        data["safety"].pop("lift", None)  # the XM430 pair has no IMU: a lift guard is refused at load
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_healthy_turtlebot_passes_every_check(capsys, frames):
    with OpenCREmulator() as emu:
        code, lines = doctor(capsys, str(LAB), "--port", emu.path, "--camera", str(frames))
        assert code == 0, "\n".join(lines)
        assert f"{emu.path} opens at 1000000 baud" in line(lines, "ok", "serial port")
        assert "ID 200: model 0x5000, firmware 5, Waffle build" in line(lines, "ok", "OpenCR")
        assert "device_status 0" in line(lines, "ok", "wheel motors")
        assert "12.10 V (minimum 11.00 V)" in line(lines, "ok", "battery")
        assert "tilt 0.0 deg, acceleration 0.00 m/s^2 off gravity" in line(lines, "ok", "IMU")
        assert "switches on and off" in line(lines, "ok", "torque")
        assert "first 640x480 frame" in line(lines, "ok", "camera")
        assert lines[-1] == "ready: every check passed"
        assert [on for _, on in emu.torque_writes] == [True, False] and not emu.torque
        assert all((c.linear_raw, c.angular_raw) == (0, 0) for c in emu.commands)  # never moved


def test_nothing_connected_gives_a_clear_report_and_exit_1(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from missions.commands.cli import mission_main; sys.exit(mission_main())",
         "doctor", str(LAB), "--port", str(tmp_path / "ttyACM0"), "--camera", "/dev/video97"],
        capture_output=True, text=True, cwd=ROOT)
    lines = proc.stdout.splitlines()
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert f"cannot open serial port {tmp_path}/ttyACM0" in line(lines, "FAIL", "serial port")
    fixes = [x.strip() for x in lines if x.strip().startswith("fix:")]
    assert any("plug the OpenCR's USB cable" in f and "dialout" in f for f in fixes)
    assert "not checked (needs the serial port)" in line(lines, "skip", "drive")
    assert "/dev/video97 does not exist" in line(lines, "FAIL", "camera")
    assert any("libcamerasrc" in f for f in fixes)
    assert lines[-1] == "2 problems to fix before a run"


def test_an_opencr_that_does_not_answer_and_a_flat_battery_are_explained(capsys, frames):
    with OpenCREmulator(battery_v=10.2, device_status=-1) as emu:
        code, lines = doctor(capsys, str(LAB), "--port", emu.path, "--camera", str(frames))
        assert code == 1
        assert "device_status -1" in line(lines, "FAIL", "wheel motors")
        assert "10.20 V, below robot.min_battery_v 11.00 V" in line(lines, "FAIL", "battery")
        assert lines[-1] == "2 problems to fix before a run"
        emu.set_imu(math.radians(12.0))  # propped on something: the lift guard would never let it drive
        code, lines = doctor(capsys, str(LAB), "--port", emu.path, "--camera", str(frames))
        assert "tilt 12.0 deg" in line(lines, "FAIL", "IMU") and any("level floor" in x for x in lines)
        assert lines[-1] == "3 problems to fix before a run"
        emu.set_imu()
        emu.silent = True
        code, lines = doctor(capsys, str(LAB), "--port", emu.path, "--camera", str(frames))
        assert code == 1
        assert "no answer from ID 200" in line(lines, "FAIL", "OpenCR")
        assert any("switch the robot on" in x for x in lines)


def test_the_two_wheel_motors_are_checked_for_the_dynamixel_backend(capsys, frames, tmp_path):
    mission = mission_with_robot(tmp_path, backend="dynamixel")
    with XM430PairEmulator() as bus:
        code, lines = doctor(capsys, str(mission), "--port", bus.path, "--camera", str(frames))
        assert code == 0, "\n".join(lines)
        left = line(lines, "ok", "left wheel")
        assert "ID 1: XM430-W210, firmware 46, velocity limit 330" in left
        assert "operating mode 3 (run-mission sets velocity mode)" in left
        assert "ID 1 V46, ID 2 V46 (Drive Mode and Bus Watchdog need V38+)" in line(lines, "ok", "firmware")
        assert "12.00 V" in line(lines, "ok", "battery")
        assert "on both motors" in line(lines, "ok", "torque")
        assert not bus.left.torque and not bus.right.torque
        bus.right.hardware_error = 0x01
        code, lines = doctor(capsys, str(mission), "--port", bus.path, "--camera", str(frames))
        assert code == 1
        assert "latched hardware error: input voltage" in line(lines, "FAIL", "right wheel")


def test_motor_firmware_older_than_v38_is_a_problem_with_a_fix(capsys, frames, tmp_path):
    mission = mission_with_robot(tmp_path, backend="dynamixel")
    with XM430PairEmulator(firmware=37) as bus:
        code, lines = doctor(capsys, str(mission), "--port", bus.path, "--camera", str(frames))
        assert code == 1, "\n".join(lines)
        row = line(lines, "FAIL", "firmware")
        assert "ID 1: firmware V37 is older than V38: it has no Drive Mode (10) or Bus Watchdog (98)" in row
        assert "ID 2: firmware V37" in row
        fix = lines[lines.index(row) + 1].strip()
        assert fix == "fix: update the motors' firmware with DYNAMIXEL Wizard 2.0 (Firmware Update)"
        assert "firmware 37" in line(lines, "ok", "left wheel")  # the motors themselves answer
        assert lines[-1] == "1 problem to fix before a run"
        bus.right.table[6] = 38  # the oldest that has both (the doctor goes by the version it reads)
        code, lines = doctor(capsys, str(mission), "--port", bus.path, "--camera", str(frames))
        row = line(lines, "FAIL", "firmware")
        assert code == 1 and "ID 1: firmware V37" in row and "ID 2" not in row


def test_a_simulator_mission_has_no_hardware_to_check(capsys, tmp_path):
    code, lines = doctor(capsys, str(mission_with_robot(tmp_path, backend="sim")))
    # issue 14 item 8: never "ready" when nothing was checked
    assert code == 2 and "robot.backend is 'sim': there is no robot to check" in line(lines, "skip", "robot")
    assert lines[-1] == "nothing checked: there is no robot to check (not ready for a robot run)"
    assert not any(text.startswith("ready") for text in lines)
