"""Two XM430-W210 wheel motors on one bus, as a U2D2 shows them to the host.

From the XM430-W210 e-manual page: a contiguous control table (EEPROM below 64, writable
only with torque off; read-only items refuse writes with an Access Error); Ping, Read,
Write, Sync Read and Sync Write (anything else: Instruction Error); Goal Velocity beyond
the Velocity Limit (44) is refused with a Data Limit Error; in velocity mode (11 = 1)
with torque on the shaft follows Goal Velocity, reversed when Drive Mode bit 0 is set,
and Present Position/Velocity are reported in the same reversed sense. Bus Watchdog (98):
armed with 1..127 (x 20 ms) while torque is on, it trips when no instruction packet has
arrived for that long: the motor stops, 98 reads -1 and goal writes get a Data Range
Error until 98 is written 0. After a trip is cleared this emulator resumes the old goal
(the worst case; the e-manual does not say), so a host must zero the goal itself. A
latched hardware error sets the Alert bit in every status packet and drops torque.

Firmware Version (6) is 46 unless given. Drive Mode (10) and Bus Watchdog (98) exist from
firmware V38 (e-manual, control_table_drivemode / control_table_buswatchdog): with an older
firmware a write to them is an Access Error (an undefined address) and they read 0.

The motors are mounted mirrored: the right shaft turns backwards when the robot drives
forwards, which is why the right motor runs in reverse drive mode.
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass, field

from emulators.pty_device import PtyDevice
from emulators.wire import BROADCAST, Received

PING, READ, WRITE, SYNC_READ, SYNC_WRITE = 0x01, 0x02, 0x03, 0x82, 0x83
INSTRUCTION_ERROR, DATA_RANGE, DATA_LIMIT, ACCESS_ERROR = 0x02, 0x04, 0x06, 0x07
ALERT = 0x80
RADIUS, SEPARATION = 0.033, 0.287
RAD_S_PER_LSB = 0.229 * 2 * math.pi / 60.0

# (address, size, writable)
_ITEMS = [
    (0, 2, False), (2, 4, False), (6, 1, False), (7, 1, True), (8, 1, True), (9, 1, True), (10, 1, True),
    (11, 1, True), (12, 1, True), (13, 1, True), (20, 4, True), (24, 4, True), (31, 1, True), (32, 2, True),
    (34, 2, True), (36, 2, True), (38, 2, True), (44, 4, True), (48, 4, True), (52, 4, True), (63, 1, True),
    (64, 1, True), (65, 1, True), (68, 1, True), (69, 1, False), (70, 1, False), (76, 2, True), (78, 2, True),
    (80, 2, True), (82, 2, True), (84, 2, True), (88, 2, True), (90, 2, True), (98, 1, True), (100, 2, True),
    (102, 2, True), (104, 4, True), (108, 4, True), (112, 4, True), (116, 4, True), (120, 2, False),
    (122, 1, False), (123, 1, False), (124, 2, False), (126, 2, False), (128, 4, False), (132, 4, False),
    (136, 4, False), (140, 4, False), (144, 2, False), (146, 1, False),
]
EEPROM_END = 64
GOALS = (100, 102, 104, 116)
#: Items a firmware before V38 does not have: Drive Mode and Bus Watchdog.
SINCE_V38 = (10, 98)


def items_for(firmware: int) -> list[tuple[int, int, bool]]:
    return [item for item in _ITEMS if firmware >= 38 or item[0] not in SINCE_V38]


@dataclass
class Motor:
    device_id: int
    mount: int  # +1: shaft forward = robot forward; -1: mirrored
    table: bytearray = field(default_factory=lambda: bytearray(147))
    shaft_rad: float = 0.0
    last_packet: float = field(default_factory=time.monotonic)
    tripped: bool = False
    firmware: int = 46

    def __post_init__(self) -> None:
        self.items = items_for(self.firmware)
        struct.pack_into("<H", self.table, 0, 1030)
        self.table[6] = self.firmware
        self.table[7] = self.device_id
        self.table[8] = 3
        self.table[9] = 250
        self.table[11] = 3  # factory default: position mode
        self.table[13] = 2
        struct.pack_into("<I", self.table, 44, 330)
        struct.pack_into("<H", self.table, 144, 120)
        self.table[146] = 31

    @property
    def hardware_error(self) -> int:
        return self.table[70]

    @hardware_error.setter
    def hardware_error(self, bits: int) -> None:
        """Latch a fault (as the motor's shutdown does): Hardware Error Status set, torque off."""
        self.table[70] = bits
        if bits:
            self.table[64] = 0

    def u(self, address: int, size: int, signed: bool = False) -> int:
        return int.from_bytes(self.table[address: address + size], "little", signed=signed)

    @property
    def torque(self) -> bool:
        return bool(self.table[64])

    @property
    def reversed(self) -> bool:
        return bool(self.table[10] & 1)

    @property
    def goal(self) -> int:
        return self.u(104, 4, signed=True)

    def shaft_velocity(self) -> float:
        """rad/s of the shaft (physical direction)."""
        if not self.torque or self.tripped or self.table[11] != 1:
            return 0.0
        return self.goal * RAD_S_PER_LSB * (-1 if self.reversed else 1)


class XM430PairEmulator(PtyDevice):
    """Left (ID 1) and right (ID 2) wheel motors."""

    def __init__(self, *, ids: tuple[int, int] = (1, 2), firmware: int = 46, link_path: str | None = None) -> None:
        super().__init__(link_path=link_path)
        self.motors = {ids[0]: Motor(ids[0], +1, firmware=firmware), ids[1]: Motor(ids[1], -1, firmware=firmware)}
        self.left, self.right = (self.motors[i] for i in ids)
        self._last_cycle = time.monotonic()
        #: every Goal Velocity write that reached a motor: (time, id, value, error)
        self.goal_writes: list[tuple[float, int, int, int]] = []
        #: every other register write: (time, id, address, bytes, error)
        self.writes: list[tuple[float, int, int, bytes, int]] = []
        self.watchdog_trips = 0
        self.x = self.y = self.theta = 0.0

    # ----------------------------------------------------------- protocol

    def ids_for(self, device_id: int) -> list[int]:
        if device_id == BROADCAST:
            return list(self.motors)
        return [device_id] if device_id in self.motors else []

    def handle(self, packet: Received) -> list[tuple[int, int, bytes]]:
        targets = self.ids_for(packet.device_id)
        for device_id in targets:
            self.motors[device_id].last_packet = packet.time
        if not targets:
            return []
        if packet.instruction == PING:
            return [self._status(i, 0, self.motors[i].table[0:2] + self.motors[i].table[6:7]) for i in targets]
        if packet.instruction == SYNC_WRITE:
            address, length = struct.unpack_from("<HH", packet.params)
            body = packet.params[4:]
            for k in range(0, len(body) - length + 1, length + 1):
                device_id = body[k]
                if device_id in self.motors:
                    self.motors[device_id].last_packet = packet.time
                    self._write(self.motors[device_id], address, body[k + 1: k + 1 + length], packet.time)
            return []
        if packet.instruction == SYNC_READ:
            address, length = struct.unpack_from("<HH", packet.params)
            out = []
            for device_id in packet.params[4:]:
                if device_id in self.motors:
                    motor = self.motors[device_id]
                    motor.last_packet = packet.time
                    out.append(self._status(device_id, 0, bytes(motor.table[address: address + length])))
            return out
        if packet.device_id == BROADCAST:
            return []  # Read/Write to broadcast: applied by nobody here, answered by nobody
        motor = self.motors[packet.device_id]
        if packet.instruction == READ:
            address, length = struct.unpack_from("<HH", packet.params)
            return [self._status(motor.device_id, 0, bytes(motor.table[address: address + length]))]
        if packet.instruction == WRITE:
            address = struct.unpack_from("<H", packet.params)[0]
            error = self._write(motor, address, packet.params[2:], packet.time)
            return [self._status(motor.device_id, error, b"")]
        return [self._status(motor.device_id, INSTRUCTION_ERROR, b"")]

    def _status(self, device_id: int, error: int, params: bytes) -> tuple[int, int, bytes]:
        if self.motors[device_id].hardware_error:
            error |= ALERT
        return device_id, error, params

    def _write(self, motor: Motor, address: int, data: bytes, now: float) -> int:
        error = self._check_write(motor, address, data)
        if address == 104 and len(data) == 4:
            self.goal_writes.append((now, motor.device_id, struct.unpack("<i", data)[0], error))
        else:
            self.writes.append((now, motor.device_id, address, bytes(data), error))
        if error:
            return error
        motor.table[address: address + len(data)] = data
        if address <= 98 < address + len(data):
            if motor.table[98] == 0:
                motor.tripped = False
        return 0

    def _check_write(self, motor: Motor, address: int, data: bytes) -> int:
        end = address + len(data)
        touched = [(a, s, w) for a, s, w in motor.items if a < end and address < a + s]
        if not touched or any(not w for _, _, w in touched):
            return ACCESS_ERROR
        if address < EEPROM_END and motor.torque and any(a < EEPROM_END for a, _, _ in touched):
            return ACCESS_ERROR
        if any(a in GOALS for a, _, _ in touched) and motor.tripped:
            return DATA_RANGE
        if address == 104 and len(data) == 4:
            limit = motor.u(44, 4)
            if abs(struct.unpack("<i", data)[0]) > limit:
                return DATA_LIMIT
        if address <= 98 < end:
            value = struct.unpack_from("<b", data, 98 - address)[0]
            if not 0 <= value <= 127:
                return DATA_RANGE
        return 0

    # --------------------------------------------------------------- motors

    def cycle(self, now: float) -> None:
        dt, self._last_cycle = now - self._last_cycle, now
        forward = []
        for motor in self.motors.values():
            if motor.hardware_error:
                motor.table[64] = 0  # torque cannot come back until a reboot
            units = motor.table[98]
            if (motor.torque and 1 <= units <= 127 and not motor.tripped
                    and now - motor.last_packet > units * 0.02):
                motor.tripped = True
                motor.table[98] = 0xFF
                self.watchdog_trips += 1
            shaft = motor.shaft_velocity()
            motor.shaft_rad += shaft * dt
            sense = -1 if motor.reversed else 1
            struct.pack_into("<i", motor.table, 128, int(round(sense * shaft / RAD_S_PER_LSB)))
            struct.pack_into("<i", motor.table, 132, int(round(sense * motor.shaft_rad * 4096 / math.tau)))
            motor.table[122] = int(shaft != 0.0)
            forward.append(motor.mount * shaft * RADIUS)
        v, w = (forward[0] + forward[1]) / 2.0, (forward[1] - forward[0]) / SEPARATION
        self.theta += w * dt
        self.x += v * math.cos(self.theta) * dt
        self.y += v * math.sin(self.theta) * dt

    # ------------------------------------------------------------ for tests

    def clear_recording(self) -> None:
        with self.lock:
            super().clear_recording()
            self.goal_writes.clear()
            self.writes.clear()

    def body_velocity(self) -> tuple[float, float]:
        """(m/s, rad/s) of the robot, from the shafts and how the motors are mounted."""
        with self.lock:
            left = self.left.mount * self.left.shaft_velocity() * RADIUS
            right = self.right.mount * self.right.shaft_velocity() * RADIUS
        return (left + right) / 2.0, (right - left) / SEPARATION

    def last_goals(self) -> dict[int, int]:
        """The last accepted Goal Velocity of each motor."""
        with self.lock:
            return {i: m.goal for i, m in self.motors.items()}
