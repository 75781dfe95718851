"""The loop Bayes filter: the report's numbers, wrap-around, normalisation, robustness."""

from __future__ import annotations

import numpy as np
import pytest

from localization.bayes import LoopBayesFilter, start_prior, transition_from_rows
from missions.compiler import new_state
from missions.loader import load_mission

MAP = ["green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"]
TABLE3 = transition_from_rows([-1, 0, 1], {
    "forward": [0.05, 0.10, 0.85], "stay": [0.05, 0.90, 0.05], "backward": [0.85, 0.10, 0.05]})
TABLE4 = {  # p(z | x) by true colour x
    "blue": {"blue": 0.60, "green": 0.20, "yellow": 0.05, "orange": 0.05, "nothing": 0.10},
    "green": {"blue": 0.20, "green": 0.60, "yellow": 0.05, "orange": 0.05, "nothing": 0.10},
    "yellow": {"blue": 0.05, "green": 0.05, "yellow": 0.65, "orange": 0.15, "nothing": 0.10},
    "orange": {"blue": 0.05, "green": 0.05, "yellow": 0.20, "orange": 0.60, "nothing": 0.10},
}


def report_filter_step(current: list[float], col: str) -> list[float]:
    """The report's own state_predict(1) + state_update(col), transcribed (its code listing)."""
    predict = [0.0] * 12
    for i in range(12):
        predict[(i - 1) % 12] += current[i] * 0.05
        predict[i % 12] += current[i] * 0.10
        predict[(i + 1) % 12] += current[i] * 0.85
    b_add, g_add, y_add, o_add = [4, 8, 9], [0, 2, 5], [3, 7, 11], [1, 6, 10]
    weights = {  # rows of the report's if/elif chain: (blue, green, yellow, orange) offices
        "blue": (0.60, 0.20, 0.05, 0.05), "green": (0.20, 0.60, 0.05, 0.05),
        "yellow": (0.05, 0.05, 0.65, 0.20), "orange": (0.05, 0.05, 0.15, 0.60),
        "nothing": (0.10, 0.10, 0.10, 0.10),
    }[col]
    out = [0.0] * 12
    for group, w in zip((b_add, g_add, y_add, o_add), weights):
        for i in group:
            out[i] = predict[i] * w
    total = sum(out)
    return [v / total for v in out]


def make(prior: np.ndarray | None = None, **kw: float) -> LoopBayesFilter:
    return LoopBayesFilter(MAP, TABLE3, TABLE4, prior=prior, **kw)


def test_first_green_reading_matches_hand_computation() -> None:
    f = make()
    f.step(1, "green")
    # uniform prior; likelihood 0.6 on 3 green offices, 0.2 on 3 blue, 0.05 on 6 others: total 2.7
    assert f.belief[[0, 2, 5]] == pytest.approx([0.6 / 2.7] * 3)
    assert f.belief[[4, 8, 9]] == pytest.approx([0.2 / 2.7] * 3)
    assert f.belief[[1, 3, 6, 7, 10, 11]] == pytest.approx([0.05 / 2.7] * 6)


def test_reproduces_the_report_code_over_a_lap_of_true_readings() -> None:
    f = make()
    current = [1.0 / 12] * 12
    for colour in MAP + MAP[:4]:
        f.step(1, colour)
        current = report_filter_step(current, colour)
        assert f.belief == pytest.approx(current, abs=1e-12)
        assert f.belief.sum() == pytest.approx(1.0)


def test_report_models_need_many_offices_even_with_perfect_readings() -> None:
    """The peer lesson: with Tables 3-4 the belief passes 0.9 only after several offices."""
    f = make()
    for k, colour in enumerate(MAP, start=1):
        f.step(1, colour)
        if f.belief[k - 1] >= 0.9:
            break
    assert k >= 5


@pytest.mark.parametrize("start,u,expected", [
    (11, 1, {0: 0.85, 11: 0.10, 10: 0.05}),   # forward past the end of the loop
    (0, -1, {11: 0.85, 0: 0.10, 1: 0.05}),    # backward past the start
    (0, 1, {1: 0.85, 0: 0.10, 11: 0.05}),
])
def test_predict_wraps_around_both_ways(start: int, u: int, expected: dict[int, float]) -> None:
    prior = np.zeros(12)
    prior[start] = 1.0
    f = make(prior)
    f.predict(u)
    for office, p in expected.items():
        assert f.belief[office] == pytest.approx(p)
    assert f.belief.sum() == pytest.approx(1.0)


def test_a_misread_does_not_kill_the_true_state() -> None:
    f = make()
    readings = MAP[:6] + ["yellow"] + MAP[7:12]  # office 6 (orange) misread as yellow
    for colour in readings:
        f.step(1, colour)
    assert f.estimate().office == 11


