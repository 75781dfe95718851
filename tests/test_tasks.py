"""Tasks in the mission: in order, mirrored, retried, optional or critical, and where the run stops."""

from __future__ import annotations

import math
from pathlib import Path

import py_trees
import pytest
import yaml

from behaviours.registry import build
from behaviours.state import DeliveryRecord
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission, load_mission_text
from missions.runner import run_mission
from missions.testing import SimRig

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"
Status = py_trees.common.Status


def lab_with(tmp_path: Path, **changes: object) -> Path:
    data = yaml.safe_load(LAB.read_text())
    data.pop("targets")
    data.update(changes)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run(path: Path, seed: int = 1, max_time_s: float = 900.0):
    from missions.backends import open_backend

    mission = load_mission(path)
    hal = open_backend(mission, name="sim", seed=seed)
    result = run_mission(compile_mission(mission), hal, max_time_s=max_time_s)
    return result, result.summary(), hal


def test_the_shipped_task_mission_does_its_tasks_in_order_and_stops_at_office_0() -> None:
    result, s, hal = run(ROOT / "missions" / "lab_tasks.yaml", seed=3)
    assert s["outcome"] == "completed", s["reason"]
    assert [(t["at"], t["done"], t["true_office"]) for t in s["tasks"]] == [(7, True, 7), (4, True, 4), (9, True, 9)]
    times = [t["time_s"] for t in s["tasks"]]
    assert times == sorted(times)  # 7 first, 4 on the next lap, then 9
    assert s["delivered"] == [4] and s["false_deliveries"] == []  # a pick-up is not a delivery
    assert s["finish"] == {"stopped_at_office": 0, "stopped_at_label": "0", "stopped_at_true_office": 0}
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def test_an_office_whose_task_is_not_next_is_passed_without_acting(tmp_path: Path) -> None:
    path = lab_with(tmp_path, tasks=[{"at": 8, "do": "pickup"}, {"at": 6, "do": "deliver"}])
    result, s, _ = run(path)
    assert s["outcome"] == "completed", s["reason"]
    first, second = s["tasks"]
    # on the next lap: office 6 is 10 offices (~12.5 m) on from office 8, more than 45 s at the top speed
    assert first["true_office"] == 8 and second["true_office"] == 6 and second["time_s"] > first["time_s"] + 45
    assert [e[2]["office"] for e in result.state.events if e[1] in ("delivery_started", "task_started")] == [8, 6]


def test_a_right_side_delivery_turns_right_and_a_left_one_left(tmp_path: Path) -> None:
    for side, sign in (("right", -1.0), ("left", 1.0)):
        path = lab_with(tmp_path, tasks=[{"at": 4, "do": "deliver", "side": side}])
        result, s, hal = run(path, max_time_s=200.0)
        assert s["delivered"] == [4] and s["false_deliveries"] == []
        start = next(t for t, kind, _ in result.state.events if kind == "delivery_started")
        turning = [w for t, _, w in hal.command_log if start <= t <= start + 1.0 and abs(w) > 0.2]
        assert turning and all(math.copysign(1.0, w) == sign for w in turning[:5])


def test_a_failing_task_is_retried_then_ends_the_mission_with_its_name(tmp_path: Path) -> None:
    path = lab_with(tmp_path, tasks=[{"at": 4, "do": {"wait": {"s": 5}}, "timeout_s": 1.0, "retries": 2}])
    result, s, hal = run(path, max_time_s=300.0)
    assert s["outcome"] == "failed" and "task 1 (wait 5 s at office 4) failed after 3 attempts" in s["reason"]
    states = [d["state"] for _, kind, d in result.state.events if kind == "task_state"]
    assert states == ["running", "retriable", "running", "retriable", "running", "failed"]
    assert s["tasks"][0]["state"] == "failed" and hal.command_log[-1][1:] == (0.0, 0.0)


def test_an_optional_task_that_fails_is_skipped(tmp_path: Path) -> None:
    path = lab_with(tmp_path, tasks=[{"at": 4, "do": {"wait": {"s": 5}}, "timeout_s": 1.0, "optional": True},
                                     {"at": 6, "do": "deliver"}])
    _, s, _ = run(path, max_time_s=300.0)
    assert s["outcome"] == "completed", s["reason"]
    assert [t["state"] for t in s["tasks"]] == ["failed", "finished"] and s["delivered"] == [6]


def test_a_critical_failure_with_on_failure_takes_the_mail_back(tmp_path: Path) -> None:
    path = lab_with(tmp_path, tasks=[{"at": 7, "do": "pickup"},
                                     {"at": 8, "do": {"wait": {"s": 5}}, "timeout_s": 1.0,
                                      "on_failure": {"return_to": 7}},
                                     {"at": 10, "do": "deliver"}])
    _, s, _ = run(path, max_time_s=400.0)
    assert s["outcome"] == "failed" and s["reason"].startswith("task 2 (wait 5 s at office 8) failed")
    assert [t["state"] for t in s["tasks"]] == ["finished", "failed", "waiting"]
    assert s["finish"]["stopped_at_true_office"] == 7 and s["delivered"] == []


def test_targets_and_tasks_are_one_or_the_other(tmp_path: Path) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["tasks"] = [{"at": 4, "do": "deliver"}]
    with pytest.raises(MissionError, match="either targets .* or tasks .*not both"):
        load_mission_text(yaml.safe_dump(data), "m.yaml")
    del data["targets"], data["tasks"]
    with pytest.raises(MissionError, match="neither"):
        load_mission_text(yaml.safe_dump(data), "m.yaml")


