"""Two XM430-W210 wheel motors on one DYNAMIXEL bus (a U2D2), left and right.

Control table from the e-manual (emanual.robotis.com/docs/en/dxl/x/xm430-w210/); the
TurtleBot3 set-up (velocity mode, right wheel in reverse drive mode so both wheels take
the same sign forward) from OpenCR's turtlebot3_setup_motor sketch. Goals go out as one
Sync Write; the state comes back with one Sync Read of 98..135, which also shows whether
a motor's Bus Watchdog has tripped.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from hal.errors import DeviceError
from hal.real.dynamixel.link import DynamixelLink
from hal.real.dynamixel.protocol import pack_int

XM430_W210_MODEL = 1030
MODEL_NAMES = {1030: "XM430-W210", 1060: "XL430-W250", 1020: "XM430-W350"}

ADDR_FIRMWARE_VERSION = 6
ADDR_DRIVE_MODE = 10
ADDR_OPERATING_MODE = 11
ADDR_VELOCITY_LIMIT = 44
ADDR_TORQUE_ENABLE = 64
ADDR_HARDWARE_ERROR = 70
ADDR_BUS_WATCHDOG = 98
ADDR_GOAL_VELOCITY = 104
ADDR_PRESENT_VELOCITY = 128
ADDR_PRESENT_POSITION = 132
ADDR_PRESENT_INPUT_VOLTAGE = 144

VELOCITY_MODE = 1
#: Drive Mode (reversed right wheel) and Bus Watchdog exist from firmware V38 (e-manual:
#: control_table_drivemode, control_table_buswatchdog).
MIN_FIRMWARE = 38
DRIVE_REVERSE = 0x01
BUS_WATCHDOG_UNIT_S = 0.02
BUS_WATCHDOG_TRIPPED = -1
STATE_BLOCK = (ADDR_BUS_WATCHDOG, ADDR_PRESENT_POSITION + 4 - ADDR_BUS_WATCHDOG)

HARDWARE_ERROR_BITS = {0: "input voltage", 2: "overheating", 3: "motor encoder", 4: "electrical shock",
                       5: "overload"}


@dataclass(frozen=True)
class WheelState:
    bus_watchdog: int  # -1 once tripped
    goal_velocity: int
    present_velocity: int
    present_position: int


def describe_hardware_error(bits: int) -> str:
    names = [name for bit, name in HARDWARE_ERROR_BITS.items() if bits & (1 << bit)]
    return ", ".join(names) or "none"


def firmware_problem(version: int) -> str | None:
    """What is wrong with a motor's Firmware Version for this backend, or None."""
    if version < MIN_FIRMWARE:
        return (f"firmware V{version} is older than V{MIN_FIRMWARE}: it has no Drive Mode (10) or Bus Watchdog (98), "
                "which reverse the right wheel and stop the motors when the host goes quiet")
    return None


def bus_watchdog_units(seconds: float) -> int:
    """Bus Watchdog register value (20 ms units, 1..127) for at least ``seconds``."""
    return max(1, min(127, math.ceil(round(seconds / BUS_WATCHDOG_UNIT_S, 6))))


