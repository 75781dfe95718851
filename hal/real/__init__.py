"""The real robots: TurtleBot3 through its OpenCR board, or two XM430 wheel motors on a U2D2.

Both speak DYNAMIXEL Protocol 2.0 (``dynamixel/``) and share the clock, the command
watchdog, reconnecting and stopping (``robot.py``); the camera is ``capture.py``.
Nothing here imports the simulator.
"""
