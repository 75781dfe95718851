"""A robot put down facing the wrong way notices from the colours' order and turns round.

Before localization.direction, lab.yaml's robot put down against the map's order followed the
tape backwards, re-localized on almost every patch and never delivered (33 re-localizations in
300 simulated seconds).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from localization.bayes import LoopBayesFilter
from localization.direction import DirectionCheck
from missions.backends import open_backend
from missions.commands.sweep import run_one
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission, load_mission_text
from missions.runner import run_mission

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"
LAB_DATA = yaml.safe_load(LAB.read_text())
OFFICES = LAB_DATA["map"]["offices"]
COLOURS = ["blue", "green", "yellow", "orange"]


def lab_check(offices: list[str] = OFFICES, kernel: dict[int, float] | None = None) -> DirectionCheck:
    sm = LAB_DATA["localization"]["state_model"]
    kernel = kernel if kernel is not None else dict(zip(sm["offsets"], sm["forward"]))
    filt = LoopBayesFilter(offices, {+1: kernel}, LAB_DATA["localization"]["measurement_model"])
    direction = LAB_DATA["localization"]["direction"]
    return DirectionCheck(filt, +1, window=direction["window"], bayes_factor=direction["bayes_factor"])


def test_colours_read_in_reverse_order_say_so_and_where_the_robot_is() -> None:
    check = lab_check()
    office, verdicts = 5, []
    for _ in range(10):
        office = (office - 1) % len(OFFICES)
        verdicts.append(check.observe(OFFICES[office]))
    assert not any(v.reversed for v in verdicts[:-1])  # it waits for a full window
    assert verdicts[-1].reversed and int(np.argmax(verdicts[-1].belief)) == office


def test_driving_the_right_way_with_misreads_never_says_reversed() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        check, office = lab_check(), int(rng.integers(len(OFFICES)))
        for _ in range(36):  # three laps: a misread in ten, a missed patch in fifty
            office = (office + (2 if rng.random() < 0.02 else 1)) % len(OFFICES)
            colour = OFFICES[office]
            if rng.random() < 0.1:
                colour = str(rng.choice([c for c in COLOURS if c != colour]))
            assert not check.observe(colour).reversed


def test_a_map_that_reads_the_same_both_ways_round_never_says_reversed() -> None:
    offices = ["green", "blue", "green", "blue", "green", "blue"]  # reversed, it is itself one office on
    check = lab_check(offices)
    for k in range(30):
        assert not check.observe(offices[(-k) % len(offices)]).reversed
    assert not lab_check(kernel={-1: 0.03, 0: 0.94, 1: 0.03}).observable  # 'stay': no direction to tell


def against(mission: Path = LAB, faults: dict | None = None, targets: list[int] | None = None,
            **localization: object) -> object:
    data = yaml.safe_load(mission.read_text())
    data["sim"]["start_facing"] = "against"
    data["sim"]["faults"] = faults or {}
    if targets is not None:
        data["targets"] = targets
    data["localization"].update(localization)
    return load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{mission} (put down against)", base_path=mission)


def run(mission: object, max_time_s: float) -> tuple[dict, list]:
    hal = open_backend(mission, name="sim", seed=1)
    result = run_mission(compile_mission(mission), hal, max_time_s=max_time_s)
    return result.summary(), result.state.events


def test_put_down_against_the_map_the_robot_turns_round_and_delivers_everything() -> None:
    s, events = run(against(), 300.0)
    assert s["outcome"] == "completed" and s["delivered"] == [4, 6, 8] and not s["false_deliveries"], s["reason"]
    assert s["true_offices"][0] == 11  # put down past office 11, facing it: the first office it met
    turns = [data for _, kind, data in events if kind == "turned_round"]
    asked = [data for _, kind, data in events if kind == "wrong_way_round"]
    assert len(turns) == len(asked) == 1 and asked[0]["office"] == asked[0]["true_office"]
    assert abs(turns[0]["turned_deg"] - 180.0) < 2.0 and s["last_command"] == [0.0, 0.0]
    # the belief rests on the window's 10 readings: office 4, the second reading after the turn, is served
    # then (fewer than min_updates 3 taken since), not a lap later (134 s when only those counted)
    kinds = [kind for _, kind, _ in events]
    after = kinds[kinds.index("turned_round"):]
    assert after[:after.index("delivery_started")].count("bayes_update") == 2 and s["sim_time_s"] < 100.0


def test_a_camera_dropout_mid_turn_pauses_the_half_turn_and_it_goes_on_from_there() -> None:
    # the turn runs from 47.7 s to 50.5 s; frames stop at 48.8 s, the stale-camera guard holds the wheels
    s, events = run(against(faults={"camera_dropouts": [{"at_s": 48.8, "duration_s": 1.0}]}), 300.0)
    guarded = [t for t, kind, data in events if kind == "guard_triggered"]
    asked = [t for t, kind, _ in events if kind == "wrong_way_round"]
    turned = [t for t, kind, _ in events if kind == "turned_round"]
    assert len(asked) == len(turned) == len(guarded) == 1 and asked[0] < guarded[0] < turned[0]  # paused mid-turn
    assert s["outcome"] == "completed" and s["delivered"] == [4, 6, 8], s["reason"]  # started again, it turned
    assert not any(kind == "search_started" for _, kind, _ in events)  # past the tape and searched: failed


def test_a_search_at_a_place_met_again_after_turning_round_is_not_a_repeat() -> None:
    # a 0.25 m gap in the tape after office 3: driving backwards the robot loses the line there (43 s), searches
    # and drives on across it (52 s); turned round (65 s), it meets the gap again from the other side at 75 s,
    # within the 0.5 m and 30 s a repeat is counted in: taken for a third try, the search only drove on, the
    # wrong way for this side of the gap, and the mission failed at 75.6 s. (The stain soak's seed 4 showed it
    # first; the crossing now stays on the tape past that stain, tests/test_search_reach.py.)
    gap = {"line_gaps": [{"after_office": 3, "at": 0.545, "length_m": 0.25}]}
    s, events = run(against(faults=gap), 300.0)
    turned = next(t for t, kind, _ in events if kind == "turned_round")
    after = [data for t, kind, data in events if kind == "search_started" and t > turned]
    assert after and after[0]["repeat"] == 0  # a new loss; a second search there is a repeat of that one
    assert s["outcome"] == "completed" and s["delivered"] == [4, 6, 8], s["reason"]


def test_without_the_direction_test_it_circles_the_wrong_way_and_never_delivers() -> None:
    s, events = run(against(direction=None), 80.0)  # what localization.direction fixes (9 re-localizations by 80 s)
    assert s["delivered"] == [] and sum(kind == "relocalize" for _, kind, _ in events) >= 6


def test_the_turn_round_works_in_a_drawn_world_turned_round_on_its_start() -> None:
    s = run_one(against(ROOT / "missions" / "lab_course.yaml", targets=[4]), 1, max_time_s=300.0)  # a sweep's row
    assert s["outcome"] == "completed" and not s["false_deliveries"] and not s["missed_targets"], s["reason"]
    assert s["turns_round"] == 1


def test_a_tree_that_asks_for_turns_but_cannot_make_them_is_a_located_error(tmp_path: Path) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["tree"] = {"ReactiveSequence": {"children": [
        "Perceive",
        {"ReactiveFallback": {"children": [
            {"Sequence": {"children": ["NewPatch", "DoubleCheck", "BayesUpdate"]}}, "FollowLine"]}}]}}
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(MissionError) as exc:
        compile_mission(load_mission(path))
    assert "no TurnRound node" in str(exc.value) and f"{path}:" in exc.value.where
    assert exc.value.field == "localization.direction"
