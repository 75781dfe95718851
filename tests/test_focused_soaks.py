"""The focused soaks (benchmarks/corner_gaps.py, benchmarks/calibrated_soak.py): which runs they pick."""

from __future__ import annotations

import pytest

from benchmarks import calibrated_soak, corner_gaps
from benchmarks.suite.focused import tally
from missions.backends import sim_world
from missions.loader import load_mission


@pytest.fixture(scope="module")
def lab_world():
    return sim_world(load_mission(corner_gaps.LAB))


def test_corner_gaps_are_the_soak_gaps_whose_far_end_lies_aside(lab_world) -> None:
    """Held-out soak seeds 71 and 89 (the two gaps that failed, 0.11 and 0.08 m aside) are corner gaps;
    most of the soak's gaps lie on a straight or inside a corner and are not."""
    picked = dict(corner_gaps.corner_gaps(lab_world, list(range(51, 101))))
    assert {71, 89} <= set(picked) and len(picked) <= 10
    assert corner_gaps.aside_m(lab_world, picked[71]) == pytest.approx(0.11, abs=0.01)
    straight = {"after_office": 0, "at": 0.5, "length_m": 0.3}  # between offices 0 and 1: one straight
    assert abs(corner_gaps.aside_m(lab_world, straight)) < 0.01


def test_the_calibrated_soak_refuses_a_fault_it_does_not_know(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        calibrated_soak.main(["--faults", "line_gap"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--faults: expected some of camera_dropouts" in err and "found line_gap" in err


def test_a_tally_counts_clean_failures_apart_from_unsafe_runs() -> None:
    rows = [{"seed": 1, "recovered": True}, {"seed": 2, "recovered": False, "failed_cleanly": True},
            {"seed": 3, "recovered": False, "failed_cleanly": False}]
    assert tally(rows, "1-3") == {"seeds": "1-3", "runs": 3, "recovered": 1, "unsafe": 1, "failed": [2, 3]}
