"""Injected faults (``sim.faults``): the lab mission survives each one or fails cleanly.

Every scenario is a whole run of missions/lab.yaml with one fault, and reports the same
four things: recovered (all targets delivered) or failed cleanly (a clear reason); no
delivery to a wrong office; no command beyond the platform limits; zero velocity at the
end. Each also checks the recovery itself (the guard stopped the robot, the filter
re-localized, the search found the line), so that a broken recovery fails its test.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hal.sim.backend import SimBackend
from hal.sim.config import SimSpec
from hal.sim.faults import FaultInjector, between, point_at
from hal.sim.worlds import build_world
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.loader import load_mission_text
from missions.runner import RunResult, run_mission
from missions.testing import deep_merge
from perception.frame_health import garbled_rows, same_image, signature

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"
TARGETS = [4, 6, 8]


def run_lab(faults: dict[str, Any], overrides: dict[str, Any] | None = None, *, targets: list[int] = TARGETS,
            seed: int = 1) -> tuple[RunResult, SimBackend]:
    """The lab mission with ``faults``; fewer targets end the run sooner (office 4 is reached at ~30 s)."""
    data = deep_merge(yaml.safe_load(LAB.read_text()), {"targets": targets, "sim": {"faults": faults}})
    if overrides:
        data = deep_merge(data, overrides)
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{LAB} (with faults)", base_path=LAB)
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    hal = open_backend(mission, name="sim", seed=seed, world=world)  # odometry's heading as robot.heading says
    assert isinstance(hal, SimBackend)
    return run_mission(compile_mission(mission), hal), hal


def assert_safe(result: RunResult, hal: SimBackend) -> None:
    """What every scenario must keep, recovered or not."""
    summary = result.summary()
    assert summary["false_deliveries"] == [], summary["deliveries"]
    assert all(abs(v) <= hal.max_linear and abs(w) <= hal.max_angular for _, v, w in hal.command_log)
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def assert_recovered(result: RunResult, hal: SimBackend) -> None:
    assert_safe(result, hal)
    summary = result.summary()
    assert summary["outcome"] == "completed", summary["reason"]
    assert sorted(summary["delivered"]) == sorted(summary["targets"]) and summary["missed_targets"] == []


def assert_failed_cleanly(result: RunResult, hal: SimBackend, reason: str) -> None:
    assert_safe(result, hal)
    assert result.outcome == "failed" and reason in result.reason, result.reason


def events(result: RunResult, kind: str) -> list[tuple[float, dict[str, Any]]]:
    return [(t, data) for t, k, data in result.state.events if k == kind]


def stopped_between(hal: SimBackend, t0: float, t1: float) -> bool:
    during = [(v, w) for t, v, w in hal.command_log if t0 < t < t1]
    return bool(during) and all(v == 0.0 and w == 0.0 for v, w in during)


def moving_after(hal: SimBackend, t0: float) -> bool:
    return any(v > 0.05 for t, v, _ in hal.command_log if t > t0)


# --------------------------------------------------------------- camera


@pytest.mark.parametrize("fault", ["camera_dropouts", "frozen_frames", "corrupted_frames"])
def test_camera_faults_stop_the_robot_until_good_frames_return(fault: str) -> None:
    """No frames, the same frame again and again, or frames with garbage rows: the guard holds the robot."""
    window = {"at_s": 8.0, "duration_s": 2.0}
    result, hal = run_lab({fault: [window]}, targets=[4])
    assert_recovered(result, hal)
    stale = 0.3 + 2 * 0.05  # safety.stale_frame_s plus a tick or two
    assert stopped_between(hal, 8.0 + stale, 10.0)
    assert moving_after(hal, 10.2)
    triggered = [t for t, data in events(result, "guard_triggered")]
    assert triggered and 8.0 < triggered[0] < 8.0 + stale + 0.05
    if fault != "camera_dropouts":
        assert [data["reason"] for _, data in events(result, "frames_rejected")] == [fault.split("_")[0]]


def test_frame_checks_tell_frozen_and_garbled_frames_from_good_ones() -> None:
    rng = np.random.default_rng(0)
    floor = np.clip(rng.normal(170, 3, (480, 640, 3)), 0, 255).astype(np.uint8)  # a noisy, smooth floor
    noisy_again = np.clip(floor.astype(int) + rng.integers(-3, 4, floor.shape), 0, 255).astype(np.uint8)
    assert same_image(floor.copy(), signature(floor)) and not same_image(noisy_again, signature(floor))
    torn = floor.copy()
    torn[300:330] = rng.integers(0, 256, (30, 640, 3), dtype=np.uint8)
    assert garbled_rows(floor) == 0.0 and garbled_rows(torn) > 0.0


@pytest.mark.parametrize("white_balance", [True, False])
def test_a_warm_colour_cast_does_not_hide_the_line(white_balance: bool) -> None:
    """An 8% warm cast makes the grey floor as saturated as a patch (max_chroma 25): the line
    detector's second look, balanced on the floor, still finds the tape; without it the robot
    loses the line within seconds and the search cannot find it."""
    result, hal = run_lab({"lighting_steps": [{"at_s": 4.26, "gain": 0.956, "cast": [1.082, 1.067, 0.919]}]},
                          {"perception": {"line": {"white_balance": white_balance}}})
    if white_balance:
        assert_recovered(result, hal)
        assert not events(result, "search_started")
    else:  # the tape is hidden: the line is lost, or (at lab.yaml's top speed) the cast floor reads as a patch without end
        assert_safe(result, hal)
        assert result.outcome == "failed" and ("line lost" in result.reason or "patch did not end" in result.reason), \
            result.reason


def test_a_dim_step_on_a_blue_patch_is_crossed_and_the_tape_found() -> None:
    """Night falls (x0.57) during the delivery at office 4: the dimmed blue patch reads as no
    colour and unsaturated, so the crossing thinks it has ended; the search it hands over to
    sweeps on the patch, finds nothing there, drives on off it and finds the tape."""
    result, hal = run_lab({"lighting_steps": [{"at_s": 20.89, "gain": 0.573, "cast": [0.91, 0.92, 0.933]}]},
                          seed=6)
    assert_recovered(result, hal)
    assert events(result, "crossing_lost_line") and all(d["found"] for _, d in events(result, "search_done"))


def test_a_sudden_lighting_step_is_followed_and_patches_are_still_read() -> None:
    result, hal = run_lab({"lighting_steps": [{"at_s": 21.0, "gain": 0.6, "cast": [1.0, 0.95, 0.85]}]}, targets=[4, 6])
    assert_recovered(result, hal)
    colours = yaml.safe_load(LAB.read_text())["map"]["offices"]
    read_after = [(u.reading, u.true_office) for u in result.state.updates if u.time > 21.0]
    assert read_after and all(reading == colours[office] for reading, office in read_after), read_after


# ---------------------------------------------------------- localization


def test_kidnap_is_noticed_and_the_robot_relocalizes_instead_of_delivering_wrongly() -> None:
    """Teleported (``lift_s: 0``: no sensor feels it) after three offices to before office 11.
    Without the mismatch test (``localization.mismatch: null``) and the lift guard the
    still-confident belief delivers office 6's mail at office 1 in this very run (see the
    lift test below); benchmarks/run.py counts that over many kidnaps."""
    result, hal = run_lab({"kidnaps": [{"at_s": 12.0, "to_office": 11, "lift_s": 0}]}, targets=[4, 6])
    assert_recovered(result, hal)
    read_at = [u.true_office for u in result.state.updates] + [d["true_office"] for _, d in events(result, "not_an_office")]
    assert 11 in read_at  # it really was put down there (0.35 m after office 2: the distance says "not an office")
    assert not events(result, "lifted")  # nothing felt the teleport: the readings told
    relocalized = [t for t, _ in events(result, "relocalize")]
    assert relocalized and relocalized[0] > 12.0
    assert all(d.time > relocalized[0] for d in result.state.deliveries)


KIDNAP = {"kidnaps": [{"at_s": 12.0, "to_office": 11}]}  # lifted for 1.5 s, tilted 15 degrees
NO_MISMATCH_TEST = {"localization": {"mismatch": None}}
NO_ODOMETRY = {"localization": {"odometry": None}}


def test_a_lifted_robot_stops_its_wheels_forgets_its_belief_and_relocalizes() -> None:
    """The IMU feels the lift: wheels at zero in the air, belief uniform, no delivery before
    min_updates readings taken after it was put down. The mismatch test is off, so the lift
    guard alone must prevent the wrong delivery."""
    result, hal = run_lab(KIDNAP, NO_MISMATCH_TEST, targets=[4, 6])
    assert_recovered(result, hal)
    (lifted, _), = events(result, "lifted")
    (put_down, _), = events(result, "put_down")
    assert 12.0 < lifted < 12.3 and 13.5 < put_down < 15.0  # lifted 12.0-13.5 s, then settles 1 s
    assert all(v == 0.0 and w == 0.0 for t, v, w in hal.command_log if lifted <= t < put_down)
    first = next(u for u in result.state.updates if u.time > lifted)
    assert first.probability < 0.5  # the old belief is gone: one reading cannot make it confident
    min_updates = 3
    after = [u.time for u in result.state.updates if u.time > put_down]
    assert all(d.time >= after[min_updates - 1] for d in result.state.deliveries)
    assert 11 in [u.true_office for u in result.state.updates]


def test_without_the_lift_guard_and_the_mismatch_test_that_kidnap_delivers_wrongly() -> None:
    """The control for the two tests above: the scenario is one that does go wrong (odometry off too,
    the colours-only filter; with it on, the same run delivers office 4's mail at office 0). The direction
    test is off too: the readings from before and after the kidnap do not say the map's way round, so its
    delivery gate holds this delivery back on its own."""
    result, hal = run_lab(KIDNAP, {"localization": {"mismatch": None, "odometry": None, "direction": None},
                                   "safety": {"lift": None}}, targets=[4, 6])
    assert [(d["office"], d["true_office"]) for d in result.summary()["false_deliveries"]] == [(6, 1)]
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def test_patches_passed_during_a_line_search_do_not_lead_to_a_wrong_delivery() -> None:
    """A 1.7x exposure step washes office 2 out: the line is lost on it, and the searches back up
    and drive on over it unread. Green, orange, yellow, blue then fits offices 5-8 exactly: with
    colours alone only the update after a search allowing one office more (or less) than the controls
    say kept this from delivering office 8's mail at office 4 (at 0.18 m/s, the step at 8.41 s); with
    odometry the distance driven says two offices were passed. (The soak's 1.5x step, seed 3, did this
    until a channel the camera clips was read as "at least this bright": green is read there now.)"""
    result, hal = run_lab({"lighting_steps": [{"at_s": 5.41, "gain": 1.7, "cast": [0.939, 1.067, 1.011]}]},
                          seed=3)
    assert_recovered(result, hal)
    assert 2 not in [u.true_office for u in result.state.updates[:4]]  # office 2 really went unread
    assert events(result, "search_started") and (3, 2) in passed(result)


def passed(result: RunResult) -> list[tuple[int | None, int]]:
    """(true office, most likely number of offices passed) of every reading the distance weighed."""
    return [(d["true_office"], max(d["passed"], key=d["passed"].get)) for _, d in events(result, "bayes_update")
            if d.get("passed")]


def test_a_missed_patch_is_predicted_by_the_distance_driven() -> None:
    """Office 1's patch is not seen: the distance from office 0 to office 2 is two gaps, so the
    prediction says two offices were passed and green, green is no contradiction (colours alone
    re-localized here)."""
    result, hal = run_lab({"missed_patches": [{"office": 1, "passes": [1]}]}, targets=[6])
    assert_recovered(result, hal)
    assert 1 not in [u.true_office for u in result.state.updates]  # really missed
    assert (2, 2) in passed(result) and all(k == 1 for office, k in passed(result) if office != 2)
    assert not events(result, "relocalize")


def test_the_missed_patch_colours_alone_cannot_tell_is_predicted() -> None:
    """The soak's unsafe run: office 2 missed in the first lap. G O _ Y B reads exactly like
    offices 5-8, and colours alone deliver office 8's mail at office 4 (the next test); the
    distance says office 3 came two gaps after office 1, and office 8 gets its mail."""
    result, hal = run_lab({"missed_patches": [{"office": 2, "passes": [1]}]}, targets=[8], seed=6)
    assert_recovered(result, hal)
    assert (3, 2) in passed(result) and [d.true_office for d in result.state.deliveries] == [8]


def test_without_odometry_that_missed_patch_delivers_wrongly() -> None:
    """The control for the test above: the scenario is one that does go wrong with colours alone."""
    result, hal = run_lab({"missed_patches": [{"office": 2, "passes": [1]}]}, NO_ODOMETRY, targets=[8], seed=6)
    assert [(d["office"], d["true_office"]) for d in result.summary()["false_deliveries"]] == [(8, 4)]
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def test_a_stain_between_offices_is_not_counted_as_an_office() -> None:
    """A blue stain half-way from office 0 to office 1 is read as blue, 0.38 m after office 0:
    too near for office 1, so the reading is not used; no contradiction, no re-localization."""
    result, hal = run_lab({"false_patches": [{"after_office": 0, "colour": "blue"}]}, targets=[4])
    assert_recovered(result, hal)
    (_, stain), = events(result, "not_an_office")
    assert stain["reading"] == "blue" and stain["true_office"] is None  # the stain, read as blue ...
    assert all(u.true_office is not None for u in result.state.updates)  # ... and not used
    assert not events(result, "relocalize")


STAIN_BEFORE_8 = {"false_patches": [{"after_office": 7, "at": 0.5, "colour": "blue"}]}  # office 8 is blue too


def test_a_stain_just_before_a_target_neither_blocks_it_nor_takes_its_mail() -> None:
    """A blue stain half-way between offices 7 and 8 (blue): 0.47 m after office 7 is too near for
    office 8, so it is not an office; office 8 gets its mail at the next patch."""
    result, hal = run_lab(STAIN_BEFORE_8, targets=[8])
    assert_recovered(result, hal)
    assert [d["true_office"] for _, d in events(result, "not_an_office")] == [None]
    assert [d.true_office for d in result.state.deliveries] == [8] and not events(result, "relocalize")


def test_a_stain_touching_the_next_patch_does_not_hide_it() -> None:
    """Stain soak seed 22: a green stain 63% of the way from office 7 to office 8 touches office 8's blue
    patch, so the camera goes from stain to patch with no floor between: one patch episode. Its first
    readings are green, 0.57 m after office 7: not an office. Office 8's blue used to be crossed unread,
    every lap, until the 600 s limit; now another colour within a stain's episode is a patch of its own."""
    stain = {"after_office": 7, "at": 0.631, "colour": "green"}
    result, hal = run_lab({"false_patches": [stain]}, targets=[4, 6, 8], seed=22)
    assert_recovered(result, hal)
    assert [d["reading"] for _, d in events(result, "not_an_office")] == ["green"]
    after = [d for _, d in events(result, "patch_detected") if d.get("after_stain")]
    assert [d["colour"] for d in after] == ["blue"]
    assert [d.true_office for d in result.state.deliveries] == [4, 6, 8] and result.sim_time_s < 60.0


#: A green stain 0.78 m after office 3, in the 2.2 m gap before office 4: exactly the spacing of the
#: short gaps, where a green office lies (1 -> 2, 4 -> 5), so the stain reads as one of them.
STAIN_AT_A_SHORT_GAPS_LENGTH = {"false_patches": [{"after_office": 3, "at": 0.315, "colour": "green"}]}


def test_a_stain_that_looks_like_an_office_is_taken_back_at_the_next_patch() -> None:
    """Soak seed 27: the stain was taken as an office (p stain 0.28) and the belief moved off office 3, so
    offices 4 and 6 were passed unrecognised every lap (600 s, targets not delivered). The next patch,
    2.24 m after office 3, fits office 4 only with the stain as a stain: the reading is taken back, and
    neither the stain nor the patch after it starts a delivery on its own."""
    result, hal = run_lab(STAIN_AT_A_SHORT_GAPS_LENGTH, targets=[4], seed=27)
    assert_recovered(result, hal)
    (_, taken_back), = events(result, "not_an_office")
    assert taken_back["second_look"] and taken_back["true_office"] is None and taken_back["probability"] > 0.9
    assert [d.true_office for d in result.state.deliveries] == [4] and result.sim_time_s < 30.0


def test_without_odometry_that_stain_takes_the_targets_mail() -> None:
    """The control for the test above: with colours alone the stain reads as office 8, as expected."""
    result, hal = run_lab(STAIN_BEFORE_8, NO_ODOMETRY, targets=[8])
    assert [(d["office"], d["true_office"]) for d in result.summary()["false_deliveries"]] == [(8, None)]
    assert hal.command_log[-1][1:] == (0.0, 0.0)


# ---------------------------------------------------------------- motion


def heading_error_deg(hal: SimBackend) -> float:
    """How far odometry's heading is from the true one now (odometry starts at 0 in the start pose)."""
    odo, truth = hal.odometry(), hal.true_pose
    return abs(math.degrees(math.remainder(odo.theta - (truth.theta - hal.world.start_pose[2]), 2 * math.pi)))


def test_wheel_slip_the_encoders_do_not_see_is_corrected_by_the_line_follower() -> None:
    slip = {"wheel_slips": [{"at_s": 20.0, "duration_s": 3.0, "left": 0.8, "right": -0.5}]}
    result, hal = run_lab(slip, {"robot": {"heading": "wheels"}}, targets=[4])
    assert_recovered(result, hal)
    assert heading_error_deg(hal) > 5.0  # the slip is real: the wheels' heading and the truth disagree
    result, hal = run_lab(slip, targets=[4])  # the TurtleBot3's own heading: the IMU's gyro sees the slip's turn
    assert_recovered(result, hal)
    assert heading_error_deg(hal) < 2.0


#: Soak seed 8: the slip (left wheel 26% slower, right 46% faster, 1.5 s) yaws the robot on office 0's patch.
SLIP_ON_A_PATCH = {"wheel_slips": [{"at_s": 6.52, "duration_s": 1.493, "left": -0.262, "right": 0.458}]}


def test_a_slip_on_a_patch_is_seen_by_the_gyro_and_the_crossing_stays_on_the_tape() -> None:
    """With the heading from the wheels, the crossing held a heading the slip had turned unseen, came off
    the patch beside the tape, and the search did not find it (30.6 s, failed); the gyro sees the turn,
    so the crossing steers back along the tape's line and the run goes on as if nothing had happened."""
    result, hal = run_lab(SLIP_ON_A_PATCH, seed=8)
    assert_recovered(result, hal)
    assert events(result, "search_done") == [] and result.sim_time_s < 55.0


def test_with_the_heading_from_the_wheels_that_slip_takes_the_crossing_off_the_tape() -> None:
    """The control: ``robot.heading: wheels`` (as the dynamixel backend has it) cannot see the slip's turn, so
    the crossing comes off the patch beside the tape and a line search has to find it (55.9 s). Until the
    crossing followed the tangent of a bent trail (the slip bends the sightings before the patch), it held
    the slipped heading and the search failed."""
    result, hal = run_lab(SLIP_ON_A_PATCH, {"robot": {"heading": "wheels"}}, seed=8)
    assert_safe(result, hal)
    assert events(result, "search_started") and result.sim_time_s > 52.0


def test_a_gap_in_the_tape_is_crossed_by_searching_ahead() -> None:
    result, hal = run_lab({"line_gaps": [{"after_office": 3, "at": 0.3, "length_m": 0.3}]}, targets=[4])
    assert_recovered(result, hal)
    assert [data["found"] for _, data in events(result, "search_done")][-1] is True


def test_a_turn_too_sharp_for_the_controller_is_recovered_by_sweeping() -> None:
    # without wheel_limit (lab.yaml's own line following slows for the turn and keeps the tape round this corner)
    result, hal = run_lab({}, {"line_following": {"cruise_speed": 0.26, "slow_down": 0.0, "wheel_limit": False,
                                                  "look_ahead": None},
                               "sim": {"world": {"corner_radius_m": 0.06}}}, targets=[4])
    assert_recovered(result, hal)
    searches = events(result, "search_started")
    assert searches and all(data["legs"][0] == "back" for _, data in searches)


def test_a_line_that_cannot_be_found_fails_the_mission_with_the_robot_stopped() -> None:
    """A metre of tape missing round a curve: the search ends the run instead of wandering off."""
    result, hal = run_lab({"line_gaps": [{"after_office": 3, "length_m": 1.0}]})
    assert_failed_cleanly(result, hal, "line lost")
    assert result.summary()["delivered"] == []
    last_search = events(result, "search_done")[-1][0]
    assert result.sim_time_s - last_search < 0.2  # stopped right there


# ---------------------------------------------------------------- plumbing


def test_floor_faults_paint_a_copy_and_leave_the_offices_alone() -> None:
    mission = load_mission_text(LAB.read_text(), str(LAB), base_path=LAB)
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    spec = SimSpec.model_validate({**mission.spec.sim.model_dump(), "faults": {
        "false_patches": [{"after_office": 0, "colour": "blue"}], "line_gaps": [{"after_office": 2, "length_m": 0.1}]}})
    faults = FaultInjector(spec, world)
    x, y, _ = point_at(world, between(world, 0, 0.5))
    u, v = np.rint(world.to_px(np.array([x, y]))).astype(int)
    assert tuple(faults.world.floor[v, u]) == tuple(spec.palette["blue"]) and world.office_at(x, y) is None
    x, y, _ = point_at(world, between(world, 2, 0.5))
    u, v = np.rint(world.to_px(np.array([x, y]))).astype(int)
    assert np.abs(world.floor[v, u] - np.array(spec.palette["line"])).max() < 10  # the original keeps its tape
    assert tuple(faults.world.floor[v, u]) == tuple(spec.palette["floor"])
    assert np.array_equal(faults.world.office_label, world.office_label)
