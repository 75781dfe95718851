"""Emulated serial devices on pseudo-terminals, for testing the real backends without hardware.

Each emulator answers DYNAMIXEL Protocol 2.0 on the slave side of an ``os.openpty`` pair,
keeps the device's control table, runs the device's periodic behaviour in real time, and
records every packet it receives. Its framing and CRC are written independently of
``hal.real.dynamixel`` (bit-wise CRC, explicit stuffing), so a codec bug cannot hide itself.
"""
