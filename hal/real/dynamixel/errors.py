"""Protocol-level failures, as members of the product's error hierarchy.

Transport trouble (timeouts, corrupt packets, a vanished port) is a
:class:`~hal.errors.CommunicationError`: worth a retry or a reconnect. A device that
answers with an error is a :class:`~hal.errors.DeviceError`: retrying will not help.
"""

from __future__ import annotations

from hal.errors import CommunicationError, DeviceError


class PacketTimeout(CommunicationError):
    """No complete status packet arrived in time."""


class CorruptPacket(CommunicationError):
    """A packet arrived with a wrong CRC, an impossible length, or from the wrong device."""


class PortLost(CommunicationError):
    """The serial port could not be opened, or failed while in use (USB cable pulled?)."""


class StatusError(DeviceError):
    """The device answered with an error number (bits 0-6 of the status error byte)."""

    def __init__(self, message: str, *, device_id: int, error: int) -> None:
        self.device_id = device_id
        self.error = error
        super().__init__(message)


class HardwareAlert(DeviceError):
    """The status packet's Alert bit is set: the device latched a hardware fault.

    For a DYNAMIXEL X motor the cause is in Hardware Error Status (70), and the motor has
    switched its torque off; only a reboot clears it.
    """

    def __init__(self, message: str, *, device_id: int) -> None:
        self.device_id = device_id
        super().__init__(message)
