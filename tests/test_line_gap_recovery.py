"""Gaps in the tape that lab.yaml's line following could not cross at its top speed (the line_gaps soak).

Two kinds failed: a gap in a corner, where driving straight on (while lost, and the search's drive on
past the place) leaves the camera beside the tape's arc; and a gap reaching from one patch nearly to
the next, where the search's drive on went over the next patch without reading it (while searching,
patches are not tracked) and ran out on it. Each test is one soak run written out literally.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.compiler import compile_mission
from missions.loader import load_mission_text
from missions.runner import RunResult, run_mission
from missions.testing import deep_merge

LAB = Path(__file__).resolve().parents[1] / "missions" / "lab.yaml"


def run_lab(gap: dict[str, Any], seed: int, targets: list[int], start_before: int = 0) -> tuple[RunResult, SimBackend]:
    """missions/lab.yaml with one gap in the tape, these targets and the robot put down before this office."""
    data = deep_merge(yaml.safe_load(LAB.read_text()), {"sim": {"faults": {"line_gaps": [gap]}},
                                                        "map": {"start_before": start_before}})
    data["targets"] = targets
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{LAB} (a gap)", base_path=LAB)
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    hal = SimBackend(world, mission.spec.sim, seed=seed)
    return run_mission(compile_mission(mission), hal), hal


def assert_delivered_everything(result: RunResult, hal: SimBackend) -> None:
    summary = result.summary()
    assert summary["outcome"] == "completed", summary["reason"]
    assert sorted(summary["delivered"]) == sorted(summary["targets"]) and summary["missed_targets"] == []
    assert summary["false_deliveries"] == [], summary["deliveries"]
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def events(result: RunResult, kind: str) -> list[dict[str, Any]]:
    return [data for _, k, data in result.state.events if k == kind]


def test_a_gap_in_a_corner_is_crossed_along_the_corner() -> None:
    """Soak seed 25's gap: 0.27 m of tape missing 0.2 m into the corner after office 5 (radius 0.6 m), here
    with the robot put down just before office 5 (a shorter run). Before, the search's drive on past the
    place went 0.5 m straight and ended beside the bend: the mission failed."""
    result, hal = run_lab({"after_office": 5, "at": 0.44, "length_m": 0.27}, seed=25, targets=[8], start_before=5)
    assert_delivered_everything(result, hal)
    bends = [data["curvature"] for data in events(result, "line_lost") if "curvature" in data]
    assert bends and all(1.2 < k < 2.2 for k in bends)  # the corner's 1/0.6 m, turning left, from the trail
    assert events(result, "search_done")[-1]["found"] is True


def test_a_gap_from_one_patch_nearly_to_the_next_is_crossed_by_reading_the_next_patch() -> None:
    """Soak seed 42: 0.35 m missing between office 0's patch and office 1's, 0.37 m apart (the gap's ends
    reach both). The crossing's search drove on over office 1's patch unread and failed the mission."""
    result, hal = run_lab({"after_office": 0, "at": 0.482, "length_m": 0.35}, seed=42, targets=[2])
    assert_delivered_everything(result, hal)
    assert any(data.get("legs", [None])[-1] == "ahead" for data in events(result, "search_started"))
