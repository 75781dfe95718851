"""Gaps in the tape that lab.yaml's line following could not cross at its top speed (the line_gaps soak).

Two kinds failed: a gap in a corner, where driving straight on (while lost, and the search's drive on
past the place) leaves the camera beside the tape's arc; and a gap reaching from one patch nearly to
the next, where the search's drive on went over the next patch without reading it (while searching,
patches are not tracked) and ran out on it. Each test is one soak run written out literally.
"""

from __future__ import annotations

from typing import Any

from test_faults import assert_failed_cleanly, assert_recovered, events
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


def test_a_gap_just_after_a_patch_is_bridged_by_the_far_sweep() -> None:
    """Soak seed 26: 0.35 m missing just after office 4's patch. The crossing comes off the patch into the
    gap; its sweep in place saw no tape, the drive on 0.5 m did not find it, and the mission failed. The
    search now also looks along the image's far edge (tests/test_search_reach.py): at the end of the drive
    on it sees the tape beyond the gap there and creeps on to it."""
    result, hal = run_lab({"after_office": 4, "at": 0.496, "length_m": 0.349}, seed=26, targets=[4, 6, 8])
    assert_recovered(result, hal)
    assert events(result, "crossing_lost_line") and events(result, "search_done")[0][1]["found"] is True


def test_tape_seen_far_ahead_while_backing_up_is_driven_to_not_shuttled_at() -> None:
    """Soak seed 28: 0.13 m missing halfway from office 1 to office 2. Driving on while lost stopped with the
    tape beyond the gap in mid-image, just short of the line band; the search then backed up, the far edge
    caught that tape's end, the robot crept towards it, lost it at the band's edge and backed again: 80 s of
    shuttling, then the line was "lost at the same place 3 times". Tape seen straight ahead while backing up
    now ends the back leg: the search drives on to it, found at once."""
    result, hal = run_lab({"after_office": 1, "at": 0.517, "length_m": 0.13}, seed=28, targets=[4, 6, 8])
    assert_recovered(result, hal)
    searches = events(result, "search_started")
    assert len(searches) == 1 and searches[0][1]["repeat"] == 0
    started, done = searches[0][0], events(result, "search_done")[0]
    assert done[1]["found"] is True and done[0] - started < 10.0  # seconds, not the 80 s of shuttling


def test_a_gap_where_a_straight_meets_a_corner_is_found_by_sweeping_on_the_way() -> None:
    """Held-out soak seed 71: 0.37 m missing where the straight after office 3 runs into the corner, so the
    tape past the gap lies 0.34 m on and 0.11 m aside, turned 35 degrees. The tape was straight where the
    line was lost (no bend to drive along); driving 0.5 m straight on passed beside the tape's end out of
    view, and the mission failed. The drive on now stops part way to sweep, looking across the whole image."""
    gap = {"after_office": 3, "at": 0.513, "length_m": 0.368}
    result, hal = run_lab(gap, seed=71, targets=[4])
    assert_recovered(result, hal)
    repeat = [data for _, data in events(result, "search_started") if data["repeat"] == 1]
    assert repeat and repeat[0]["legs"] == ["ahead", "turn", "turn", "turn", "ahead"]
    assert events(result, "search_done")[-1][1]["found"] is True


def test_without_the_sweep_on_the_way_that_gap_still_fails_cleanly() -> None:
    """The control: ``sweep_ahead_m: 0`` drives straight on as before and fails, stopped, with no false delivery."""
    gap = {"after_office": 3, "at": 0.513, "length_m": 0.368}
    search = {"line_following": {"lost_line": {"search": {"sweep_ahead_m": 0}}}}
    result, hal = run_lab_with({"line_gaps": [gap]}, search, targets=[4], seed=71)
    assert_failed_cleanly(result, hal, "not found 0.5 m further on")
