"""The calibration file `mission calibrate` writes and a mission references.

A YAML file next to the mission (``colours: {method: calibrated, file: calibration/lab.yaml}``)
holding the per-colour models, the learned measurement model and how they were obtained:
date, source and accuracy. Reading it is validated like a mission: unknown keys and bad
values are errors naming the calibration file's line and column.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pydantic
import yaml
from pydantic import Field

from missions.errors import MissionError
from missions.limits import MAX_CALIBRATION_BYTES, check_calibration_counts, read_text
from missions.schema import Mission
from missions.yaml_positions import PositionIndex, load_with_positions
from perception.calibrated import ClassModel, ColourModel
from perception.calibration import Calibration
from perception.classifiers import ClassifierSpec, LoadedCalibration
from perception.config import (
    RGB,
    CalibratedColours,
    NonNegative,
    Positive,
    Probability,
    Strict,
)

FORMAT = 1
NOTHING = "nothing"
Vector = list[float]


class ClassEntry(Strict):
    mean: Vector = Field(min_length=3, max_length=3, description="Mean normalised reading [r, g, b].")
    cov: list[Vector] = Field(min_length=3, max_length=3, description="3x3 covariance of the normalised readings.")
    samples: int = Field(ge=0, description="Frames the model was fitted on.")
    patches: int = Field(ge=0, description="Patches of this colour on the lap.")


class Source(Strict):
    kind: Literal["sim", "robot", "recording"] = Field(description="Where the lap came from.")
    mission: str = Field(description="The mission file calibrated for.")
    seed: int | None = Field(None, description="Simulator seed (sim).")
    lighting: str | None = Field(None, description="The simulated light on the lap (sim).")
    backend: str | None = Field(None, description="The robot backend (robot).")
    path: str | None = Field(None, description="The recording read: a run log, a video or an image folder.")


class CalibrationFile(Strict):
    format: Literal[1] = Field(description="File format version.")
    created: str = Field(description="When the calibration was made (local time, ISO 8601).")
    source: Source = Field(description="What was driven or read.")
    map: list[str] = Field(min_length=1, description="Office colours in driving order the lap was matched to.")
    space: Literal["floor_line"] = Field(description="Readings are (rgb - line) / (floor - line), per channel.")
    floor: RGB = Field(description="Floor colour as the camera saw it on the lap.")
    line: RGB = Field(description="Tape colour as the camera saw it on the lap.")
    spread: Positive = Field(description="Standard deviation added to every class (normalised units).")
    brightness: NonNegative = Field(description="Relative frame-to-frame brightness change allowed on a patch.")
    gate: Positive = Field(
        description="Reject gate: readings farther than this (std devs) from every colour are 'nothing'.")
    margin: NonNegative = Field(
        description="The best colour must beat the best explanation without it by this (std devs).")
    read_share: Probability = Field(description="Share of patch-like frames read as a colour on the lap.")
    classes: dict[str, ClassEntry] = Field(min_length=1, description="Colour name -> model.")
    measurement_model: dict[str, dict[str, Probability]] = Field(
        description="p(z | x): smoothed confusion matrix of the double-checked reading."
    )
    confusion_counts: dict[str, dict[str, int]] = Field(description="The counts it was smoothed from (+1 each).")
    detection: dict[str, Any] = Field(description="Patch detection statistics on the lap.")
    accuracy: dict[str, Any] = Field(description="Accuracy summary on the lap.")
    lap: dict[str, Any] = Field(description="The patches met: office, colour, time.")
    notes: list[str] = Field([], description="Anything unusual about the lap.")
    spacing_m: list[Positive] | None = Field(
        None, description="Distance the wheels drove from each office's patch to the next one's on the lap, "
        "metres, in map order (`localization.odometry.spacing_m: calibration`); absent when the lap had no "
        "odometry (a recording).")

    def to_model(self) -> ColourModel:
        classes = {name: ClassModel(np.array(c.mean, dtype=np.float64), _symmetric(c.cov),
                                    c.samples, c.patches) for name, c in self.classes.items()}
        return ColourModel(classes, np.array(self.floor, dtype=np.float64), np.array(self.line, dtype=np.float64),
                           self.spread, self.gate, self.margin, self.read_share, self.brightness)


def _symmetric(cov: list[list[float]]) -> np.ndarray:
    m = np.array(cov, dtype=np.float64)
    return (m + m.T) / 2.0


# ----------------------------------------------------------------------- reading


def load_calibration(path: Path) -> CalibrationFile:
    """Read and validate a calibration file; errors name file:line:column."""
    file = str(path)
    try:
        text = read_text(path, MAX_CALIBRATION_BYTES, "calibration file")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"cannot read the calibration file ({exc})", where=file) from None
    data, positions = load_with_positions(text, file, max_bytes=MAX_CALIBRATION_BYTES)
    if not isinstance(data, dict):
        raise MissionError("expected a mapping of calibration fields at the top level", where=positions.where(()))
    check_calibration_counts(data, positions.where)
    try:
        cal = CalibrationFile.model_validate(data)
    except pydantic.ValidationError as exc:
        raise _error(exc, positions) from None
    _check(cal, positions)
    return cal


def _error(exc: pydantic.ValidationError, positions: PositionIndex) -> MissionError:
    order = {"extra_forbidden": 0, "missing": 1}
    e = sorted(exc.errors(include_url=False), key=lambda x: order.get(x["type"], 2))[0]
    loc = tuple(e["loc"])
    dotted = ".".join(str(p) for p in loc)
    if e["type"] == "extra_forbidden":
        allowed = ", ".join(CalibrationFile.model_fields) if len(loc) == 1 else "see missions/calibration_file.py"
        return MissionError(f"unknown field (expected one of: {allowed})", where=positions.where(loc, key=True),
                            field=dotted)
    if e["type"] == "missing":
        return MissionError("required field is missing; re-run `mission calibrate` to rewrite the file",
                            where=positions.where(loc[:-1]), field=dotted)
    return MissionError(f"{e['msg']} (got {e.get('input')!r})", where=positions.where(loc), field=dotted)


def _check(cal: CalibrationFile, positions: PositionIndex) -> None:
    for name, entry in cal.classes.items():
        where = positions.where(("classes", name, "cov"))
        cov = np.array(entry.cov, dtype=np.float64) if all(len(r) == 3 for r in entry.cov) else None
        tol = 1e-6 * max(1.0, float(np.trace(np.abs(cov)))) if cov is not None else 0.0
        if cov is None or not np.allclose(cov, cov.T, atol=tol) or np.linalg.eigvalsh((cov + cov.T) / 2).min() < -tol:
            raise MissionError("expected a symmetric positive semi-definite 3x3 matrix", where=where,
                               field=f"classes.{name}.cov")
    readings = [*cal.classes, NOTHING]
    for name in cal.classes:
        row = cal.measurement_model.get(name)
        where = positions.where(("measurement_model", name))
        if row is None or sorted(row) != sorted(readings):
            raise MissionError(f"expected p(z | {name}) for z in {', '.join(readings)}", where=where,
                               field=f"measurement_model.{name}")
        if min(row.values()) <= 0.0 or abs(math.fsum(row.values()) - 1.0) > 1e-6:
            raise MissionError("expected positive probabilities summing to 1", where=where,
                               field=f"measurement_model.{name}")


def attach_calibration(spec: Mission, positions: PositionIndex, mission_path: Path, *,
                       required: bool = True) -> tuple[Mission, ClassifierSpec]:
    """The mission (its measurement model taken from the calibration if it asks for it) and
    the colour classifier's settings: ``colours`` itself, or for ``calibrated`` the settings
    with the calibration file read (:class:`LoadedCalibration`).

    With ``required=False`` (only `mission calibrate`, which is about to write the file) a
    missing or unreadable file is allowed: the map's colours stand in for the classes.
    """
    colours = spec.colours
    wants_table = spec.localization.measurement_model == "calibration"
    odometry = spec.localization.odometry
    wants_spacing = odometry is not None and odometry.spacing_m == "calibration"
    spacing_field = ("localization", "odometry", "spacing_m")
    if not isinstance(colours, CalibratedColours):
        if wants_table:
            raise MissionError("'calibration' needs colours.method: calibrated (the table comes from its file)",
                               where=positions.where(("localization", "measurement_model")),
                               field="localization.measurement_model")
        if wants_spacing:
            raise MissionError("'calibration' needs colours.method: calibrated (the distances come from its file)",
                               where=positions.where(spacing_field), field="localization.odometry.spacing_m")
        return spec, colours
    path = mission_path.parent / colours.file
    where = positions.where(("colours", "file"))
    offices = [o if isinstance(o, str) else o.colour for o in spec.map.offices]
    cal = None
    if path.is_file():
        try:
            cal = load_calibration(path)
        except MissionError:
            if required:
                raise
            # `mission calibrate` is about to replace a broken or outdated file
    if cal is not None:
        missing = [c for c in dict.fromkeys(offices) if c not in cal.classes]
        if missing:
            raise MissionError(f"the calibration {path} has no model for {', '.join(missing)} (it has "
                               f"{', '.join(cal.classes)}); re-run `mission calibrate` for this map",
                               where=where, field="colours.file")
        loaded = LoadedCalibration(colours, cal.to_model(), str(path))
        table = cal.measurement_model
    elif required:
        raise MissionError(f"no calibration file {path}; make it with `mission calibrate {mission_path} --sim` "
                           "(or on the robot, without --sim)", where=where, field="colours.file")
    else:
        loaded = LoadedCalibration(colours, _pending(offices), str(path))
        names = list(dict.fromkeys(offices))
        table = {c: {z: 1.0 / (len(names) + 1) for z in [*names, NOTHING]} for c in names}
    if wants_table:
        spec = spec.model_copy(update={"localization": spec.localization.model_copy(update={"measurement_model": table})})
    if wants_spacing and cal is not None and (required or cal.spacing_m is not None):
        # (without `required`: `mission calibrate`, about to write the distances, reads an older file)
        spacing = _calibrated_spacing(cal, path, len(offices), positions.where(spacing_field))
        localization = spec.localization
        odometry = localization.odometry.model_copy(update={"spacing_m": spacing})  # type: ignore[union-attr]
        spec = spec.model_copy(update={"localization": localization.model_copy(update={"odometry": odometry})})
    elif wants_spacing and required:
        raise MissionError(f"no calibration file {path} to take the patch spacing from", where=where,
                           field="colours.file")
    return spec, loaded


def _calibrated_spacing(cal: CalibrationFile, path: Path, n_offices: int, where: str) -> list[float]:
    """``spacing_m: calibration``: the calibration lap's distances, one per office."""
    if cal.spacing_m is None:
        raise MissionError(f"the calibration {path} has no patch spacing (its lap had no odometry, as from a "
                           "recording, or it predates spacing): run `mission calibrate` with the robot (or --sim) "
                           "again, or give the measured distances", where=where,
                           field="localization.odometry.spacing_m")
    if len(cal.spacing_m) != n_offices:
        raise MissionError(f"the calibration {path} has {len(cal.spacing_m)} patch distances, the map {n_offices} "
                           "offices; re-run `mission calibrate` for this map", where=where,
                           field="localization.odometry.spacing_m")
    return list(cal.spacing_m)


