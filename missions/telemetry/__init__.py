"""Run logs: every run written as MCAP with JSON-schema channels, and read back.

MCAP because Foxglove, PlotJuggler and Rerun open it as it is; JSON channels because a
person (and ``jq``) can read them without generated code. See :mod:`.channels` for what
is logged, :mod:`.writer` for how, :mod:`.reader` for reading a log, even a cut-off one.
"""
