"""Direct tests of contracts that mutation sampling found unguarded (issue 10, "the safety net").

Each test here pins one rule so that a small plausible bug in it fails a test named after
the rule, not an unrelated tolerance somewhere else. ``benchmarks/mutation_check.py``
applies those bugs one at a time and checks that the named test catches each.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import py_trees
import pytest
from emulators.rig import drive, wait_for

from behaviours.localize import BayesUpdate
from behaviours.registry import node_types
from behaviours.state import MissionState, TurnRequest
from hal.real.diffdrive import LSB_PER_MPS, XM430_VELOCITY_LIMIT, wheel_speeds
from localization.bayes import Estimate
from localization.config import Localization
from missions.compiler import new_state, node
from missions.errors import MissionError
from missions.loader import load_mission
from missions.testing import SimRig

Status = py_trees.common.Status
ROOT = Path(__file__).resolve().parents[1]
LAB_PATH = ROOT / "missions" / "lab.yaml"
LAB = LAB_PATH.read_text()
SEED = load_mission(ROOT / "missions" / "seed.yaml")


# ------------------------------------------------------- the delivery decision (BayesUpdate)


class ScriptedFilter:
    """Stands in for the Bayes filter: whatever is read, the estimate is the one set here."""

    def __init__(self, n: int = 12) -> None:
        self.belief = np.full(n, 1.0 / n)
        self.next = Estimate(0, 1.0 / n)

    def predict(self, u: int) -> None: ...

    def shift_mix(self, weights: object) -> None: ...

    def update(self, reading: str) -> None: ...

    def relocalize(self, mix: float) -> None: ...

    def predictive(self) -> dict[str, float]:
        return {}

    def estimate(self) -> Estimate:
        return self.next


class Clock:
    """The two things BayesUpdate asks of a backend: the time, and the truth (none here)."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        self.t += 0.05
        return self.t

    def ground_truth(self) -> None:
        return None


def bayes(**settings: object) -> tuple[BayesUpdate, MissionState, ScriptedFilter]:
    """A BayesUpdate with the seed mission's localization (``settings`` override), on a fake state."""
    cfg = Localization.model_validate({**SEED.spec.localization.model_dump(), **settings})
    filt = ScriptedFilter()
    state = new_state(SEED)  # the seed's run state: targets 4, 6, 8 on 12 offices
    state.filter = filt  # type: ignore[assignment]
    leaf = BayesUpdate("Bayes update", cfg)
    leaf.setup(hal=Clock(), state=state)
    return leaf, state, filt


def read_patch(leaf: BayesUpdate, state: MissionState, filt: ScriptedFilter, office: int, p: float) -> None:
    """One double-checked reading after which the filter believes ``office`` with probability ``p``."""
    state.last_checked_colour = "blue"
    filt.next = Estimate(office, p)
    assert leaf.tick_once() is None and leaf.status == Status.SUCCESS


def test_an_office_already_delivered_is_never_queued_again() -> None:
    leaf, state, filt = bayes()
    read_patch(leaf, state, filt, 4, 0.99)
    assert state.pending is not None and state.pending.office == 4
    state.finish_delivery(1.0)  # what FinishDelivery does once the delivery manoeuvre is over
    assert state.delivered_offices == [4]
    read_patch(leaf, state, filt, 4, 0.99)
    assert state.pending is None  # 4 is a target, but done
    read_patch(leaf, state, filt, 6, 0.99)
    assert state.pending is not None and state.pending.office == 6  # the remaining ones still are


def test_an_office_that_is_not_a_target_is_never_queued() -> None:
    leaf, state, filt = bayes()
    read_patch(leaf, state, filt, 5, 0.99)
    assert state.pending is None


def test_deliver_confidence_is_a_strict_threshold_as_in_the_report() -> None:
    """The report's code delivers when ``self.conf > 0.5`` (seed.yaml: deliver_confidence 0.5):
    a belief of exactly the threshold does not deliver, anything above it does."""
    leaf, state, filt = bayes(deliver_confidence=0.5)
    read_patch(leaf, state, filt, 4, 0.5)
    assert state.pending is None
    read_patch(leaf, state, filt, 4, math.nextafter(0.5, 1.0))
    assert state.pending is not None and state.pending.office == 4


def test_the_schema_says_more_than_for_deliver_confidence() -> None:
    description = Localization.model_fields["deliver_confidence"].description or ""
    assert "more than" in description and "at least" not in description


