"""The ``turtlebot`` backend: a TurtleBot3 Waffle Pi through its OpenCR (ROS 2 firmware), no ROS.

Start-up follows turtlebot3_node: ping ID 200 and check the model, read the build, the
device status and the battery, write a zero command, the first heartbeat, then torque on.
While running, ``advance()`` writes the heartbeat every ``heartbeat_s`` (turtlebot3_node:
100 ms; the firmware stops the wheels after 500 ms without a change) and reads wheel
positions and the IMU (yaw, tilt, acceleration) every 50 ms. Because the heartbeat is
written by the control loop, a hung loop also stops the robot through the firmware; our
command watchdog stops it sooner, and even while heartbeats still flow.
"""

from __future__ import annotations

from hal.backends import BuildRequest
from hal.base import Imu
from hal.config import RobotSpec
from hal.errors import DeviceError
from hal.real.capture import Capture
from hal.real.diffdrive import (
    XM430_VELOCITY_LIMIT,
    WheelOdometry,
    WheelSample,
    limit_wheels,
)
from hal.real.opencr import (
    FIRMWARE_VELOCITY_CONSTANT,
    WAFFLE_MODELS,
    OpenCR,
    OpenCRInfo,
    command_units,
)
from hal.real.robot import RealRobot, open_capture

POLL_PERIOD_S = 0.05  # turtlebot3_node polls the sensor block every 50 ms


class TurtleBotBackend(RealRobot):
    """TurtleBot3 Waffle Pi over the OpenCR's DYNAMIXEL Protocol 2.0 interface."""

    device_name = "OpenCR"

    def __init__(self, spec: RobotSpec, camera: Capture, *, port: str | None = None) -> None:
        super().__init__(spec, camera, port=port, service_period_s=POLL_PERIOD_S)
        self.opencr = OpenCR(self.link)
        #: Fastest a wheel may be asked to turn: the XM430-W210's Velocity Limit, as the firmware converts.
        self.max_wheel_mps = XM430_VELOCITY_LIMIT / FIRMWARE_VELOCITY_CONSTANT
        self.info: OpenCRInfo | None = None
        self.battery_v: float | None = None
        self._odo = WheelOdometry()
        self._next_beat = 0.0
        self._next_poll = 0.0
        self._imu: Imu | None = None

    # --------------------------------------------------------------- limits

    def clamp(self, linear: float, angular: float) -> tuple[float, float]:
        """Platform limits, then both wheels within the motors' limit, then the firmware's 0.01 units."""
        v, w = super().clamp(linear, angular)
        v, w = limit_wheels(v, w, self.max_wheel_mps)
        cm_s, crad_s = command_units(v, w)
        return cm_s / 100.0, crad_s / 100.0

    # --------------------------------------------------------------- sensors

    def imu(self) -> Imu | None:
        """The IMU as of the last poll (None before the first), for lift detection."""
        return self._imu

    # ----------------------------------------------------------------- hooks

    def _connect(self) -> None:
        self.link.open()
        try:
            self.info = info = self.opencr.identify()
            if info.model_information not in WAFFLE_MODELS:
                raise DeviceError(
                    f"the OpenCR on {self.port} runs the {info.build} firmware; a Waffle Pi needs the Waffle build "
                    "(flash the ROS 2 OpenCR firmware with OPENCR_MODEL=waffle)"
                )
            status = self.opencr.device_status()
            if status != 0:
                raise DeviceError(
                    f"the OpenCR reports its wheel motors missing (device_status {status}); check the motor cables "
                    "and the power switch, then power-cycle the OpenCR"
                )
            self.battery_v = volts = self.opencr.battery_voltage()
            if volts < self.spec.min_battery_v:
                raise DeviceError(
                    f"battery at {volts:.2f} V is below robot.min_battery_v {self.spec.min_battery_v:.2f} V: "
                    "charge or swap the battery before a run"
                )
            self.opencr.set_velocity(0, 0)
            self.opencr.heartbeat()
            self.opencr.set_torque(True)
            self._odo.rebase()
            self._poll(self.now())
        except BaseException:
            self.link.close()
            raise
        now = self.now()
        self._next_beat = now + self.spec.heartbeat_s
        self._next_poll = now + POLL_PERIOD_S

    def _write_velocity(self, linear: float, angular: float) -> None:
        self.opencr.set_velocity(round(linear * 100.0), round(angular * 100.0))

    def _service(self, now: float) -> None:
        if now >= self._next_beat:
            self.opencr.heartbeat()
            self._next_beat = max(self._next_beat + self.spec.heartbeat_s, now)
        if now >= self._next_poll:
            self._poll(now)
            self._next_poll = now + POLL_PERIOD_S

    def _poll(self, now: float) -> None:
        sample = self.opencr.read_motion()
        heading = sample.yaw if self.spec.heading == "imu" else None
        self._odometry = self._odo.update(WheelSample(sample.left_ticks, sample.right_ticks, now, heading))
        self._imu = Imu(sample.tilt, sample.accel, now)  # one reference swap, like _odometry: no lock

    def _torque_off(self) -> None:
        self.opencr.set_torque(False)


def build(request: BuildRequest) -> TurtleBotBackend:
    """The backend table's builder (hal/backends.py)."""
    return TurtleBotBackend(request.robot, open_capture(request), port=request.port)
