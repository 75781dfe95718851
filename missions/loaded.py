"""A mission as the loader hands it on: validated, its map resolved to indices, its files read."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from missions.schema import Mission
from missions.yaml_positions import PositionIndex
from perception.classifiers import ClassifierSpec


@dataclass(frozen=True)
class PlannedTask:
    """One task with its office resolved: what to do (``kind``) and how (``steps``)."""

    office: int
    kind: str  # deliver | pickup | signal | wait | actions | return
    text: str  # the task as written ("deliver", "wait 2 s", "turn 180, pause 1, turn -180")
    side: str = "left"
    steps: tuple[tuple[str, float], ...] = ()  # (turn|drive|pause|wait, value)
    optional: bool = False
    retries: int = 0
    timeout_s: float | None = None
    on_failure_office: int | None = None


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
    tasks: tuple[PlannedTask, ...] = ()  # what to do where (``targets`` become deliver tasks)
    tasks_ordered: bool = False  # ``tasks:`` are done in order; ``targets:`` in whatever order they come
    finish_office: int | None = None  # finish: {return_to: OFFICE}

    @property
    def n_offices(self) -> int:
        return len(self.colours)

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def where(self, *field: Any) -> str:
        return self.positions.where(tuple(field))
