"""A mission as the loader hands it on: validated, its map resolved to indices, its files read."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from missions.schema import Mission
from missions.yaml_positions import PositionIndex
from perception.classifiers import ClassifierSpec


@dataclass(frozen=True)
class LoadedMission:
    """A mission with its map resolved to indices, plus where it came from."""

    spec: Mission
    path: Path
    positions: PositionIndex
    colours: tuple[str, ...]  # colour of each office, in driving order
    labels: tuple[str, ...]  # label of each office (its index when unlabelled)
    targets: tuple[int, ...]  # office indices to deliver to
    start_before: int
    colour_spec: ClassifierSpec  # what the colour classifier is built from (a calibration read)

    @property
    def n_offices(self) -> int:
        return len(self.colours)

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def where(self, *field: Any) -> str:
        return self.positions.where(tuple(field))