def test_a_confident_belief_waits_for_min_updates_readings() -> None:
    leaf, state, filt = bayes(min_updates=3)
    for _ in range(2):
        read_patch(leaf, state, filt, 4, 0.99)
        assert state.pending is None  # sure of office 4, but only 1, then 2 readings
    read_patch(leaf, state, filt, 4, 0.99)
    assert state.pending is not None and state.pending.office == 4 and len(state.updates) == 3


def test_with_min_updates_zero_the_first_confident_reading_delivers() -> None:
    leaf, state, filt = bayes(min_updates=0)
    read_patch(leaf, state, filt, 4, 0.99)
    assert state.pending is not None


# ------------------------------------------------------------- clamping keeps the curvature


@pytest.mark.parametrize("v,w", [(0.2, 1.4), (0.26, 1.82), (0.1, -1.8), (-0.2, 1.0)])
def test_a_clamped_sharp_turn_keeps_its_curvature_on_the_xm430_backend(backends, v: float, w: float) -> None:
    backend = backends("dynamixel")  # not started: clamping is arithmetic
    lin, ang = backend.clamp(v, w)
    assert max(abs(s) for s in wheel_speeds(lin, ang)) * LSB_PER_MPS <= XM430_VELOCITY_LIMIT + 1e-6
    assert abs(lin) < abs(v)  # the wheel limit did scale it down ...
    assert ang / lin == pytest.approx(w / v, rel=0.02)  # ... along the same arc (whole velocity units: ~1%)


def test_the_emulated_wheels_follow_the_clamped_arc(xm430, backends) -> None:
    robot = backends("dynamixel", xm430)
    drive(robot, 0.2, 0.2, 1.4)  # 7.0 rad per metre; the outer wheel would need 0.40 m/s
    assert wait_for(lambda: xm430.body_velocity()[0] > 0.05)
    v, w = xm430.body_velocity()
    assert w / v == pytest.approx(7.0, rel=0.02)


@pytest.mark.parametrize("v,w", [(0.2, 1.4), (0.26, 0.9), (-0.2, 1.0)])
def test_a_clamped_sharp_turn_keeps_its_curvature_on_the_turtlebot_backend(backends, v: float, w: float) -> None:
    backend = backends("turtlebot")  # not started: clamping is arithmetic
    lin, ang = backend.clamp(v, w)
    assert abs(lin) < abs(v)
    assert ang / lin == pytest.approx(w / v, rel=0.03)  # the firmware's 0.01 m/s and 0.01 rad/s units: ~2%


# --------------------------------------------------- located errors: line AND column, optional keys


def column_of(text: str, needle: str, line: int) -> int:
    return text.splitlines()[line - 1].index(needle) + 1


def located(tmp_path: Path, text: str) -> tuple[int, int, str]:
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    match = re.match(rf"^{re.escape(str(path))}:(\d+):(\d+): (.*)$", message)
    assert match, message
    return int(match.group(1)), int(match.group(2)), match.group(3)


#: (label, pattern, replacement, the text the error points at, the field it names); the patterns
#: match lab.yaml whatever its values are, so that tuning the mission does not break these tests.
POINTED = [
    ("misspelt required key", r"cruise_speed:", "cruise_sped:", "cruise_sped", "line_following.cruise_sped"),
    ("value out of range", r"cruise_speed: [0-9.]+", "cruise_speed: 0.5", "0.5", "line_following.cruise_speed"),
    ("key inside a flow mapping", r"(controller: \{.*) kd:", r"\1 kdd:", "kdd", "line_following.controller.kdd"),
    ("value inside a flow mapping", r"enter_frames: [0-9]+", "enter_frames: 99", "99", "patch_detection.enter_frames"),
]


def broken(pattern: str, replacement: str) -> tuple[str, int]:
    """lab.yaml with the first match of ``pattern`` replaced, and the line it is on."""
    text, n = re.subn(pattern, replacement, LAB, count=1)
    assert n == 1, f"lab.yaml has no {pattern!r} any more"
    start = re.search(pattern, LAB).start()  # type: ignore[union-attr]
    return text, LAB.count("\n", 0, start) + 1


@pytest.mark.parametrize("pattern,replacement,at,field", [c[1:] for c in POINTED], ids=[c[0] for c in POINTED])
def test_a_mission_check_error_points_at_the_line_and_column(tmp_path: Path, pattern: str, replacement: str,
                                                             at: str, field: str) -> None:
    text, expected_line = broken(pattern, replacement)
    line, column, message = located(tmp_path, text)
    assert (line, column) == (expected_line, column_of(text, at, expected_line)), message
    assert message.startswith(field + ":"), message


