"""The console scripts' first module: nothing here imports the mission code until signals are handled.

``run-mission`` and ``mission`` start in :mod:`mission_runner.entry`. The ``missions`` package
itself is not imported first, because importing any of it (hal's image limits, typing, ...)
is already a window in which Ctrl-C would be a traceback.
"""
