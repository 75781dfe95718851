"""The ``dynamixel`` backend: the Waffle Pi's two XM430-W210 wheels driven directly via a U2D2.

For a robot whose OpenCR is not in the loop (motors unplugged from it, or the OpenCR
flashed with ``usb_to_dxl``). On start: ping both motors, torque off, velocity operating
mode and the right wheel's reverse drive mode, read the Velocity Limit, zero goal, torque
on, then arm the motors' Bus Watchdog so they stop by themselves if this process dies.
Odometry integrates Present Position. No IMU here, so the heading comes from the wheels.
"""

from __future__ import annotations

from hal.backends import BuildRequest
from hal.config import RobotSpec
from hal.errors import DeviceError
from hal.real.capture import Capture
from hal.real.diffdrive import (
    LSB_PER_MPS,
    XM430_VELOCITY_LIMIT,
    WheelOdometry,
    WheelSample,
    body_velocity,
    limit_wheels,
    wheel_speeds,
)
from hal.real.dynamixel.errors import HardwareAlert
from hal.real.robot import RealRobot, open_capture
from hal.real.xm430_bus import (
    BUS_WATCHDOG_TRIPPED,
    XM430Pair,
    bus_watchdog_units,
    describe_hardware_error,
)

POLL_PERIOD_S = 0.05


class XM430Backend(RealRobot):
    """Two XM430 wheel motors on a DYNAMIXEL bus."""

    device_name = "wheel motors"

    def __init__(self, spec: RobotSpec, camera: Capture, *, port: str | None = None) -> None:
        super().__init__(spec, camera, port=port, service_period_s=POLL_PERIOD_S)
        self.wheels = XM430Pair(self.link, *spec.wheel_ids)
        #: Largest |Goal Velocity| we send: the motors' Velocity Limit, never above the XM430-W210 default.
        self.velocity_limit = XM430_VELOCITY_LIMIT
        self.watchdog_units = bus_watchdog_units(spec.bus_watchdog_s)
        #: Bus Watchdog trips seen (the loop went quiet longer than bus_watchdog_s) and cleared.
        self.bus_watchdog_trips = 0
        self._odo = WheelOdometry()
        self._next_poll = 0.0

    # --------------------------------------------------------------- limits

    def clamp(self, linear: float, angular: float) -> tuple[float, float]:
        """Platform limits, both wheels within the Velocity Limit, then whole velocity units."""
        v, w = super().clamp(linear, angular)
        v, w = limit_wheels(v, w, self.velocity_limit / LSB_PER_MPS)
        left, right = self._goal_units(v, w)
        return body_velocity(left / LSB_PER_MPS, right / LSB_PER_MPS)

    def _goal_units(self, linear: float, angular: float) -> tuple[int, int]:
        limit = self.velocity_limit
        out = []
        for speed in wheel_speeds(linear, angular):
            lsb = speed * LSB_PER_MPS
            units = int(round(lsb)) if abs(lsb - round(lsb)) < 1e-6 else int(lsb)  # toward zero
            out.append(max(-limit, min(limit, units)))
        return out[0], out[1]

    # ----------------------------------------------------------------- hooks

    def _connect(self) -> None:
        self.link.open()
        try:
            self.wheels.identify()
            self.wheels.set_torque(False)
            self.wheels.set_bus_watchdog(0)
            self.velocity_limit = min(XM430_VELOCITY_LIMIT, self.wheels.configure())
            self.wheels.set_goal(0, 0)
            self.wheels.set_torque(True)
            self.wheels.set_bus_watchdog(self.watchdog_units)
            self._odo.rebase()
            self._poll(self.now())
        except BaseException:
            self.link.close()
            raise
        self._next_poll = self.now() + POLL_PERIOD_S

    def _write_velocity(self, linear: float, angular: float) -> None:
        self.wheels.set_goal(*self._goal_units(linear, angular))

    def _service(self, now: float) -> None:
        if now >= self._next_poll:
            self._poll(now)
            self._next_poll = now + POLL_PERIOD_S

    def _poll(self, now: float) -> None:
        try:
            state = self.wheels.read_state()
        except HardwareAlert as exc:
            bits = self.wheels.hardware_error(exc.device_id)
            raise DeviceError(
                f"wheel motor ID {exc.device_id} has shut down with a hardware error ({describe_hardware_error(bits)}); "
                "it needs a reboot or a power cycle"
            ) from None
        tripped = [i for i, s in state.items() if s.bus_watchdog == BUS_WATCHDOG_TRIPPED]
        if tripped:
            # The loop was silent longer than bus_watchdog_s and the motors stopped themselves.
            # Clear the trip (goals are read-only until then), zero the goal so an old one
            # cannot resume, re-arm. The tree's next command applies.
            self.bus_watchdog_trips += 1
            self.wheels.set_bus_watchdog(0)
            self.wheels.set_goal(0, 0)
            self.wheels.set_bus_watchdog(self.watchdog_units)
        left = state[self.wheels.left_id].present_position
        right = state[self.wheels.right_id].present_position
        self._odometry = self._odo.update(WheelSample(left, right, now))

    def _torque_off(self) -> None:
        self.wheels.set_torque(False)


def build(request: BuildRequest) -> XM430Backend:
    """The backend table's builder (hal/backends.py)."""
    return XM430Backend(request.robot, open_capture(request), port=request.port)
