"""localization.odometry.spacing_m in a mission file: mistakes are located at load, and `world` (the
simulator's spacing) is never used for a real robot's lab."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from missions.commands.cli import run_mission_main
from missions.compiler import build_context, compile_mission, on_the_robot
from missions.errors import MissionError
from missions.loader import load_mission

ROOT = Path(__file__).resolve().parents[1]


def _mission(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    edit(data)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_spacing_list_of_the_wrong_length_is_located_at_load(tmp_path: Path) -> None:
    path = _mission(tmp_path, lambda d: d["localization"]["odometry"].update(spacing_m=[0.8, 0.8, 2.2]))
    with pytest.raises(MissionError, match=r"m\.yaml:\d+:\d+: localization\.odometry\.spacing_m: expected 12 distances"):
        load_mission(path)


def test_world_spacing_over_an_image_world_is_read_from_its_drawing(tmp_path: Path) -> None:
    """lab.yaml's odometry on lab_floor.yaml's drawn floor: the spacing is where the drawing has the patches
    (it was an error: 'world' knew only generated worlds, so lab.yaml could not run on a drawing)."""
    floor = yaml.safe_load((ROOT / "missions" / "lab_floor.yaml").read_text())

    def edit(d):
        d["sim"]["world"] = floor["sim"]["world"]
        d["sim"]["world"]["image"] = str(ROOT / "missions" / floor["sim"]["world"]["image"])
    mission = load_mission(_mission(tmp_path, edit))
    spacing = build_context(mission).world_spacing_m
    assert spacing is not None and len(spacing) == 12 and min(spacing) > 0.3
    generated = build_context(load_mission(ROOT / "missions" / "lab.yaml")).world_spacing_m
    assert spacing != generated  # the drawing's own, not the generated loop's
    compile_mission(mission)


def test_on_the_robot_world_spacing_is_colours_alone_and_said(tmp_path: Path, capsys) -> None:
    lab = load_mission(ROOT / "missions" / "lab.yaml")
    assert build_context(lab).world_spacing_m is not None  # simulated: the world's spacing
    robot, warning = on_the_robot(lab)
    assert robot.spec.localization.odometry is None and build_context(robot).world_spacing_m is None
    assert "lab.yaml:" in warning and "colours alone" in warning and "12 measured distances" in warning
    compile_mission(robot)
    measured = _mission(tmp_path, lambda d: d["localization"]["odometry"].update(spacing_m=[0.77] * 12))
    assert on_the_robot(load_mission(measured))[1] == ""  # measured distances are the robot's own
    # on the emulated robot the run says so once it is under way (a robot that fails to start is one error line)


def test_a_run_on_the_robot_says_it_localizes_on_colours_alone(opencr, frames, capfd) -> None:
    code = run_mission_main([str(ROOT / "missions" / "lab.yaml"), "--port", opencr.path, "--camera", str(frames),
                             "--max-time", "0.5", "--no-log", "--quiet"])
    err = capfd.readouterr().err.splitlines()
    assert code in (0, 1) and err[0].startswith("run-mission: warning: ") and "colours alone" in err[0], err
    assert sum("colours alone" in line for line in err) == 1
