"""Pick the colour classifier a mission's ``colours.method`` asks for.

A calibrated method needs its calibration file loaded first; the mission layer reads it and
hands over a :class:`LoadedCalibration` (the settings plus the learned models), so these
settings stay plain data and perception never reads files.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from perception.calibrated import CalibratedClassifier, ColourModel
from perception.colour import NearestClassifier, ThresholdClassifier
from perception.config import CalibratedColours, NearestColours, ThresholdColours


@dataclass(frozen=True)
class LoadedCalibration:
    """``colours.method: calibrated`` with its calibration file read: what the classifier needs."""

    spec: CalibratedColours
    model: ColourModel
    path: str  # the file it was read from (named in the classifier's fit messages)

    @property
    def classes(self) -> dict[str, Any]:
        return dict(self.model.classes)

    @property
    def usable(self) -> bool:
        """False for the stand-in before the first calibration (names only, no models)."""
        return all(np.all(np.isfinite(c.mean)) for c in self.model.classes.values())


ClassifierSpec = Union[ThresholdColours, NearestColours, LoadedCalibration]


def make_classifier(spec: ClassifierSpec | CalibratedColours) -> Any:
    """A fresh classifier (its floor tracker starts again) for ``spec``."""
    if isinstance(spec, ThresholdColours):
        return ThresholdClassifier(spec)
    if isinstance(spec, NearestColours):
        return NearestClassifier(spec)
    if isinstance(spec, LoadedCalibration) and spec.usable:
        s = spec.spec
        return CalibratedClassifier(spec.model, rate=s.floor_tracking_rate, track=s.track_floor,
                                    gate=s.reject_distance, margin=s.margin, source=spec.path)
    if isinstance(spec, (CalibratedColours, LoadedCalibration)):
        raise ValueError("colours.method 'calibrated': the calibration was not loaded (load the mission with "
                         "missions.loader.load_mission, and use its colour_spec)")
    raise TypeError(f"expected ThresholdColours, NearestColours or LoadedCalibration, got {type(spec).__name__}")
