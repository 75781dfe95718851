"""Gaps in the tape that lab.yaml's line following could not cross at its top speed (the line_gaps soak).

Three kinds failed: a gap in a corner, where driving straight on (while lost, and the search's drive on
past the place) leaves the camera beside the tape's arc; and a gap reaching from one patch nearly to
the next, where the search's drive on went over the next patch without reading it (while searching,
patches are not tracked) and ran out on it; and a long gap whose search took so long under lab.yaml's
light ramp that the next patch, read with the floor of before the gap, was not recognised. Each test is
one soak run written out literally.
"""

from __future__ import annotations

from typing import Any

from test_faults import assert_recovered, events
from test_faults import run_lab as run_lab_with

from hal.sim.backend import SimBackend
from missions.runner import RunResult


def run_lab(gap: dict[str, Any], seed: int, targets: list[int], start_before: int = 0) -> tuple[RunResult, SimBackend]:
    """missions/lab.yaml with one gap in the tape, these targets and the robot put down before this office."""
    return run_lab_with({"line_gaps": [gap]}, {"map": {"start_before": start_before}}, targets=targets, seed=seed)


def test_a_gap_in_a_corner_is_crossed_along_the_corner() -> None:
    """Soak seed 25's gap: 0.27 m of tape missing 0.2 m into the corner after office 5 (radius 0.6 m), here
    with the robot put down just before office 5 (a shorter run). Before, the search's drive on past the
    place went 0.5 m straight and ended beside the bend: the mission failed."""
    result, hal = run_lab({"after_office": 5, "at": 0.44, "length_m": 0.27}, seed=25, targets=[8], start_before=5)
    assert_recovered(result, hal)  # every target, no false delivery, within limits, stopped
    bends = [data["curvature"] for _, data in events(result, "line_lost") if "curvature" in data]
    assert bends and all(1.2 < k < 2.2 for k in bends)  # the corner's 1/0.6 m, turning left, from the trail
    assert events(result, "search_done")[-1][1]["found"] is True


def test_a_gap_from_one_patch_nearly_to_the_next_is_crossed_by_reading_the_next_patch() -> None:
    """Soak seed 42: 0.35 m missing between office 0's patch and office 1's, 0.37 m apart (the gap's ends
    reach both). The crossing's search drove on over office 1's patch unread and failed the mission."""
    result, hal = run_lab({"after_office": 0, "at": 0.482, "length_m": 0.35}, seed=42, targets=[2])
    assert_recovered(result, hal)  # every target, no false delivery, within limits, stopped
    assert any(data.get("legs", [None])[-1] == "ahead" for _, data in events(result, "search_started"))


def test_the_light_is_followed_while_a_long_gap_is_searched_so_the_next_patch_is_read() -> None:
    """Soak seed 26: 0.35 m missing just after office 4's patch. The crossing comes off the patch into the
    gap, and its search (a sweep, then 0.5 m on) lasts from 25 s to 39.5 s, in lab.yaml's light ramp (20-60
    s). The floor was followed only with the tape in view, so office 5's green, met at the end of the drive
    on, was read with the floor of before the gap, too far from its colour: unrecognised, driven over, and
    the mission failed at 46 s. (Seeds 6, 16, 32 and 34 of the soak failed the same way.)"""
    result, hal = run_lab({"after_office": 4, "at": 0.496, "length_m": 0.349}, seed=26, targets=[4, 6, 8])
    assert_recovered(result, hal)  # every target, no false delivery, within limits, stopped
    searches = events(result, "search_started")
    assert searches and searches[0][1]["legs"][-1] == "ahead"  # the crossing's search: sweep, then drive on
    read_after = [data["colour"] for t, data in events(result, "patch_detected") if t > searches[0][0]]
    assert read_after[:1] == ["green"]  # office 5, met by the drive on, read
