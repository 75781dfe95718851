"""Test a behaviour on the simulator in a few lines (``SimRig``; the ``sim_rig`` pytest fixture)."""

from missions.testing.rig import SimRig, deep_merge

__all__ = ["SimRig", "deep_merge"]
