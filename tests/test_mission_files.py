"""Mission files: the shipped ones load; broken ones give one clear line with file:line:column."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from missions.commands.cli import mission_main
from missions.errors import MissionError
from missions.loader import load_mission

ROOT = Path(__file__).resolve().parents[1]
LAB = (ROOT / "missions" / "lab.yaml").read_text()
SEED = (ROOT / "missions" / "seed.yaml").read_text()


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), start=1) if needle in line)


def write(tmp_path: Path, text: str, name: str = "broken.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "missions").glob("*.yaml")))
def test_shipped_missions_are_valid(name: str) -> None:
    mission = load_mission(ROOT / "missions" / name)
    assert mission.n_offices >= 2 and mission.targets


def test_seed_mission_is_the_report() -> None:
    m = load_mission(ROOT / "missions" / "seed.yaml")
    s = m.spec
    assert "".join(c[0] for c in m.colours).upper() == "GOGYBGOYBBOY"
    assert m.targets == (4, 6, 8) and m.start_before == 0
    assert s.colours.method == "thresholds"
    assert list(s.colours.classes) == ["blue", "orange", "yellow", "green"]  # get_color's order
    assert s.colours.classes["orange"].r == [215, 255] and s.colours.classes["blue"].b == [155, 255]
    assert s.line_following.controller.kp == 0.002 and s.line_following.cruise_speed == 0.03
    assert s.line_following.setpoint_px == 320 and s.perception.line.method == "column"
    assert s.double_check.duration_s == 0.5
    assert s.delivery.turn_deg == 90 and s.delivery.angular_speed == 0.2
    assert s.localization.deliver_confidence == 0.5
    assert s.localization.state_model.forward == [0.05, 0.10, 0.85]
    assert s.localization.measurement_model["yellow"]["orange"] == 0.15


def test_lab_mission_keeps_the_map_and_targets_and_names_the_robot() -> None:
    lab, seed = load_mission(ROOT / "missions" / "lab.yaml"), load_mission(ROOT / "missions" / "seed.yaml")
    assert lab.colours == seed.colours and lab.targets == seed.targets
    assert lab.spec.robot.backend == "turtlebot"


CASES = [
    ("typo key", LAB.replace("cruise_speed:", "cruise_sped:"), "cruise_sped:",
     r"line_following\.cruise_sped: unknown field .*did you mean 'cruise_speed'\?"),
    ("unknown colour", LAB.replace("yellow, blue, green, orange", "yellow, blue, grene, orange", 1),
     "grene", r"map\.offices\.5: unknown colour 'grene'; expected one of blue, green, yellow, orange"),
    ("target not on the map", LAB.replace("targets: [4, 6, 8]", "targets: [4, 6, 12]"), "targets:",
     r"targets\.2: office 12 is not on the map; expected an index 0\.\.11"),
    ("state table not normalised", LAB.replace("forward:  [0.01, 0.03, 0.94, 0.02]", "forward:  [0.01, 0.03, 0.90, 0.02]"),
     "forward:  [0.01, 0.03, 0.90", r"localization\.state_model\.forward: probabilities must sum to 1, they sum to 0\.96"),
    ("measurement row not normalised", LAB.replace("blue:   {blue: 0.90,", "blue:   {blue: 0.80,"),
     "blue:   {blue: 0.80", r"localization\.measurement_model\.blue: p\(z \| blue\) must sum to 1"),
    ("negative probability", LAB.replace("[0.01, 0.03, 0.94, 0.02]", "[-0.01, 0.05, 0.94, 0.02]"),
     "[-0.01", r"localization\.state_model\.forward\.0: Input should be greater than or equal to 0"),
    ("speed out of range", LAB.replace("cruise_speed: 0.26", "cruise_speed: 0.5"), "cruise_speed: 0.5",
     r"line_following\.cruise_speed: Input should be less than or equal to 0\.26 \(got 0\.5\)"),
    ("yaml syntax error", LAB.replace("targets: [4, 6, 8]", "targets: [4, 6, 8"), "targets: [4, 6, 8",
     r"YAML syntax error"),
    ("duplicate key", LAB.replace("targets: [4, 6, 8]", "targets: [4, 6, 8]\ntargets: [1]"), "targets: [1]",
     r"targets: duplicate key \(first defined at line \d+\)"),
    ("unknown method", LAB.replace("method: nearest", "method: nearst"), "method: nearst",
     r"colours\.method: expected one of 'thresholds', 'nearest', 'calibrated', got 'nearst'"),
]


@pytest.mark.parametrize("label,text,needle,pattern", CASES, ids=[c[0] for c in CASES])
def test_broken_mission_names_file_line_and_field(tmp_path: Path, label: str, text: str, needle: str, pattern: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    assert "\n" not in message
    match = re.match(rf"^{re.escape(str(path))}:(\d+):(\d+): ", message)
    assert match, message
    if label != "yaml syntax error":  # the parser reports where it noticed, the next token
        assert int(match.group(1)) == line_of(text, needle), message
    assert re.search(pattern, message), message


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match="no such file"):
        load_mission(tmp_path / "nope.yaml")


def test_mission_check_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = ROOT / "missions" / "lab.yaml"
    bad = write(tmp_path, LAB.replace("targets: [4, 6, 8]", "targets: [4, 6, 99]"))
    assert mission_main(["check", str(good)]) == 0
    assert mission_main(["check", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "targets.2" in err[0]


def test_run_mission_on_a_broken_file_exits_2_without_traceback(tmp_path: Path) -> None:
    bad = write(tmp_path, LAB.replace("offices: [", "offices: [[", 1))
    proc = subprocess.run([sys.executable, "-m", "missions.commands.cli", str(bad), "--sim"], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and str(bad) in proc.stderr


def test_without_sim_the_real_robot_is_used_never_the_simulator(tmp_path: Path) -> None:
    """lab.yaml names the turtlebot: with no robot attached it fails clearly, it does not simulate."""
    proc = subprocess.run([sys.executable, "-m", "missions.commands.cli", "missions/lab.yaml", "--max-time", "1",
                           "--port", str(tmp_path / "no-such-port"), "--no-log"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 1
    assert "robot.backend" in proc.stderr and "--sim" in proc.stderr and "Traceback" not in proc.stderr
    # no camera and no port here: both are said (issue 14 item 7), one line each
    assert proc.stderr.count("\n") == 2 and "cannot open serial port" in proc.stderr
