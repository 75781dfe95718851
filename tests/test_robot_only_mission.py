"""Issue 14 item 8: a mission meant only for the robot needs no sim: section; --sim on it is a clear error."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from missions.commands.cli import mission_main, run_mission_main
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission
from missions.testing import SimRig

ROOT = Path(__file__).resolve().parents[1]
NO_SIM = "this mission has no sim: section (it is for the robot only), so it cannot run on the simulator"


@pytest.fixture
def robot_only(tmp_path: Path) -> Path:
    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    del data["sim"]
    path = tmp_path / "robot_only.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_mission_without_sim_loads_checks_and_compiles(robot_only: Path, capsys) -> None:
    mission = load_mission(robot_only)
    assert mission.spec.sim is None
    compile_mission(mission)
    assert mission_main(["check", str(robot_only)]) == 0
    assert mission_main(["show", str(robot_only)]) == 0
    assert "Follow line" in capsys.readouterr().out


def test_sim_on_a_robot_only_mission_is_a_clear_error(robot_only: Path, capsys) -> None:
    assert run_mission_main([str(robot_only), "--sim", "--max-time", "1", "--no-log"]) == 2
    assert capsys.readouterr().err == f"run-mission: error: {robot_only}: {NO_SIM}; add a sim: section with the " \
                                      "world, or leave out --sim\n"
    assert mission_main(["calibrate", str(robot_only), "--sim", "--out", "/dev/null"]) == 2
    assert NO_SIM in capsys.readouterr().err
    with pytest.raises(MissionError, match="no sim: section"):
        SimRig.from_mission(str(robot_only))


def test_without_a_robot_it_does_not_suggest_sim(robot_only: Path, tmp_path: Path, capsys) -> None:
    code = run_mission_main([str(robot_only), "--port", str(tmp_path / "no-port"), "--camera", str(tmp_path / "no.mp4"),
                             "--max-time", "1", "--no-log"])
    err = capsys.readouterr().err
    assert code == 1 and "a real robot)" in err and "--sim" not in err


def test_the_simulator_backend_without_sim_is_located(robot_only: Path, tmp_path: Path) -> None:
    data = yaml.safe_load(robot_only.read_text())
    data["robot"]["backend"] = "sim"
    path = tmp_path / "sim_without_sim.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(MissionError, match=r"sim_without_sim\.yaml:\d+:\d+: robot\.backend: the simulator needs "
                                           r"the mission's sim: section"):
        load_mission(path)