def _pending(offices: list[str]) -> ColourModel:
    """Stand-in before the first calibration: the map's colour names, no usable models."""
    nan = np.full(3, np.nan)
    classes = {c: ClassModel(nan, np.zeros((3, 3)), 0, 0) for c in dict.fromkeys(offices)}
    return ColourModel(classes, nan, nan, 1.0, 0.0, 0.0, 0.0)


# ----------------------------------------------------------------------- writing


def calibration_data(cal: Calibration, *, created: str, source: dict[str, Any], offices: list[str],
                     spacing_m: list[float] | None = None) -> dict[str, Any]:
    """The file's contents as plain data (validated by :class:`CalibrationFile`)."""
    m = cal.model
    data = {
        "format": FORMAT,
        "created": created,
        "source": {k: v for k, v in source.items() if v is not None},
        "map": list(offices),
        "space": "floor_line",
        "floor": _round(m.floor_rgb, 2),
        "line": _round(m.line_rgb, 2),
        "spread": m.spread,
        "brightness": m.brightness,
        "gate": round(m.gate, 3),
        "margin": m.margin,
        "read_share": round(m.read_share, 4),
        "classes": {name: {"mean": _round(c.mean, 5), "cov": [_significant(r, 6) for r in c.cov],
                           "samples": c.samples, "patches": c.episodes} for name, c in m.classes.items()},
        "measurement_model": cal.measurement,
        "confusion_counts": cal.counts,
        "detection": cal.detection,
        "accuracy": cal.accuracy,
        "lap": {"first_office": cal.first_office,
                "patches": [{"office": e.office, "colour": e.label, "t_s": [round(e.t0, 2), round(e.t1, 2)],
                             **({"true_office": e.true_office} if e.true_office is not None else {})}
                            for e in cal.episodes]},
        "notes": list(cal.notes),
        **({"spacing_m": list(spacing_m)} if spacing_m is not None else {}),
    }
    CalibrationFile.model_validate(data)  # what we write, we can read
    return data


