"""DYNAMIXEL Protocol 2.0: the pure packet codec (``protocol``, ``crc``) and a serial link.

The codec never touches a port, so it is tested byte for byte against the e-manual's
example packets; :class:`~hal.real.dynamixel.link.DynamixelLink` adds the transport.
"""

from hal.real.dynamixel.link import DynamixelLink
from hal.real.dynamixel.protocol import BROADCAST_ID, Instruction, Packet, PacketReader

__all__ = ["BROADCAST_ID", "DynamixelLink", "Instruction", "Packet", "PacketReader"]
