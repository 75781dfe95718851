"""An OpenCR with the TurtleBot3 ROS 2 firmware (Waffle build), as the host sees it over USB.

Modelled on OpenCR ``turtlebot3_ros2`` and Dynamixel2Arduino's slave (see
../shared/reference/turtlebot3-hardware.md, section 1):

- ID 200, model 0x5000, firmware 5; Ping, Read and Write only. As Dynamixel2Arduino's
  ``Slave`` (src/utility/slave.cpp @ 516205f): nothing sent to the broadcast ID is answered,
  Ping included (``processInstPing``/``Read``/``Write`` refuse broadcast without a reply);
  any other instruction gets no status packet at all (``processInst``'s default case only
  records DXL_LIB_ERROR_NOT_SUPPORTED), so the host times out; a packet with a bad CRC is
  dropped by the parser, unanswered;
- a Write updates every registered item lying entirely inside it and answers error 0, also
  when no registered item lies inside (an unregistered address: nothing changes). Only the
  firmware's write callback refuses anything: model_information (2) is an Access Error.
  Writes to the other items the host should not write (sensors, IDs) are answered error 0
  and ignored here (the real slave stores them and the firmware refreshes its sensor items);
- a Read returns registered items, zeros elsewhere;
- writes to 150/170 set the goal (x 0.01, clamped to 0.2661 m/s and 1.854 rad/s);
- every 20 ms: if the heartbeat byte (19) has not changed for 500 ms the goal is zeroed
  (and stays zero until the next command write); the goal becomes wheel speeds
  (x 1263.63, clamped to 337), which an XM430 rejects above its Velocity Limit of 330
  (it keeps its previous goal); wheel positions, velocities and the IMU yaw integrate;
- 149 (torque) takes effect on the wheels, and reads back, on the next cycle;
- the IMU stands level and still (acceleration (0, 0, g)) until a test tilts or lifts it
  with :meth:`OpenCREmulator.set_imu`.
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass, field

from emulators.pty_device import PtyDevice
from emulators.wire import BROADCAST, Received

OPENCR_ID = 200
PING, READ, WRITE = 0x01, 0x02, 0x03
ACCESS_ERROR = 0x07
MODEL_INFORMATION = 2
HEARTBEAT_TIMEOUT_S = 0.5
MAX_LINEAR, MAX_ANGULAR = 0.2661, 1.854
VELOCITY_CONSTANT = 1263.632956882
FIRMWARE_CLAMP, MOTOR_LIMIT = 337, 330
SEPARATION = 0.287
GRAVITY = 9.80665

# (address, size, writable) of every item the firmware registers
_ITEMS = [
    (0, 2, False), (2, 4, False), (6, 1, False), (7, 1, False), (9, 1, False), (10, 4, False),
    (14, 1, True), (15, 1, False), (16, 1, False), (18, 1, False), (19, 1, True),
    (20, 1, True), (21, 1, True), (22, 1, True), (23, 1, True), (26, 1, False), (27, 1, False),
    (28, 1, False), (29, 1, False), (30, 2, False), (34, 4, False), (38, 4, False), (42, 4, False),
    (46, 4, False), (50, 1, True), (59, 1, True),
    *[(a, 4, False) for a in range(60, 112, 4)],
    (120, 4, False), (124, 4, False), (128, 4, False), (132, 4, False), (136, 4, False), (140, 4, False),
    (148, 1, False), (149, 1, True),
    *[(a, 4, True) for a in range(150, 174, 4)],
    (174, 4, True), (178, 4, True),
]


@dataclass
class Command:
    time: float
    linear_raw: int  # cm/s
    angular_raw: int  # crad/s


@dataclass
class Wheel:
    goal_lsb: int = 0
    ticks: float = 0.0


@dataclass
class OpenCRState:
    goal_linear: float = 0.0
    goal_angular: float = 0.0
    torque_request: bool = False
    wheel_torque: bool = False
    connected: bool = False
    last_beat_change: float = -1.0
    yaw: float = 0.0
    tilt: float = 0.0  # roll about the body x axis, radians; kept across cycles
    distance: float = 0.0
    wheels: tuple[Wheel, Wheel] = field(default_factory=lambda: (Wheel(), Wheel()))


class OpenCREmulator(PtyDevice):
    """The OpenCR; attributes below record what the host did."""

    answers_bad_crc = False  # Dynamixel2Arduino's parser drops such a packet

    def __init__(self, *, battery_v: float = 12.1, model_information: int = 2, device_status: int = 0,
                 link_path: str | None = None) -> None:
        super().__init__(link_path=link_path)
        self.table = bytearray(200)
        self.items = {addr: (size, writable) for addr, size, writable in _ITEMS}
        self.state = OpenCRState()
        self._boot = time.monotonic()
        self._last_cycle = self._boot
        struct.pack_into("<H", self.table, 0, 0x5000)
        struct.pack_into("<I", self.table, 2, model_information)
        self.table[6] = 5
        self.table[7] = OPENCR_ID
        self.table[9] = 2
        self.table[18] = device_status & 0xFF
        self.battery_v = battery_v
        struct.pack_into("<3f", self.table, 72, 0.0, 0.0, GRAVITY)
        self._set_orientation(0.0)
        #: every command write (150..173 covered), heartbeat value change, and torque write
        self.commands: list[Command] = []
        self.heartbeats: list[tuple[float, int]] = []
        self.torque_writes: list[tuple[float, bool]] = []
        #: when the firmware decided the host had gone (heartbeat unchanged for 500 ms)
        self.link_timeout_times: list[float] = []
        #: wheel goals a motor refused because they were above its Velocity Limit
        self.rejected_wheel_goals = 0
        #: largest |goal| in LSB that reached a wheel
        self.max_wheel_lsb = 0

    @property
    def battery_v(self) -> float:
        return struct.unpack_from("<I", self.table, 42)[0] / 100.0

    @battery_v.setter
    def battery_v(self, volts: float) -> None:
        struct.pack_into("<I", self.table, 42, int(round(volts * 100)))

    # ----------------------------------------------------------- protocol

    def ids_for(self, device_id: int) -> list[int]:
        return [OPENCR_ID] if device_id in (OPENCR_ID, BROADCAST) else []

    def handle(self, packet: Received) -> list[tuple[int, int, bytes]]:
        if packet.device_id != OPENCR_ID:
            return []  # another ID, or broadcast: the slave answers broadcast for nothing, not even Ping
        if packet.instruction == PING:
            return [(OPENCR_ID, 0, self.table[0:2] + self.table[6:7])]
        if packet.instruction == READ:
            address, length = struct.unpack_from("<HH", packet.params)
            return [(OPENCR_ID, 0, self._read(address, length))]
        if packet.instruction == WRITE:
            address = struct.unpack_from("<H", packet.params)[0]
            return [(OPENCR_ID, self._write(address, packet.params[2:], packet.time), b"")]
        return []  # not supported: the slave sends no status packet

    def _inside(self, address: int, length: int) -> list[tuple[int, int, bool]]:
        return [(a, size, w) for a, (size, w) in self.items.items() if address <= a and a + size <= address + length]

    def _read(self, address: int, length: int) -> bytes:
        out = bytearray(length)
        for a, size, _ in self._inside(address, length):
            out[a - address: a - address + size] = self.table[a: a + size]
        return bytes(out)

    def _write(self, address: int, data: bytes, now: float) -> int:
        items = self._inside(address, len(data))
        if any(a == MODEL_INFORMATION for a, _, _ in items):
            return ACCESS_ERROR  # the firmware's write callback refuses it (and the slave restores the rest)
        items = [item for item in items if item[2]]  # read-only items: answered 0, not changed here
        for a, size, _ in items:
            old = bytes(self.table[a: a + size])
            self.table[a: a + size] = data[a - address: a - address + size]
            self._written(a, old, now)
        if any(150 <= a < 174 for a, _, _ in items):
            (linear,) = struct.unpack_from("<i", self.table, 150)
            (angular,) = struct.unpack_from("<i", self.table, 170)
            self.commands.append(Command(now, linear, angular))
        return 0

    def _written(self, address: int, old: bytes, now: float) -> None:
        value = self.table[address]
        if address == 19:
            if value != old[0]:
                self.state.last_beat_change = now
            self.heartbeats.append((now, value))
        elif address == 149:
            self.state.torque_request = bool(value)
            self.torque_writes.append((now, bool(value)))
        elif address == 150:
            raw = struct.unpack_from("<i", self.table, 150)[0]
            self.state.goal_linear = max(-MAX_LINEAR, min(MAX_LINEAR, raw * 0.01))
        elif address == 170:
            raw = struct.unpack_from("<i", self.table, 170)[0]
            self.state.goal_angular = max(-MAX_ANGULAR, min(MAX_ANGULAR, raw * 0.01))
        elif address == 59:
            self.table[59] = 0  # calibration is instant here

    # ------------------------------------------------------------ firmware

    def cycle(self, now: float) -> None:
        st = self.state
        dt, self._last_cycle = now - self._last_cycle, now
        struct.pack_into("<I", self.table, 10, int((now - self._boot) * 1000) & 0xFFFFFFFF)
        alive = bool(self.table[14]) or (st.last_beat_change >= 0 and now - st.last_beat_change < HEARTBEAT_TIMEOUT_S)
        if st.connected and not alive:
            self.link_timeout_times.append(now)
        st.connected = alive
        if not alive:
            st.goal_linear = st.goal_angular = 0.0
        st.wheel_torque = st.torque_request
        self.table[149] = int(st.wheel_torque)
        half = st.goal_angular * SEPARATION / 2.0
        speeds = []
        for index, (wheel, speed) in enumerate(zip(st.wheels, (st.goal_linear - half, st.goal_linear + half))):
            lsb = max(-FIRMWARE_CLAMP, min(FIRMWARE_CLAMP, int(speed * VELOCITY_CONSTANT)))
            if abs(lsb) > MOTOR_LIMIT:
                self.rejected_wheel_goals += 1  # the motor keeps its previous goal
            else:
                wheel.goal_lsb = lsb
                self.max_wheel_lsb = max(self.max_wheel_lsb, abs(lsb))
            velocity = wheel.goal_lsb if st.wheel_torque else 0
            wheel.ticks += velocity * 0.229 / 60.0 * 4096 * dt
            struct.pack_into("<i", self.table, 128 + 4 * index, velocity)
            struct.pack_into("<i", self.table, 136 + 4 * index, int(round(wheel.ticks)))
            speeds.append(velocity / VELOCITY_CONSTANT)
        st.yaw = math.remainder(st.yaw + (speeds[1] - speeds[0]) / SEPARATION * dt, math.tau)
        st.distance += (speeds[0] + speeds[1]) / 2.0 * dt
        self._set_orientation(st.yaw)

    def _set_orientation(self, yaw: float) -> None:
        """Yaw about the vertical, then the state's roll about the body x axis (q_yaw * q_roll):
        the host decodes the same yaw from it, and a tilt of exactly the roll."""
        cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
        cr, sr = math.cos(self.state.tilt / 2.0), math.sin(self.state.tilt / 2.0)
        struct.pack_into("<4f", self.table, 96, cy * cr, cy * sr, sy * sr, sy * cr)

    # ----------------------------------------------------------- for tests

    def set_imu(self, tilt_rad: float = 0.0, accel: tuple[float, float, float] = (0.0, 0.0, GRAVITY)) -> None:
        """Tilt or lift the robot: the body rolls by ``tilt_rad`` (yaw unchanged) and the
        accelerometer reads ``accel`` until the next call; the defaults stand it back level."""
        with self.lock:
            self.state.tilt = tilt_rad
            struct.pack_into("<3f", self.table, 72, *accel)
            self._set_orientation(self.state.yaw)

    def clear_recording(self) -> None:
        with self.lock:
            super().clear_recording()
            self.commands.clear()
            self.heartbeats.clear()
            self.torque_writes.clear()

    @property
    def link_timeouts(self) -> int:
        with self.lock:
            return len(self.link_timeout_times)

    @property
    def goal(self) -> tuple[float, float]:
        """The velocity the firmware is applying now (zero after a heartbeat timeout)."""
        with self.lock:
            return self.state.goal_linear, self.state.goal_angular

    @property
    def last_command(self) -> Command | None:
        with self.lock:
            return self.commands[-1] if self.commands else None

    @property
    def torque(self) -> bool:
        with self.lock:
            return self.state.wheel_torque

    def wheel_ticks(self) -> tuple[float, float]:
        with self.lock:
            return self.state.wheels[0].ticks, self.state.wheels[1].ticks
