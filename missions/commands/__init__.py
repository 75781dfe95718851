"""The commands a user types: run-mission, mission check/show/schema/doctor/calibrate/report, replay.

The top layer: each command loads a mission through the mission language, picks a backend
from hal's table by name, and turns every error raised on purpose into one line and an exit code.
"""