def test_an_impossible_reading_never_collapses_the_belief() -> None:
    model = {c: {**row, "nothing": 0.0} for c, row in TABLE4.items()}
    model = {c: {z: (p / sum(row.values())) for z, p in row.items()} for c, row in model.items()}
    f = LoopBayesFilter(MAP, TABLE3, model)
    before = f.predict(1).copy()
    f.update("nothing")
    assert np.all(np.isfinite(f.belief)) and f.belief.sum() == pytest.approx(1.0)
    assert f.belief == pytest.approx(before)
    assert f.impossible_readings == 1


def test_uniform_mix_keeps_every_state_alive() -> None:
    f = make(uniform_mix=0.01)
    for colour in MAP * 3:
        f.step(1, colour)
    assert f.belief.min() >= 0.01 / 12 - 1e-12


def test_start_prior_puts_the_belief_on_the_first_office_after_one_step() -> None:
    f = make(start_prior(12, 0, 0.9))
    f.predict(1)
    assert f.estimate().office == 0


def test_an_office_model_with_a_missed_patch_offset_is_o_n() -> None:
    kernel = transition_from_rows([0, 1, 2], {"forward": [0.1, 0.8, 0.1], "stay": [0.8, 0.1, 0.1],
                                              "backward": [0.8, 0.1, 0.1]})
    colours = ["blue", "green", "yellow", "orange"] * 2500
    f = LoopBayesFilter(colours, kernel, TABLE4)
    f.step(1, "blue")
    assert f.belief.shape == (10000,) and f.belief.sum() == pytest.approx(1.0)


def test_lab_mission_localizes_within_three_perfect_readings() -> None:
    state = new_state(load_mission("missions/lab.yaml"))
    for k, colour in enumerate(MAP[:3]):
        state.filter.step(1, colour)
    assert state.filter.estimate().office == 2
    assert state.filter.estimate().probability >= 0.9


def test_shift_mix_moves_mass_by_the_weighted_offsets_around_the_loop() -> None:
    """After a line search the next patch may be the last one again, the expected one or one more."""
    filt = LoopBayesFilter(["a", "b", "c", "d"], {1: {1: 1.0}}, {z: {"a": 0.25, "b": 0.25, "c": 0.25, "d": 0.25}
                                                                for z in "abcd"})
    filt.belief = np.array([0.0, 0.0, 0.0, 1.0])
    out = filt.shift_mix({-1: 0.2, 0: 0.4, 1: 0.4})
    assert np.allclose(out, [0.4, 0.0, 0.2, 0.4])  # office 3 -> 2 (0.2), 3 (0.4), 0 round the loop (0.4)
    assert np.isclose(out.sum(), 1.0)


# ------------------------------------------------- odometry: the distance driven between patches

from localization.odometry import Odometer, SpacingModel  # noqa: E402

#: lab.yaml's world: patches evenly spread over the straights, so gaps across a corner are longer.
SHORT, LONG = 0.767, 2.209
LAB_SPACING = [SHORT, SHORT, SHORT, LONG, SHORT, LONG, SHORT, SHORT, SHORT, LONG, SHORT, LONG]
LAB_KERNEL = transition_from_rows([-1, 0, 1, 2], {"forward": [0.01, 0.03, 0.94, 0.02],
                                                  "stay": [0.03, 0.94, 0.02, 0.01], "backward": [0.94, 0.03, 0.02, 0.01]})
LAB_MODEL = {c: {z: (0.90 if z == c else 0.05 if z == "nothing" else 0.03 if {c, z} in ({"blue", "green"},
                                                                                          {"yellow", "orange"}) else 0.01)
                 for z in ("blue", "green", "yellow", "orange", "nothing")} for c in ("blue", "green", "yellow", "orange")}


def spacing_model(spacing: list[float] = LAB_SPACING) -> SpacingModel:
    return SpacingModel(spacing, sigma_floor_m=0.04, sigma_fraction=0.04, not_an_office_prior=0.02)


def lab_filter() -> LoopBayesFilter:
    return LoopBayesFilter(MAP, LAB_KERNEL, LAB_MODEL)


def read(f: LoopBayesFilter, colour: str, distance: float | None) -> float:
    """One reading; with a distance, the odometry step. Returns p(not an office) (0 without a distance)."""
    if distance is None:
        f.predict(1)
        f.update(colour)
        return 0.0
    step = f.predict_distance(1, distance, spacing_model(), colour)
    assert step.informative
    if step.not_an_office > 0.5:
        f.undo_predict()
    else:
        f.update(colour)
    return step.not_an_office


def test_a_missed_patch_is_predicted_by_the_distance_not_misread() -> None:
    """The issue's unsafe run: office 2 missed in the first lap. Green, orange, yellow, blue then
    fits offices 5-8 exactly, and colours alone put 0.9 on office 8 while the robot is at office 4;
    with the distance driven the skipped patch is predicted (2 offices passed) and the belief is right."""
    readings = [(0, None), (1, SHORT), (3, 2 * SHORT), (4, LONG)]  # (true office, metres since the last reading)
    alone, with_distance = lab_filter(), lab_filter()
    for office, d in readings:
        read(alone, MAP[office], None)
        read(with_distance, MAP[office], d)
    assert alone.estimate().office == 8 and alone.estimate().probability > 0.9  # wrong, and sure of it
    assert with_distance.estimate().office == 4 and with_distance.estimate().probability > 0.9


