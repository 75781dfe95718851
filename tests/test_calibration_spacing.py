"""The patch spacing learned on the calibration lap (``localization.odometry.spacing_m: calibration``).

On the robot ``spacing_m: world`` means nothing about the lab, so without measured distances the
filter had colours alone. The calibration lap drives the loop once with the wheels' odometry: the
distance from each patch's start to the next is the spacing the runs measure.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from test_calibration import calibrate_cli, simulate, small_mission

from hal.sim.spacing import world_spacing
from localization.odometry import spacing_from_lap
from missions.errors import MissionError
from missions.loader import load_mission


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`mission calibrate --sim` of the small loop, then the mission switched to the lap's spacing."""
    folder = tmp_path_factory.mktemp("spacing")
    mission = small_mission(folder)
    code, _, err = calibrate_cli(str(mission), "--sim", "--seed", "3")
    assert code == 0, err
    data = yaml.safe_load(mission.read_text())
    data["localization"]["odometry"] = {"spacing_m": "calibration"}
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    return mission


def test_the_lap_writes_the_distance_from_each_patch_to_the_next_as_the_world_has_it(calibrated: Path) -> None:
    data = yaml.safe_load((calibrated.parent / "calibration" / "small.yaml").read_text())
    loaded = load_mission(calibrated)
    truth = world_spacing(loaded.colours, loaded.start_before, loaded.spec.sim, loaded.base_dir)
    assert data["spacing_m"] == pytest.approx(list(truth), abs=0.05)  # the odometry's few centimetres
    assert loaded.spec.localization.odometry.spacing_m == data["spacing_m"]  # what the filter gets


def test_a_run_with_the_lap_spacing_weighs_the_distance_driven(calibrated: Path) -> None:
    summary = simulate(load_mission(calibrated), seed=4)
    assert summary["outcome"] == "completed" and summary["delivered"] == [2] and summary["false_deliveries"] == []


def test_a_calibration_without_spacing_is_a_located_error(calibrated: Path, tmp_path: Path) -> None:
    """A calibration from a recording (no odometry), or an older file: the error names the mission's field."""
    cal = yaml.safe_load((calibrated.parent / "calibration" / "small.yaml").read_text())
    (tmp_path / "calibration").mkdir()
    del cal["spacing_m"]
    (tmp_path / "calibration" / "small.yaml").write_text(yaml.safe_dump(cal, sort_keys=False))
    mission = tmp_path / "small.yaml"
    mission.write_text(calibrated.read_text())
    with pytest.raises(MissionError) as err:
        load_mission(mission)
    line = next(n for n, text in enumerate(mission.read_text().splitlines(), 1) if "spacing_m" in text)
    assert err.value.where.startswith(f"{mission}:{line}:") and "has no patch spacing" in err.value.detail
    cal["spacing_m"] = [0.5, 0.5]
    (tmp_path / "calibration" / "small.yaml").write_text(yaml.safe_dump(cal, sort_keys=False))
    with pytest.raises(MissionError, match="has 2 patch distances, the map 4 offices"):
        load_mission(mission)


def test_spacing_from_a_lap_starts_at_the_lap_s_first_office() -> None:
    assert spacing_from_lap([1.0, 2.0, 4.5, 5.0, 6.25], 4, first_office=2) == [0.5, 1.25, 1.0, 2.5]
    assert spacing_from_lap([1.0, 2.0, 3.0], 4, first_office=0) is None  # a patch too few
    assert spacing_from_lap([1.0, 1.0, 2.0, 3.0, 4.0], 4, first_office=0) is None  # the odometry stood still


def test_calibrate_replaces_a_calibration_that_has_no_spacing_yet(calibrated: Path) -> None:
    """`mission calibrate` on a mission asking for the lap's spacing reads its older file (made before
    spacing, or from a recording) without refusing it: the lap it is about to drive writes the distances."""
    file = calibrated.parent / "calibration" / "small.yaml"
    cal = yaml.safe_load(file.read_text())
    del cal["spacing_m"]
    file.write_text(yaml.safe_dump(cal, sort_keys=False))
    code, _, err = calibrate_cli(str(calibrated), "--sim", "--seed", "3")
    assert code == 0, err
    assert len(yaml.safe_load(file.read_text())["spacing_m"]) == 4