@pytest.mark.parametrize("task, where", [
    ({"at": 12, "do": "deliver"}, "tasks.0.at: office 12 is not on the map"),
    ({"at": 4, "do": "dance"}, "tasks.0.do"),
    ({"at": 4, "do": [{"spin": {"deg": 90}}]}, "tasks.0.do"),
    ({"at": 4, "do": "deliver", "retries": 11}, "tasks.0.retries"),
    ({"at": 4, "do": "deliver", "sid": "right"}, "tasks.0.sid: unknown field"),
])
def test_bad_tasks_are_located_errors(tmp_path: Path, task: dict, where: str) -> None:
    path = lab_with(tmp_path, tasks=[task])
    with pytest.raises(MissionError) as err:
        load_mission(path)
    assert where in str(err.value) and f"{path}:" in str(err.value)


def test_turn_by_turns_past_180_degrees_and_drive_distance_stops_on_odometry() -> None:
    rig = SimRig.from_mission(LAB, seed=1)
    start = rig.hal.odometry()
    assert rig.run(build("TurnBy", "turn", rig.context, {"deg": 270}), seconds=10.0) == Status.SUCCESS
    turned = (rig.hal.odometry().theta - start.theta) % (2 * math.pi)
    assert abs(math.degrees(turned) - 270) < 3.0
    before = rig.hal.odometry()
    assert rig.run(build("DriveDistance", "drive", rig.context, {"m": 0.2}), seconds=10.0) == Status.SUCCESS
    gone = math.dist((before.x, before.y), (rig.hal.odometry().x, rig.hal.odometry().y))
    assert abs(gone - 0.2) < 0.02 and rig.hal.last_command == (0.0, 0.0)


def test_a_signal_is_an_event_on_a_backend_without_a_buzzer() -> None:
    rig = SimRig.from_mission(LAB, seed=1)
    assert rig.run(build("Signal", "beep", rig.context), seconds=0.2) == Status.SUCCESS
    assert rig.state.events[-1][1] == "signal" and rig.state.events[-1][2] == {"buzzer": False}


def test_finish_laps_stops_after_that_many_laps(tmp_path: Path) -> None:
    # at office 4: offices 0-2 read green, orange, green either way round, so a task at office 2 waits for the
    # direction to show (localization.direction.put_down_along), and one lap is too short for it
    path = lab_with(tmp_path, tasks=[{"at": 4, "do": "signal"}], finish={"laps": 1})
    _, s, _ = run(path)
    assert s["outcome"] == "completed" and s["offices_visited"] == 12 and s["tasks"][0]["done"]


def test_a_queued_task_remembers_where_the_robot_believed_and_truly_was() -> None:
    rig = SimRig.from_mission(ROOT / "missions" / "lab_tasks.yaml", seed=1)
    rig.state.queue_delivery(DeliveryRecord(7, 0.95, 12.0, 6, task=0, kind="pickup"))
    task = rig.state.tasks[0]
    assert (task.state, task.believed_office, task.true_office, task.attempts) == ("running", 7, 6, 1)


def test_labels_stand_beside_indices_and_an_unquoted_number_is_a_label(tmp_path: Path) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["map"]["offices"] = [{"colour": c, "label": 101 + i} for i, c in enumerate(data["map"]["offices"])]
    data.pop("targets")
    data["tasks"] = [{"at": 105, "do": "deliver"}]  # the number on the door of office 4
    data["map"]["start_before"] = 101
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    _, s, _ = run(path, max_time_s=200.0)
    assert s["delivered"] == [4] and s["delivered_labels"] == ["105"] and s["deliveries"][0]["label"] == "105"
    assert s["tasks"][0]["at"] == 4 and s["tasks"][0]["at_label"] == "105"


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_value = st.one_of(st.integers(-20, 20), st.floats(-1e3, 1e3, allow_nan=False), st.text(max_size=6), st.booleans(),
                   st.none(), st.sampled_from(["deliver", "pickup", "signal", "left", "right", "101"]))
_step = st.dictionaries(st.sampled_from(["turn", "drive", "pause", "spin"]),
                        st.dictionaries(st.sampled_from(["deg", "m", "s", "x"]), _value, max_size=2), max_size=2)
_do = st.one_of(_value, st.lists(_step, max_size=3), st.fixed_dictionaries({"wait": st.dictionaries(
    st.sampled_from(["s", "t"]), _value, max_size=2)}))
_task = st.dictionaries(st.sampled_from(["at", "do", "side", "optional", "retries", "timeout_s", "on_failure", "oops"]),
                        st.one_of(_value, _do), max_size=6)
_finish = st.one_of(st.sampled_from(["stop", "go"]), st.dictionaries(st.sampled_from(["return_to", "laps", "x"]), _value,
                                                                     max_size=2))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tasks=st.one_of(st.lists(_task, max_size=4), _value), finish=_finish)
def test_fuzzed_tasks_sections_give_located_errors_never_a_traceback(tmp_path: Path, tasks: object,
                                                                     finish: object) -> None:
    path = lab_with(tmp_path, tasks=tasks, finish=finish)
    try:
        compile_mission(load_mission(path))
    except MissionError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
