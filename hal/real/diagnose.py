"""Check a real robot's devices for `mission doctor`: the link, the OpenCR or the two wheel
motors, battery, IMU, torque, the camera. Never moves the robot: the velocity stays zero while
torque is switched on and off again.

Each check adds a row to a report (anything with ``add(status, check, detail, fix)``);
the backend table (hal/backends.py) names :func:`diagnose_turtlebot` and :func:`diagnose_xm430`.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Protocol

from hal.base import GRAVITY
from hal.config import RobotSpec
from hal.errors import CameraError, CommunicationError, DeviceError
from hal.camera_model import vfov_deg
from hal.real.capture import (
    IMX219_FOV_DEG,
    LIBCAMERA_SOURCE,
    Capture,
    imx219_field,
    libcamera_pipeline,
    libcamera_request,
)
from hal.real.dynamixel.link import DynamixelLink
from hal.real.opencr import OPENCR_ID, WAFFLE_MODELS, OpenCR
from hal.real.xm430_bus import (
    MODEL_NAMES,
    VELOCITY_MODE,
    XM430_W210_MODEL,
    XM430Pair,
    describe_hardware_error,
    firmware_problem,
)

OK, FAIL, SKIP = "ok", "FAIL", "skip"
TORQUE_SETTLE_S = 0.06  # the OpenCR refreshes its torque register every 20 ms
#: Standing still on the floor, the IMU should read within these of level and of gravity.
IMU_LEVEL_DEG, IMU_STILL_M_S2 = 5.0, 1.0


class Report(Protocol):
    def add(self, status: str, check: str, detail: str, fix: str = "") -> bool: ...


def diagnose_turtlebot(report: Report, robot: RobotSpec, port: str, camera: int | str) -> None:
    _check_drive(report, _link(robot, port), robot, turtlebot=True)
    _check_camera(report, robot, camera)


def diagnose_xm430(report: Report, robot: RobotSpec, port: str, camera: int | str) -> None:
    _check_drive(report, _link(robot, port), robot, turtlebot=False)
    _check_camera(report, robot, camera)


def _link(robot: RobotSpec, port: str) -> DynamixelLink:
    return DynamixelLink(port, baudrate=robot.baudrate, timeout_s=robot.serial_timeout_s, retries=robot.retries)


# ------------------------------------------------------------------- drive


def _check_drive(report: Report, link: DynamixelLink, robot: RobotSpec, *, turtlebot: bool) -> None:
    try:
        link.open()
    except CommunicationError as exc:
        report.add(FAIL, "serial port", str(exc), _PORT_FIX_OPENCR if turtlebot else _PORT_FIX_U2D2)
        report.add(SKIP, "drive", "not checked (needs the serial port)")
        return
    report.add(OK, "serial port", f"{link.port} opens at {link.baudrate} baud")
    try:
        (_check_opencr if turtlebot else _check_wheels)(report, link, robot)
    finally:
        link.close()


def _check_opencr(report: Report, link: DynamixelLink, robot: RobotSpec) -> None:
    opencr = OpenCR(link)
    try:
        info = opencr.identify()
    except CommunicationError as exc:
        report.add(FAIL, "OpenCR", f"no answer from ID {OPENCR_ID}: {exc}",
                   "switch the robot on; the OpenCR must run the TurtleBot3 ROS 2 firmware at robot.baudrate "
                   "(1 Mbps); stop any other program using the port (ROS turtlebot3_node)")
        return
    except DeviceError as exc:
        report.add(FAIL, "OpenCR", str(exc), "point --port at the OpenCR (usually /dev/ttyACM0)")
        return
    if info.model_information not in WAFFLE_MODELS:
        report.add(FAIL, "OpenCR", f"firmware {info.firmware}, {info.build} build",
                   "flash the ROS 2 OpenCR firmware for the Waffle (OPENCR_MODEL=waffle)")
        return
    report.add(OK, "OpenCR", f"answers as ID {OPENCR_ID}: model {info.model_number:#06x}, "
               f"firmware {info.firmware}, {info.build} build")
    _step(report, "wheel motors", lambda: _opencr_motors(opencr))
    _step(report, "battery", lambda: _battery(opencr.battery_voltage(), robot.min_battery_v))
    _step(report, "IMU", lambda: _imu(opencr))
    _step(report, "torque", lambda: _opencr_torque(opencr))


def _opencr_motors(opencr: OpenCR) -> tuple[str, str, str]:
    status = opencr.device_status()
    if status != 0:
        return (FAIL, f"the OpenCR reports them missing (device_status {status})",
                "check the motor cables to the OpenCR and the power switch, then power-cycle the OpenCR")
    return OK, "connected to the OpenCR (device_status 0)", ""


def _imu(opencr: OpenCR) -> tuple[str, str, str]:
    """Standing on the floor the IMU must read level and still: else the lift guard (safety.lift)
    would hold the wheels at zero the whole run."""
    sample = opencr.read_motion()
    tilt = math.degrees(sample.tilt)
    off = abs(math.sqrt(sum(a * a for a in sample.accel)) - GRAVITY)
    detail = f"tilt {tilt:.1f} deg, acceleration {off:.2f} m/s^2 off gravity"
    if tilt > IMU_LEVEL_DEG or off > IMU_STILL_M_S2:
        return (FAIL, detail + " while it should stand level and still",
                "stand the robot on a level floor; if it is, recalibrate the IMU (power-cycle the OpenCR "
                "with the robot still)")
    return OK, detail, ""


def _opencr_torque(opencr: OpenCR) -> tuple[str, str, str]:
    opencr.set_velocity(0, 0)
    try:
        opencr.set_torque(True)
        time.sleep(TORQUE_SETTLE_S)
        on = opencr.torque()
    finally:
        opencr.set_torque(False)
    time.sleep(TORQUE_SETTLE_S)
    off = not opencr.torque()
    if on and off:
        return OK, "switches on and off (left off)", ""
    return (FAIL, f"torque {'did not switch on' if not on else 'did not switch off'}",
            "the wheel motors may have no power (battery or power switch), or a motor cable is loose")


def _check_wheels(report: Report, link: DynamixelLink, robot: RobotSpec) -> None:
    wheels = XM430Pair(link, *robot.wheel_ids)
    answered = True
    for side, device_id in zip(("left", "right"), wheels.ids):
        answered &= _step(report, f"{side} wheel", lambda i=device_id: _motor(wheels, i))
    if not answered:
        return
    _step(report, "firmware", lambda: _firmware(wheels))
    _step(report, "battery", lambda: _battery(wheels.input_voltage(wheels.left_id), robot.min_battery_v))
    _step(report, "torque", lambda: _wheel_torque(wheels))


def _motor(wheels: XM430Pair, device_id: int) -> tuple[str, str, str]:
    try:
        model, firmware = wheels.link.ping(device_id)
    except CommunicationError as exc:
        return (FAIL, f"no answer from ID {device_id}: {exc}",
                "check robot.wheel_ids, that the motors run at robot.baudrate (1 Mbps), and that the U2D2 "
                "power hub has power")
    name = MODEL_NAMES.get(model, f"model {model}")
    if model != XM430_W210_MODEL:
        return FAIL, f"ID {device_id} is an {name}", "robot.wheel_ids must name the two XM430-W210 wheel motors"
    errors = wheels.hardware_error(device_id)
    if errors:
        return (FAIL, f"ID {device_id} has a latched hardware error: {describe_hardware_error(errors)}",
                "remove the cause, then power-cycle the motor")
    mode, drive, limit = wheels.settings(device_id)
    notes = [f"ID {device_id}: {name}, firmware {firmware}, velocity limit {limit}"]
    if mode != VELOCITY_MODE:
        notes.append(f"operating mode {mode} (run-mission sets velocity mode)")
    return OK, "; ".join(notes), ""


def _firmware(wheels: XM430Pair) -> tuple[str, str, str]:
    """Firmware Version (6) of both motors: Drive Mode and Bus Watchdog need V38 or later."""
    versions = {i: wheels.firmware_version(i) for i in wheels.ids}
    detail = ", ".join(f"ID {i} V{v}" for i, v in versions.items())
    problems = [f"ID {i}: {firmware_problem(v)}" for i, v in versions.items() if firmware_problem(v)]
    if problems:
        return (FAIL, "; ".join(problems),
                "update the motors' firmware with DYNAMIXEL Wizard 2.0 (Firmware Update)")
    return OK, f"{detail} (Drive Mode and Bus Watchdog need V38+)", ""


def _wheel_torque(wheels: XM430Pair) -> tuple[str, str, str]:
    wheels.set_goal(0, 0)
    try:
        wheels.set_torque(True)
        on = all(wheels.torque(i) for i in wheels.ids)
    finally:
        wheels.set_torque(False)
    off = not any(wheels.torque(i) for i in wheels.ids)
    if on and off:
        return OK, "switches on and off on both motors (left off)", ""
    return FAIL, "torque did not follow", "check the motors' power supply"


def _battery(volts: float, minimum: float) -> tuple[str, str, str]:
    if volts < minimum:
        return (FAIL, f"{volts:.2f} V, below robot.min_battery_v {minimum:.2f} V",
                "charge or swap the battery (run-mission refuses to start below the minimum)")
    return OK, f"{volts:.2f} V (minimum {minimum:.2f} V)", ""


def _step(report: Report, check: str, probe: Callable[[], tuple[str, str, str]]) -> bool:
    try:
        status, detail, fix = probe()
    except CommunicationError as exc:
        status, detail, fix = FAIL, f"the link failed: {exc}", "check the USB cable and the robot's power"
    except DeviceError as exc:
        status, detail, fix = FAIL, str(exc), ""
    return report.add(status, check, detail, fix)


# ------------------------------------------------------------------ camera


def _check_camera(report: Report, robot: RobotSpec, source: int | str) -> None:
    cam = robot.camera
    try:
        capture = Capture(source, width=cam.width, height=cam.height, fps=cam.fps, timeout_s=cam.timeout_s,
                          sensor_mode=cam.sensor_mode)
        t0 = time.monotonic()
        frame = capture.start()
    except CameraError as exc:
        report.add(FAIL, "camera", str(exc).removeprefix("camera: "), _camera_fix(source, cam.width, cam.height))
        _check_field_of_view(report, robot, source)
        return
    try:
        latency = time.monotonic() - t0
        native = capture.native_size
        size = f"{frame.image.shape[1]}x{frame.image.shape[0]}"
        resized = f" (delivered {native[0]}x{native[1]}, resized)" if native and native != (cam.width, cam.height) else ""
        report.add(OK, "camera", f"{capture.source.describe()}: first {size} frame after {latency:.2f} s{resized}")
    finally:
        capture.close()
    _check_field_of_view(report, robot, source)


def _check_field_of_view(report: Report, robot: RobotSpec, source: int | str) -> None:
    """The field of view the frames cover, where the source tells: a libcamerasrc pipeline's request picks
    the Pi Camera v2's sensor mode (a cropping mode narrows the lens's field; the mission's optics would lie).
    Read from the pipeline's text, so it is reported even when the camera does not open."""
    cam = robot.camera
    vfov = vfov_deg(cam.width, cam.height, cam.hfov_deg)
    declared = f"robot.camera says {cam.hfov_deg:g} x {vfov:.1f} deg"
    text = str(source).strip()
    if text.lower() == LIBCAMERA_SOURCE:
        text = libcamera_pipeline(cam.width, cam.height, cam.fps, cam.sensor_mode)
    if "!" not in text:
        if text.isdigit() or text.startswith("/dev/"):
            report.add(OK, "field of view", f"{declared} (a V4L2 device does not tell its sensor mode)")
        return
    request = libcamera_request(text)
    if request is None:
        report.add(OK, "field of view", f"{declared} (not a libcamerasrc pipeline: the sensor mode is not known)")
        return
    hfov, vfov_seen, mode = imx219_field(request)
    seen = f"libcamerasrc asked for {request[0]}x{request[1]}: on a Pi Camera v2 (IMX219) the sensor's {mode}, " \
           f"{hfov:.1f} x {vfov_seen:.1f} deg"
    if hfov < 0.9 * IMX219_FOV_DEG[0]:
        report.add(FAIL, "field of view", f"{seen}, not the lens's {IMX219_FOV_DEG[0]:g} x {IMX219_FOV_DEG[1]:g}",
                   "ask for the full-field mode and scale down: robot.camera.source: libcamera (sensor_mode "
                   "1640x1232), or the README's pipeline")
    else:
        report.add(OK, "field of view", f"{seen}; {declared}")


def _camera_fix(source: int | str, width: int, height: int) -> str:
    text = str(source)
    if "!" in text:
        return "test the pipeline with gst-launch-1.0 (ending in fakesink); see README, On the robot"
    if text.isdigit() or text.startswith("/dev/"):
        return ("connect the camera and check `rpicam-hello --list-cameras`; on Raspberry Pi OS use --camera libcamera "
                f"(the full-field pipeline '{libcamera_pipeline(width, height)}')")
    return "give an existing video file or image folder"


_PORT_FIX_OPENCR = ("plug the OpenCR's USB cable into the Pi (it appears as /dev/ttyACM0); install the udev rule "
                    "99-turtlebot3-cdc.rules or add yourself to the dialout group; or give --port")
_PORT_FIX_U2D2 = ("plug in the U2D2 (an FTDI device, usually /dev/ttyUSB0); add yourself to the dialout group; "
                  "or give --port")