def test_the_mission_check_command_prints_line_and_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from missions.commands.cli import mission_main

    text, line = broken(r"slow_down:", "slow_dwn:")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    assert mission_main(["check", str(bad)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"mission: error: {bad}:{line}:{column_of(text, 'slow_dwn', line)}: line_following.slow_dwn: unknown field")


#: A misspelt optional key in a section of each layer that owns its settings (the key has a
#: default, so without extra="forbid" the typo would load and the default would silently apply).
OPTIONAL_TYPOS = [
    ("behaviours/config.py", r"slow_down:", "slow_dwon:", "line_following.slow_dwon"),
    ("localization/config.py", r"uniform_mix:", "uniform_mx:", "localization.uniform_mx"),
    ("perception/config.py", r"smoothing_px:", "smoothing:", "perception.line.smoothing"),
    ("hal/config.py", r"baudrate:", "baud_rate:", "robot.baud_rate"),
    ("hal/sim/config.py", r"noise_sigma:", "noise_sgima:", "sim.noise_sgima"),
    ("missions/schema.py", r"runner: \{tick_hz:", "runner: {tick_hzz: 5, tick_hz:", "runner.tick_hzz"),
]


@pytest.mark.parametrize("pattern,replacement,field", [c[1:] for c in OPTIONAL_TYPOS], ids=[c[0] for c in OPTIONAL_TYPOS])
def test_a_typo_in_an_optional_key_is_an_error(tmp_path: Path, pattern: str, replacement: str, field: str) -> None:
    text, expected_line = broken(pattern, replacement)
    line, _, message = located(tmp_path, text)
    assert message.startswith(f"{field}: unknown field"), message
    assert "did you mean" in message and line == expected_line


# ----------------------------------------------------- a pre-empted motion leaf stops the wheels

#: Settings that keep each motion node busy for a while from where the rig starts (on the tape,
#: before the first patch), so that pre-empting it interrupts a manoeuvre.
BUSY = {
    "DriveFor": {"speed": 0.1, "s": 5.0},
    "TimedTurn": {"deg": 90.0},
    "OdometryTurn": {"deg": 90.0},
    "CrossPatch": {"mode": "timed", "duration_s": 5.0},
    "DoubleCheck": {"duration_s": 5.0},
    "DriveDistance": {"m": 2.0, "speed": 0.1},
    "TurnBy": {"deg": 90.0},
}
#: Motion nodes that finish on their first tick, stopping the wheels themselves (nothing to pre-empt).
INSTANT = {"FailTask"}
#: Motion nodes that hold the wheels at zero while running (nothing to interrupt).
STILL = {"Halt", "WhileLifted"}
MOVING = sorted(name for name, nt in node_types().items() if getattr(nt.cls, "moves", False))


def test_every_motion_node_is_covered() -> None:
    assert {"FollowLine", "DriveFor", "TimedTurn", "OdometryTurn", "CrossPatch", "SearchLine", "DoubleCheck"} <= set(MOVING)


@pytest.mark.parametrize("type_name", MOVING)
def test_pre_empting_a_motion_node_leaves_a_zero_command(type_name: str) -> None:
    if type_name in INSTANT:
        pytest.skip(f"{type_name} finishes on its first tick")
    rig = SimRig.from_mission(LAB_PATH, seed=1)
    try:
        if type_name == "SearchLine":  # look away from the tape first, so that there is something to search for
            rig.hal.command(0.0, 1.2)
            while rig.hal.now() < 1.4:
                rig.tick(py_trees.behaviours.Running("wait"))
        leaf = node(rig.mission, type_name, type_name, **BUSY.get(type_name, {}))
        rig.setup(leaf)
        if type_name == "TurnRound":  # asked to turn round, as BayesUpdate does when the colours come reversed
            rig.state.turn_round = TurnRequest(0.0, np.full(rig.state.n_offices, 1.0 / rig.state.n_offices), 20.0)
        for _ in range(5):
            assert rig.tick(leaf) == Status.RUNNING, f"{type_name} finished: give it settings in BUSY"
        if type_name not in STILL:
            assert rig.hal.last_command != (0.0, 0.0), f"{type_name} was not moving: give it settings in BUSY"
        leaf.stop(Status.INVALID)  # what a parent does when a higher-priority branch takes over
        assert rig.hal.last_command == (0.0, 0.0)
        rig.hal.advance(rig.period)
        assert rig.hal.last_command == (0.0, 0.0)
    finally:
        rig.close()
