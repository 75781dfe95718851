"""A real mission on the ``turtlebot`` backend against the emulated OpenCR, with a replayed
video of the simulator's camera: it drives within limits, and however the run ends (time
limit, Ctrl-C, SIGTERM, camera failure, serial failure, an exception) the last velocity
command the OpenCR receives is zero, followed by torque off."""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
import yaml
from emulators.opencr import OpenCREmulator
from emulators.rig import wait_for
from emulators.xm430 import XM430PairEmulator

from hal.real.opencr import firmware_wheel_lsb
from missions.commands.cli import make_backend
from missions.compiler import compile_mission
from missions.errors import BackendError
from missions.loader import load_mission_text
from missions.runner import run_mission
from missions.testing import SimRig, deep_merge

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> dict[str, Path]:
    """What the simulated down-looking camera sees while driving along the tape: 3 s, and 0.5 s."""
    folder = tmp_path_factory.mktemp("videos")
    paths = {"long": folder / "lab_3s.mp4", "short": folder / "lab_0.5s.mp4"}
    writers = {k: cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (640, 480)) for k, p in paths.items()}
    rig = SimRig.from_mission(LAB, seed=3)
    try:
        for i in range(90):
            rig.hal.command(0.15, 0.0)
            rig.hal.advance(1.0 / 30.0)
            bgr = cv2.cvtColor(rig.hal.latest_frame().image, cv2.COLOR_RGB2BGR)
            writers["long"].write(bgr)
            if i < 15:
                writers["short"].write(bgr)
    finally:
        rig.close()
        for writer in writers.values():
            writer.release()
    return paths


@pytest.fixture
def opencr():
    with OpenCREmulator() as emu:
        yield emu


def run_mission_process(opencr: OpenCREmulator, camera: Path, cwd: Path, *extra: str,
                        mission: Path = LAB) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "missions.commands.cli", str(mission), "--port", opencr.path, "--camera", str(camera), *extra],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def assert_stopped_last(opencr: OpenCREmulator) -> None:
    """The very last velocity command is zero and torque goes off after it; nothing follows."""
    assert wait_for(lambda: opencr.packets()[-1].params[:3] == b"\x95\x00\x00")  # the emulator has caught up
    last = opencr.last_command
    assert last is not None and (last.linear_raw, last.angular_raw) == (0, 0)
    assert opencr.torque_writes[-1][1] is False and opencr.torque_writes[-1][0] > last.time
    writes = [p for p in opencr.packets() if p.instruction == 0x03]
    assert writes[-1].params[:3] == b"\x95\x00\x00"  # torque off is the last write of all
    assert opencr.goal == (0.0, 0.0) and wait_for(lambda: not opencr.torque)


def test_run_mission_drives_the_emulated_opencr(opencr, videos, tmp_path):
    proc = run_mission_process(opencr, videos["long"], tmp_path, "--max-time", "2", "--json")
    out, err = proc.communicate(timeout=30)
    summary = json.loads(out)
    assert summary["outcome"] == "failed" and "--max-time of 2 s reached" in summary["reason"], err
    assert summary["last_command"] == [0.0, 0.0]

    packets = opencr.packets()
    assert packets[0].instruction == 0x01  # ping first
    assert opencr.torque_writes[0][1] is True
    moving = [c for c in opencr.commands if (c.linear_raw, c.angular_raw) != (0, 0)]
    assert len(moving) >= 20 and statistics.median(c.linear_raw for c in moving) >= 10  # it followed the tape
    for c in opencr.commands:
        assert abs(c.linear_raw) <= 26 and abs(c.angular_raw) <= 182
        assert max(abs(x) for x in firmware_wheel_lsb(c.linear_raw, c.angular_raw)) <= 330
    assert opencr.rejected_wheel_goals == 0
    beats = opencr.heartbeats
    gaps = [b[0] - a[0] for a, b in zip(beats, beats[1:])]
    assert len(beats) >= 15 and all(a[1] != b[1] for a, b in zip(beats, beats[1:]))
    assert 0.08 <= statistics.median(gaps) <= 0.12  # turtlebot3_node's 100 ms
    run_end = opencr.torque_writes[-1][0]
    assert not [t for t in opencr.link_timeout_times if t < run_end]  # the firmware never thought the host gone
    assert_stopped_last(opencr)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_robot_before_run_mission_exits(opencr, videos, tmp_path, sig):
    data = yaml.safe_load(LAB.read_text())
    data["robot"]["camera"]["loop"] = True  # the replay must outlast a slow start on a busy machine
    looping = tmp_path / "lab_looping_camera.yaml"
    looping.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = run_mission_process(opencr, videos["long"], tmp_path, "--max-time", "30", mission=looping)
    try:
        assert wait_for(lambda: any(c.linear_raw > 0 for c in opencr.commands), timeout=15), proc.stderr
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=15)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert_stopped_last(opencr)


def test_a_killed_run_mission_is_stopped_by_the_opencr_heartbeat_timeout(opencr, videos, tmp_path):
    """SIGKILL leaves no chance to write a zero: the firmware's own 500 ms timeout stops the wheels."""
    proc = run_mission_process(opencr, videos["long"], tmp_path, "--max-time", "30")
    try:
        assert wait_for(lambda: opencr.goal[0] > 0, timeout=15)
    finally:
        proc.kill()
        proc.communicate(timeout=15)
    assert opencr.last_command.linear_raw > 0  # the last thing we said was "drive"
    assert wait_for(lambda: opencr.goal == (0.0, 0.0), timeout=1.5) and opencr.link_timeouts == 1