class XM430Pair:
    """Register-level access to the two wheel motors."""

    def __init__(self, link: DynamixelLink, left_id: int = 1, right_id: int = 2) -> None:
        if left_id == right_id:
            raise ValueError(f"the wheel motors need two different IDs, got {left_id} twice")
        self.link = link
        self.left_id = left_id
        self.right_id = right_id

    @property
    def ids(self) -> tuple[int, int]:
        return self.left_id, self.right_id

    def identify(self) -> dict[int, tuple[int, int]]:
        """Ping both motors: {id: (model, firmware)}; raises DeviceError for a wrong model or a
        firmware too old for Drive Mode and Bus Watchdog."""
        out = {}
        for device_id in self.ids:
            model, firmware = self.link.ping(device_id)
            if model != XM430_W210_MODEL:
                name = MODEL_NAMES.get(model, f"model {model}")
                raise DeviceError(f"motor ID {device_id} on {self.link.port} is an {name}, expected an XM430-W210 "
                                  f"(model {XM430_W210_MODEL}); check robot.wheel_ids")
            problem = firmware_problem(firmware)
            if problem:
                raise DeviceError(f"motor ID {device_id} on {self.link.port}: {problem}; update it with "
                                  "DYNAMIXEL Wizard 2.0 (Firmware Update)")
            out[device_id] = (model, firmware)
        return out

    def configure(self) -> int:
        """Velocity mode, right wheel reversed; returns the smaller Velocity Limit. Torque must be off.

        EEPROM registers are written only when they differ (they wear, and writing them
        with torque on is an access error).
        """
        for device_id in self.ids:
            mode = self.link.read_int(device_id, ADDR_OPERATING_MODE, 1)
            if mode != VELOCITY_MODE:
                self.link.write_int(device_id, ADDR_OPERATING_MODE, VELOCITY_MODE, 1)
            drive = self.link.read_int(device_id, ADDR_DRIVE_MODE, 1)
            wanted = (drive | DRIVE_REVERSE) if device_id == self.right_id else (drive & ~DRIVE_REVERSE)
            if wanted != drive:
                self.link.write_int(device_id, ADDR_DRIVE_MODE, wanted, 1)
        return min(self.link.read_int(i, ADDR_VELOCITY_LIMIT, 4) for i in self.ids)

    def settings(self, device_id: int) -> tuple[int, int, int]:
        """(operating mode, drive mode, velocity limit) of one motor."""
        return (self.link.read_int(device_id, ADDR_OPERATING_MODE, 1),
                self.link.read_int(device_id, ADDR_DRIVE_MODE, 1),
                self.link.read_int(device_id, ADDR_VELOCITY_LIMIT, 4))

    def set_torque(self, on: bool) -> None:
        for device_id in self.ids:
            self.link.write_int(device_id, ADDR_TORQUE_ENABLE, 1 if on else 0, 1)

    def torque(self, device_id: int) -> bool:
        return bool(self.link.read_int(device_id, ADDR_TORQUE_ENABLE, 1))

    def set_bus_watchdog(self, units: int) -> None:
        """0 switches the watchdog off and clears a trip; 1..127 arms it (20 ms units)."""
        for device_id in self.ids:
            self.link.write_int(device_id, ADDR_BUS_WATCHDOG, units, 1)

    def set_goal(self, left: int, right: int) -> None:
        """Goal Velocity in 0.229 rev/min units, one Sync Write (no status packets)."""
        self.link.sync_write(ADDR_GOAL_VELOCITY, 4, {self.left_id: pack_int(left, 4),
                                                       self.right_id: pack_int(right, 4)})

    def read_state(self) -> dict[int, WheelState]:
        blocks = self.link.sync_read(*STATE_BLOCK, self.ids)
        out = {}
        for device_id, data in blocks.items():
            (watchdog,) = struct.unpack_from("<b", data, 0)
            (goal,) = struct.unpack_from("<i", data, ADDR_GOAL_VELOCITY - ADDR_BUS_WATCHDOG)
            (velocity,) = struct.unpack_from("<i", data, ADDR_PRESENT_VELOCITY - ADDR_BUS_WATCHDOG)
            (position,) = struct.unpack_from("<i", data, ADDR_PRESENT_POSITION - ADDR_BUS_WATCHDOG)
            out[device_id] = WheelState(watchdog, goal, velocity, position)
        return out

    def firmware_version(self, device_id: int) -> int:
        """Firmware Version (6) of one motor."""
        return self.link.read_int(device_id, ADDR_FIRMWARE_VERSION, 1, allow_alert=True)

    def hardware_error(self, device_id: int) -> int:
        return self.link.read_int(device_id, ADDR_HARDWARE_ERROR, 1, allow_alert=True)

    def input_voltage(self, device_id: int) -> float:
        return self.link.read_int(device_id, ADDR_PRESENT_INPUT_VOLTAGE, 2, allow_alert=True) / 10.0
