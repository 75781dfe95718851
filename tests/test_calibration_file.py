"""The calibration file a mission references: what it holds, and errors with file:line:column."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from missions.calibration_file import load_calibration
from missions.errors import MissionError
from missions.loader import load_mission
from perception.calibrated import CalibratedClassifier
from perception.classifiers import make_classifier

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "lab_calibrated.yaml"
SHIPPED = ROOT / "missions" / "calibration" / "lab_calibrated.yaml"


def copy_mission(folder: Path, calibration_text: str | None = None, mission_text: str | None = None) -> Path:
    """The calibrated lab mission in ``folder``, with its calibration file (possibly edited) beside it."""
    (folder / "calibration").mkdir(exist_ok=True)
    if calibration_text is not None:
        (folder / "calibration" / "lab_calibrated.yaml").write_text(calibration_text)
    path = folder / "lab_calibrated.yaml"
    path.write_text(mission_text if mission_text is not None else MISSION.read_text())
    return path


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_the_shipped_mission_loads_its_calibration_and_learned_model() -> None:
    mission = load_mission(MISSION)
    cal = load_calibration(SHIPPED)
    assert set(mission.colour_spec.classes) == set(mission.colours) == set(cal.classes)
    assert mission.spec.localization.measurement_model == cal.measurement_model
    assert isinstance(make_classifier(mission.colour_spec), CalibratedClassifier)
    # what the file says about itself
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d$", cal.created)
    assert cal.source.kind == "sim" and cal.source.mission.endswith("lab_calibrated.yaml")
    assert cal.accuracy["labels_match_truth"] == "13/13"
    for row in cal.measurement_model.values():
        assert min(row.values()) > 0 and sum(row.values()) == pytest.approx(1.0, abs=1e-9)


def test_a_missing_calibration_names_the_mission_field_and_the_command(tmp_path: Path) -> None:
    mission = copy_mission(tmp_path)
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    text = mission.read_text()
    message = str(info.value)
    assert message.startswith(f"{mission}:{line_of(text, 'file: calibration/')}:")
    assert "colours.file" in message and "mission calibrate" in message


@pytest.mark.parametrize(("label", "edit", "needle", "expected"), [
    ("unknown key", lambda t: t.replace("spread:", "sprad:"), "sprad:", r"sprad: unknown field"),
    ("bad covariance", lambda t: re.sub(r"(cov:\n\s+- \[)[^,]+", r"\g<1>-1.0", t, count=1), "- [-1.0",
     r"classes\.\w+\.cov: expected a symmetric positive semi-definite"),
    ("probability out of range", lambda t: t.replace("nothing: 0.0", "nothing: 1.5", 1), "nothing: 1.5",
     r"measurement_model\.\w+\.nothing: Input should be less than or equal to 1"),
])
def test_a_broken_calibration_file_is_an_error_at_its_line(tmp_path: Path, label: str, edit, needle: str,
                                                          expected: str) -> None:
    text = edit(SHIPPED.read_text())
    assert text != SHIPPED.read_text(), "the edit did not change the file"
    mission = copy_mission(tmp_path, text)
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    message = str(info.value)
    cal_file = tmp_path / "calibration" / "lab_calibrated.yaml"
    assert re.match(rf"^{re.escape(str(cal_file))}:(\d+):(\d+): ", message), message
    assert int(message[len(str(cal_file)) + 1:].split(":")[0]) == line_of(text, needle), message
    assert re.search(expected, message), message


def test_a_calibration_for_another_map_is_refused(tmp_path: Path) -> None:
    data = yaml.safe_load(SHIPPED.read_text())  # as if calibrated for a map without blue
    del data["classes"]["blue"], data["measurement_model"]["blue"]
    for row in data["measurement_model"].values():
        row["nothing"] = round(row["nothing"] + row.pop("blue"), 6)
    mission = copy_mission(tmp_path, yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(MissionError, match=r"colours\.file: the calibration .* has no model for blue"):
        load_mission(mission)


def test_the_learned_model_needs_calibrated_colours(tmp_path: Path) -> None:
    text = (ROOT / "missions" / "lab.yaml").read_text()
    start = text.index("  measurement_model:")
    end = text.index("  control: forward")
    broken = text[:start] + "  measurement_model: calibration\n" + text[end:]
    path = tmp_path / "lab.yaml"
    path.write_text(broken)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}:{line_of(broken, 'measurement_model: calibration')}:")
    assert "needs colours.method: calibrated" in str(info.value)


def test_the_classifier_starts_from_the_calibration_floor_and_reads_its_colours() -> None:
    mission = load_mission(MISSION)
    classifier = make_classifier(mission.colour_spec)
    model = mission.colour_spec.model
    for name, c in model.classes.items():  # each colour's mean, as the camera saw it on the lap
        rgb = c.mean * np.maximum(model.floor_rgb - model.line_rgb, 8.0) + model.line_rgb
        assert classifier.classify(rgb) == name
    assert classifier.classify(model.floor_rgb) == "nothing"
    assert classifier.classify(0.7 * model.floor_rgb + 0.3 * model.line_rgb) == "nothing"