def test_a_patch_entered_a_little_off_agrees_with_the_belief_and_a_teleport_does_not() -> None:
    """Random lab 9: the first patch was met just after a line search, so the next reading came 0.656 m on
    where the map says 0.767 m (2.2 sigmas). That is the odometry being off, not the robot being elsewhere,
    but the belief-weighted density (0.018) fell under the mismatch test's 0.15: the filter re-localized,
    deliveries waited for 3 agreeing readings and office 4 was passed. Agreement counts the belief the
    distance fits within 3.5 sigmas; a robot carried to another gap fits where the belief is not."""
    f = lab_filter()
    read(f, "green", None)  # one reading: green offices 0, 2, 5 (and 1 or 4 misread) share the belief
    near = f.predict_distance(1, 0.656, spacing_model(), "orange")
    assert near.agreement > 0.5
    f = lab_filter()
    for colour, d in [("green", None), ("orange", SHORT), ("green", SHORT), ("yellow", SHORT)]:
        read(f, colour, d)
    assert f.estimate().office == 3 and f.estimate().probability > 0.9
    carried = f.predict_distance(1, 0.73, spacing_model(), "yellow")  # put down before office 11: 2.2 m expected
    assert carried.agreement < 0.15


def test_a_stain_between_offices_is_not_counted_as_an_office() -> None:
    f = lab_filter()
    for office, d in [(0, None), (1, SHORT), (2, SHORT), (3, SHORT)]:
        read(f, MAP[office], d)
    before = f.belief.copy()
    assert f.estimate().office == 3
    assert read(f, "blue", 0.5 * LONG) > 0.99  # a blue stain half-way to office 4 (which is blue, too)
    assert np.array_equal(f.belief, before)  # not used: the belief stays at office 3
    assert read(f, "blue", LONG) < 0.01  # office 4, measured from office 3
    assert f.estimate().office == 4 and f.estimate().probability > 0.9


def test_a_reading_the_distance_cannot_explain_falls_back_to_colours() -> None:
    f = lab_filter()
    read(f, MAP[0], None)
    before = f.belief.copy()
    step = f.predict_distance(1, 40.0, spacing_model(), MAP[1])  # carried 40 m: no offset fits, nor a stain
    assert not step.informative and np.array_equal(f.belief, before)


def test_uneven_spacing_localizes_in_fewer_readings_than_colours_alone_allow() -> None:
    """On lab.yaml's map colours alone need 3 readings from 11 of the 12 start offices (and 3 is the
    least any window of colours is unique with); the short and long gaps tell green-orange at 0-1
    (0.77 m apart) from green-orange at 5-6 (2.21 m), so with the distance 2 readings do from 10 of 12."""
    from localization.map_limits import readings_to_localize_at_best
    assert readings_to_localize_at_best(MAP) == 3
    needed: dict[bool, list[int]] = {False: [], True: []}
    for use_distance in (False, True):
        for start in range(12):
            f = lab_filter()
            for r in range(1, 13):
                office = (start + r - 1) % 12
                read(f, MAP[office], LAB_SPACING[(office - 1) % 12] if use_distance and r > 1 else None)
                if f.belief[office] >= 0.9:
                    break
            needed[use_distance].append(r)
    assert needed[False].count(3) == 11 and max(needed[False]) == 3
    assert needed[True].count(2) == 10 and max(needed[True]) == 3


def test_uniform_spacing_adds_no_information_about_where_but_still_counts_offices() -> None:
    even = spacing_model([1.0] * 12)
    f, g = lab_filter(), lab_filter()
    for office in range(4):
        f.predict(1)
        f.update(MAP[office])
        if office == 0:
            g.predict(1)
        else:
            g.predict_distance(1, 1.0, even, MAP[office])
        g.update(MAP[office])
    assert g.estimate().office == f.estimate().office == 3
    assert g.belief[3] > f.belief[3]  # the distance rules out double reads and skips


def test_the_odometer_counts_distance_along_the_heading_and_ignores_turns_on_the_spot() -> None:
    odo = Odometer()
    odo.observe(0.0, 0.0, 0.0, 0.0)
    odo.observe(1.0, 0.0, 0.0, 1.0)  # 1 m forward
    odo.observe(1.0, 0.0, 1.5, 2.0)  # a turn in place
    odo.observe(1.0, 0.0, 1.5, 2.0)  # the same tick again: counted once
    odo.observe(1.0 - 0.3 * np.cos(1.5), -0.3 * np.sin(1.5), 1.5, 3.0)  # backing up 0.3 m
    assert odo.distance == pytest.approx(0.7, abs=1e-4)


def test_a_spacing_map_needs_one_positive_distance_per_office() -> None:
    with pytest.raises(ValueError, match="positive"):
        spacing_model([1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="spacing map has 3 offices"):
        lab_filter().predict_distance(1, 1.0, spacing_model([1.0, 1.0, 1.0]), "green")
