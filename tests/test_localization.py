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
