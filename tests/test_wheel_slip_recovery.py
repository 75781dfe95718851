"""A wheel-slip burst during a patch crossing leaves the robot beside the tape, heading away from it.

Soak seed 13 of the wheel_slips fault (benchmarks/suite/faults.py): the slip yaws the robot off the
tape while it crosses office 4's patch, which odometry does not see; the crossing comes off the patch
~0.17 m beside the tape, where the line was "last seen" by then, so the first back-up is no distance
and the sweep in place cannot reach the tape. The search's last resort, reversing farther back along
the way the robot came and sweeping again (LineSearch.retreat_m), finds it.
"""

from __future__ import annotations

from test_faults import assert_recovered, run_lab


def test_slip_off_the_tape_on_a_patch_is_recovered() -> None:
    slip = {"at_s": 17.16, "duration_s": 3.426, "left": -0.277, "right": 0.224}  # soak seed 13
    result, hal = run_lab({"wheel_slips": [slip]}, targets=[4, 6], seed=13)
    assert_recovered(result, hal)