def test_a_killed_run_mission_is_stopped_by_the_motors_bus_watchdog(videos, tmp_path):
    data = yaml.safe_load(LAB.read_text())
    data["robot"]["backend"] = "dynamixel"
    data["safety"].pop("lift")  # the XM430 pair has no IMU: a lift guard would be refused at load
    mission = tmp_path / "lab_dynamixel.yaml"
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    with XM430PairEmulator() as bus:
        proc = subprocess.Popen(
            [sys.executable, "-m", "missions.commands.cli", str(mission), "--port", bus.path, "--camera", str(videos["long"]),
             "--max-time", "30"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert wait_for(lambda: bus.body_velocity()[0] > 0.05, timeout=15)
        finally:
            proc.kill()
            proc.communicate(timeout=15)
        assert all(goal != 0 for goal in bus.last_goals().values())  # still the last goal we set
        assert wait_for(lambda: bus.body_velocity() == (0.0, 0.0), timeout=1.0) and bus.watchdog_trips == 2


def test_a_camera_that_stops_ends_the_run_with_the_robot_stopped(opencr, videos, tmp_path):
    proc = run_mission_process(opencr, videos["short"], tmp_path, "--max-time", "30")
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1
    assert "run-mission: error: camera: replay of" in err and "ended after 15 frames" in err
    assert "Traceback" not in err
    assert any(c.linear_raw > 0 for c in opencr.commands)
    assert_stopped_last(opencr)


# ------------------------------------------------------------- in process


def lab_on(opencr: OpenCREmulator, **robot: object):
    """lab.yaml, with a generous reply timeout (the emulator shares this process's CPU)."""
    data = deep_merge(yaml.safe_load(LAB.read_text()), {"robot": {"serial_timeout_s": 0.25, **robot}})
    return load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{LAB} (test)", base_path=LAB)


def test_absurd_gains_in_the_mission_stay_within_the_limits(opencr, videos):
    data = deep_merge(yaml.safe_load(LAB.read_text()), {
        "robot": {"serial_timeout_s": 0.25},
        "line_following": {"error": "px",  # rad/s per pixel: 50 of them is absurd
                           "controller": {"kind": "pd", "kp": 50.0, "kd": 5.0, "max_angular": 100.0}}})
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{LAB} (test)", base_path=LAB)
    backend = make_backend(mission, force_sim=False, seed=1, realtime=False, port=opencr.path,
                           camera=str(videos["long"]))
    run_mission(compile_mission(mission), backend, max_time_s=1.0)
    assert max(abs(c.angular_raw) for c in opencr.commands) > 100  # the gains did ask for a lot
    for c in opencr.commands:
        assert abs(c.linear_raw) <= 26 and abs(c.angular_raw) <= 182
        assert max(abs(x) for x in firmware_wheel_lsb(c.linear_raw, c.angular_raw)) <= 330
    assert opencr.rejected_wheel_goals == 0
    assert_stopped_last(opencr)


def test_an_exception_in_the_loop_still_ends_with_zero(opencr, videos):
    mission = lab_on(opencr)
    backend = make_backend(mission, force_sim=False, seed=1, realtime=False, port=opencr.path,
                           camera=str(videos["long"]))

    def explode(state, t):
        if t > 0.5:
            raise RuntimeError("a bug in a behaviour")

    with pytest.raises(RuntimeError, match="a bug in a behaviour"):
        run_mission(compile_mission(mission), backend, on_tick=explode)
    assert any(c.linear_raw > 0 for c in opencr.commands)
    assert_stopped_last(opencr)


def test_a_serial_link_that_fails_ends_the_run_and_the_zero_still_reaches_the_opencr(opencr, videos):
    """Replies garbled for good (the cable's data lines failing): the writes still arrive."""
    mission = lab_on(opencr, reconnect={"first_delay_s": 0.05, "max_delay_s": 0.1, "give_up_s": 0.3})
    backend = make_backend(mission, force_sim=False, seed=1, realtime=False, port=opencr.path,
                           camera=str(videos["long"]))

    def garble(state, t):
        if t > 0.5:
            opencr.corrupt_all = True

    with pytest.raises(BackendError, match="lost the OpenCR on .* could not reconnect .*CRC"):
        run_mission(compile_mission(mission), backend, on_tick=garble)
    assert_stopped_last(opencr)


def test_a_lift_guard_on_a_backend_without_an_imu_is_refused_at_load(tmp_path):
    data = yaml.safe_load(LAB.read_text())
    data["robot"]["backend"] = "dynamixel"
    mission = tmp_path / "lab_dynamixel.yaml"
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = subprocess.run([sys.executable, "-m", "missions.commands.cli", str(mission), "--port", "/dev/null"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    line = proc.stderr.strip().splitlines()[-1]
    assert "lab_dynamixel.yaml:" in line and "safety.lift" in line and "'dynamixel' backend" in line, line
    assert "Traceback" not in proc.stderr
