"""Which way round, with the distances driven too, and no delivery before the readings say the map's way.

Random drawn labs put down against the map (benchmarks/random_labs.py --drawings --facing against,
labs 910121-910160) made 8 false deliveries in 40 runs: the filter, which assumes the map's way
round, grew sure of a wrong office (a reading taken for a stain, a distance that fits a skip) before
the colours-only direction test had seen enough to turn round, and delivered there. Now the test
weighs the distance driven between readings against the spacing map driven either way, and a
delivery needs to be sure of the office *and* of the direction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from localization.bayes import LoopBayesFilter
from localization.config import Odometry
from localization.direction import DirectionCheck, mirror_symmetric
from localization.odometry import SpacingModel

ROOT = Path(__file__).resolve().parents[1]
LAB_DATA = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
LOC = LAB_DATA["localization"]
#: a drawn lab's map (random lab 910141) and an uneven spacing like its world's
OFFICES = ["green", "orange", "blue", "yellow", "orange", "orange", "yellow", "orange", "blue", "green", "orange"]
SPACING = [1.1, 0.8, 1.6, 1.2, 0.9, 1.9, 1.0, 1.4, 0.8, 1.7, 1.3]


def spacing_model(spacing: list[float] = SPACING) -> SpacingModel:
    odo = Odometry(spacing_m=spacing)  # the odometry error model's defaults
    return SpacingModel(spacing, sigma_floor_m=odo.sigma_floor_m, sigma_fraction=odo.sigma_fraction,
                        not_an_office_prior=odo.not_an_office_prior)


def check(offices: list[str] = OFFICES) -> DirectionCheck:
    sm = LOC["state_model"]
    filt = LoopBayesFilter(offices, {+1: dict(zip(sm["offsets"], sm["forward"]))}, LOC["measurement_model"])
    return DirectionCheck(filt, +1, window=LOC["direction"]["window"], bayes_factor=LOC["direction"]["bayes_factor"])


def drive(direction: DirectionCheck, start: int, step: int, readings: int, spacing: SpacingModel | None):
    """Readings met driving ``step`` (+1 the map's way, -1 the other) from ``start``, with the distances."""
    office, verdicts = start, []
    for i in range(readings):
        nxt = (office + step) % len(OFFICES)
        gap = SPACING[office] if step > 0 else SPACING[nxt]
        office = nxt
        verdicts.append(direction.observe(OFFICES[office], gap if i else None, spacing))
    return verdicts


def test_the_mirrored_spacing_drives_each_gap_the_other_way() -> None:
    model = spacing_model()
    mirrored = model.mirrored()
    n = len(SPACING)
    assert np.allclose(mirrored.ahead(-1), [SPACING[(x - 1) % n] for x in range(n)])  # office x back to x - 1
    assert np.allclose(mirrored.ahead(-2), [SPACING[(x - 1) % n] + SPACING[(x - 2) % n] for x in range(n)])
    assert np.allclose(mirrored.spacing, np.roll(SPACING, 1)) and np.allclose(mirrored.ahead(0), 0.0)


def test_the_distances_tell_the_direction_in_a_few_readings_the_colours_cannot() -> None:
    for start in range(len(OFFICES)):
        with_distances = drive(check(), start, -1, 4, spacing_model())[-1]
        colours_only = drive(check(), start, -1, 4, None)[-1]
        assert check().forward_probability(with_distances) < 0.1  # driven the other way: no delivery
        assert with_distances.log_factor > colours_only.log_factor + 2.0
        along = drive(check(), start, +1, 4, spacing_model())[-1]
        assert check().forward_probability(along) > 0.99  # driven the map's way: deliveries go ahead


def test_put_down_either_way_is_even_odds_a_turn_round_settles_it_and_being_lifted_unsettles_it() -> None:
    direction = check()
    first = direction.observe(OFFICES[3])
    assert direction.forward_probability(first) == 0.5  # one reading says nothing of the direction
    direction.turned()  # the window was 1e5 times likelier the other way round: now it drives the map's way
    assert direction.forward_probability(direction.observe(OFFICES[4])) > 0.9999
    direction.reset()  # lifted: put down again, either way round
    assert direction.forward_probability(direction.observe(OFFICES[5])) == 0.5


def test_where_the_loop_reads_the_same_both_ways_round_the_direction_does_not_hold_deliveries() -> None:
    offices = ["green", "blue", "green", "blue", "green", "blue"]
    direction = check(offices)
    assert direction.forward_probability(direction.observe("green")) == 1.0
    assert mirror_symmetric(offices, spacing_model([1.0] * 6))
    assert not mirror_symmetric(offices, spacing_model([1.0, 2.0, 1.0, 1.0, 1.0, 1.0]))  # the gaps tell
    assert not mirror_symmetric(OFFICES)


def test_lab_yaml_on_a_drawn_loop_put_down_against_the_map_delivers_nothing_falsely() -> None:
    """Random lab 910127's drawing with lab.yaml's colours: before, office 3 was delivered as office 9 at
    the third reading (seed 1), long before the turn round."""
    from missions.commands.sweep import run_one
    from missions.loader import load_mission_text

    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    data["sim"]["world"].update({"width_m": 6.768, "height_m": 2.831, "corner_radius_m": 0.569})
    data["map"].update({"offices": ["orange", "blue", "green", "blue", "orange", "green", "green", "yellow", "orange",
                                    "blue"], "start_before": 7})
    data["targets"] = [4, 8, 9]
    data["sim"]["start_facing"] = "against"
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), "lab.yaml on drawing 910127",
                                base_path=ROOT / "missions" / "lab.yaml")
    s = run_one(mission, 1, max_time_s=200.0)
    assert s["turns_round"] == 1 and not s["false_deliveries"], s["false_deliveries"]
    assert s["outcome"] == "completed" and sorted(s["delivered"]) == [4, 8, 9]


#: random lab 910184's map: driven the other way round, only two readings a lap (the blues' neighbours) differ
NEAR_MIRROR = ["green", "orange", "blue", "blue", "green", "yellow", "green", "yellow", "orange", "yellow", "green",
               "yellow"]


def test_a_loop_that_reads_nearly_the_same_both_ways_round_is_turned_on_the_running_sum() -> None:
    reversed_at, windows = None, []
    direction, office = check(NEAR_MIRROR), 8
    for k in range(1, 37):  # three laps the other way round
        office = (office - 1) % len(NEAR_MIRROR)
        verdict = direction.observe(NEAR_MIRROR[office])
        windows.append(verdict.log_factor)
        if verdict.reversed and reversed_at is None:
            reversed_at = k
    assert max(windows) < direction.log_threshold  # no 10-reading window is 1e5 times likelier reversed ...
    assert reversed_at is not None and reversed_at <= 24  # ... but the readings since put down are, within two laps
    direction, office = check(NEAR_MIRROR), 8
    for _ in range(36):  # driven the map's way, it never says reversed
        office = (office + 1) % len(NEAR_MIRROR)
        assert not direction.observe(NEAR_MIRROR[office]).reversed