def write_calibration(path: Path, data: dict[str, Any], *, mission_file: str, reference: str) -> None:
    """Write the file with a header saying what it is, where it came from and how to use it."""
    src = data["source"]
    origin = {"sim": f"a simulated lap (seed {src.get('seed')}, light: {src.get('lighting')})",
              "robot": f"a lap on the robot ({src.get('backend')})",
              "recording": f"the recording {src.get('path')}"}[src["kind"]]
    acc = data["accuracy"]
    header = [
        f"# Colour calibration for {mission_file}, written by `mission calibrate` on {data['created']}",
        f"# from {origin}.",
        f"# Lap: {len(data['lap']['patches'])} patches matched to the map; patch-middle frames read right: "
        f"{_pct(acc['frames_right'])}, double-checks read right: {_pct(acc['double_checks_right'])}"
        + (f", labels agree with the simulator for {acc['labels_match_truth']} patches."
           if acc.get("labels_match_truth") else "."),
        "# Use it from the mission:",
        f"#   colours: {{method: calibrated, file: {reference}}}",
        "#   localization: {measurement_model: calibration, ...}",
        "",
    ]
    body = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(header) + body, encoding="utf-8")


def _round(v: Any, digits: int) -> list[float]:
    return [round(float(x), digits) for x in np.asarray(v).ravel()]


def _significant(v: Any, digits: int) -> list[float]:
    return [float(f"{float(x):.{digits}g}") for x in np.asarray(v).ravel()]


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"
