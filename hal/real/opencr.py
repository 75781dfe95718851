"""The OpenCR board with the TurtleBot3 ROS 2 firmware, seen as DYNAMIXEL device 200.

Register map and behaviour from the firmware (OpenCR ``turtlebot3_ros2``, ``V221004R1``)
and turtlebot3_node, summarised in ../shared/reference/turtlebot3-hardware.md section 1.
The firmware answers Ping, Read and Write only, so every call here is one of those.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from hal.errors import DeviceError
from hal.real.diffdrive import WHEEL_SEPARATION_M, XM430_VELOCITY_LIMIT
from hal.real.dynamixel.link import DynamixelLink

OPENCR_ID = 200
OPENCR_MODEL = 0x5000

ADDR_MODEL_INFORMATION = 2  # uint32: 1 Burger, 2 Waffle (and Waffle Pi), 3 Waffle + OpenManipulator
ADDR_FIRMWARE_VERSION = 6
ADDR_DEVICE_STATUS = 18  # int8: 0 running, -1 wheel motors not connected
ADDR_HEARTBEAT = 19  # uint8, must keep changing: 500 ms unchanged and the firmware zeroes the command
ADDR_BATTERY_VOLTAGE = 42  # uint32, volts x 100
ADDR_IMU_ACCELERATION = 72  # 3 x float32: x, y, z (m/s^2, body frame)
ADDR_IMU_ORIENTATION = 96  # 4 x float32: w, x, y, z
ADDR_PRESENT_POSITION = 136  # 2 x int32: left, right (ticks)
ADDR_TORQUE = 149  # bool: writing sync-writes Torque Enable to both wheels
ADDR_CMD_VELOCITY = 150  # 6 x int32: linear x, y, z, angular x, y, z (m/s and rad/s x 100)

#: One read covering acceleration (72..83) through present position (136..143): 72 bytes.
MOTION_BLOCK = (ADDR_IMU_ACCELERATION, ADDR_PRESENT_POSITION + 8 - ADDR_IMU_ACCELERATION)

MODELS = {1: "Burger", 2: "Waffle", 3: "Waffle with OpenManipulator"}
WAFFLE_MODELS = (2, 3)
#: The firmware's own clamp, per wheel, in velocity LSB (turtlebot3.cpp; above the XM430's 330).
FIRMWARE_WHEEL_CLAMP = 337
#: The firmware's m/s -> velocity LSB factor (VELOCITY_CONSTANT_VALUE).
FIRMWARE_VELOCITY_CONSTANT = 1263.632956882


@dataclass(frozen=True)
class OpenCRInfo:
    model_number: int
    firmware: int
    model_information: int

    @property
    def build(self) -> str:
        return MODELS.get(self.model_information, f"unknown build {self.model_information}")


@dataclass(frozen=True)
class MotionSample:
    left_ticks: int
    right_ticks: int
    yaw: float  # IMU yaw, radians
    tilt: float  # angle between the body's up axis and the vertical, radians
    accel: tuple[float, float, float]  # accelerometer x, y, z, m/s^2


class OpenCR:
    """Register-level access to the OpenCR; knows nothing about missions or threads."""

    def __init__(self, link: DynamixelLink, device_id: int = OPENCR_ID) -> None:
        self.link = link
        self.device_id = device_id
        self._beat = 0

    def identify(self) -> OpenCRInfo:
        """Ping, then the model information; raises DeviceError for anything but an OpenCR."""
        model, firmware = self.link.ping(self.device_id)
        if model != OPENCR_MODEL:
            raise DeviceError(
                f"ID {self.device_id} on {self.link.port} is model {model:#06x}, not an OpenCR with the TurtleBot3 "
                f"firmware ({OPENCR_MODEL:#06x}); is this the right port?"
            )
        info = self.link.read_int(self.device_id, ADDR_MODEL_INFORMATION, 4)
        return OpenCRInfo(model, firmware, info)

    def device_status(self) -> int:
        return self.link.read_int(self.device_id, ADDR_DEVICE_STATUS, 1, signed=True)

    def battery_voltage(self) -> float:
        return self.link.read_int(self.device_id, ADDR_BATTERY_VOLTAGE, 4) / 100.0

    def heartbeat(self) -> int:
        """Write the next value of the heartbeat counter (1..255, then 0, ...)."""
        self._beat = (self._beat + 1) & 0xFF
        self.link.write(self.device_id, ADDR_HEARTBEAT, bytes([self._beat]))
        return self._beat

    def set_torque(self, on: bool) -> None:
        self.link.write(self.device_id, ADDR_TORQUE, bytes([1 if on else 0]))

    def torque(self) -> bool:
        """The wheels' torque state (the firmware refreshes it every 20 ms)."""
        return bool(self.link.read_int(self.device_id, ADDR_TORQUE, 1))

    def set_velocity(self, linear_cm_s: int, angular_crad_s: int) -> None:
        """One write of the six int32 command values, as turtlebot3_node sends it."""
        data = struct.pack("<6i", linear_cm_s, 0, 0, 0, 0, angular_crad_s)
        self.link.write(self.device_id, ADDR_CMD_VELOCITY, data)

    def read_motion(self) -> MotionSample:
        """Wheels and IMU in one read, so the poll costs one round trip whatever it decodes."""
        start = MOTION_BLOCK[0]
        data = self.link.read(self.device_id, *MOTION_BLOCK)
        ax, ay, az = struct.unpack_from("<3f", data, ADDR_IMU_ACCELERATION - start)
        w, x, y, z = struct.unpack_from("<4f", data, ADDR_IMU_ORIENTATION - start)
        left, right = struct.unpack_from("<2i", data, ADDR_PRESENT_POSITION - start)
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        # the body z axis' vertical component; clamped, as float32 rounding can leave [-1, 1]
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        return MotionSample(left, right, yaw, tilt, (ax, ay, az))


def command_units(linear: float, angular: float, max_wheel_lsb: int = XM430_VELOCITY_LIMIT) -> tuple[int, int]:
    """(cm/s, crad/s) integers for the command registers, never asking a wheel for more than
    ``max_wheel_lsb`` as the firmware will compute it (a motor rejects a goal above its limit).

    Rounds toward zero, then steps the larger contribution down while the firmware's own
    wheel arithmetic would still exceed the limit (only ever by one quantisation step).
    """
    v = _toward_zero(linear * 100.0)
    w = _toward_zero(angular * 100.0)
    while max(abs(x) for x in firmware_wheel_lsb(v, w)) > max_wheel_lsb:
        if abs(v) >= abs(w) * WHEEL_SEPARATION_M / 2.0:
            v -= 1 if v > 0 else -1
        else:
            w -= 1 if w > 0 else -1
    return v, w


def firmware_wheel_lsb(linear_cm_s: int, angular_crad_s: int) -> tuple[int, int]:
    """The (left, right) Goal Velocity the firmware derives from the command registers."""
    v = linear_cm_s * 0.01
    w = angular_crad_s * 0.01
    half = w * WHEEL_SEPARATION_M / 2.0
    out = []
    for speed in (v - half, v + half):
        lsb = int(speed * FIRMWARE_VELOCITY_CONSTANT)  # C float-to-int conversion truncates
        out.append(max(-FIRMWARE_WHEEL_CLAMP, min(FIRMWARE_WHEEL_CLAMP, lsb)))
    return out[0], out[1]


def _toward_zero(x: float) -> int:
    """Truncate like a C cast, but 28.999999999999996 (0.29 * 100) is 29."""
    return int(round(x)) if abs(x - round(x)) < 1e-6 else int(x)
