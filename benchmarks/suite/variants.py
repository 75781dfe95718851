"""The missions the benchmark compares, on both worlds, from any start office.

A variant is a shipped mission file on a world: the report's method (missions/seed.yaml)
and ours (missions/lab.yaml) on the generated lab loop, and the same two on the floor-image
world of missions/lab_floor.yaml (seed.yaml keeps its own saturated palette there). A start
office is ``map.start_before``; on the image world the start pose must also move, so it is
put on the traced tape 0.3 m before that office's patch, as the drawn start is for office 0.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hal.sim.faults import centre_s, point_at
from hal.sim.world import World
from missions.backends import sim_world
from missions.loader import LoadedMission, load_mission_text
from missions.testing import deep_merge

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
START_BEFORE_M = 0.3  # as missions/worlds/make_lab_floor.py puts the start before office 0


@dataclass(frozen=True)
class Variant:
    name: str  # "<method>/<world>"
    mission: str  # file under missions/
    image_world: bool

    @property
    def method(self) -> str:
        return self.name.split("/")[0]

    @property
    def world(self) -> str:
        return self.name.split("/")[1]


VARIANTS = {v.name: v for v in (
    Variant("seed/generated", "seed.yaml", False),
    Variant("lab/generated", "lab.yaml", False),
    Variant("seed/image", "seed.yaml", True),
    Variant("lab/image", "lab_floor.yaml", True),
)}


@functools.lru_cache(maxsize=None)
def _text(name: str) -> str:
    return (MISSIONS / name).read_text()


def mission_data(variant: Variant, start: int = 0, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The variant's mission as YAML data, starting before office ``start``."""
    data = yaml.safe_load(_text(variant.mission))
    if variant.image_world:
        data["sim"]["world"] = copy.deepcopy(yaml.safe_load(_text("lab_floor.yaml"))["sim"]["world"])
        data["sim"]["world"]["start"] = image_start(start)
    data["map"]["start_before"] = start
    return deep_merge(data, overrides) if overrides else data


def load(variant: Variant, start: int = 0, overrides: dict[str, Any] | None = None) -> LoadedMission:
    path = MISSIONS / variant.mission
    text = yaml.safe_dump(mission_data(variant, start, overrides), sort_keys=False)
    return load_mission_text(text, f"{path} ({variant.name}, start {start})", base_path=path)


def world_for(mission: LoadedMission) -> World:
    return sim_world(mission)


@functools.lru_cache(maxsize=None)
def image_start(office: int) -> dict[str, float]:
    """A start pose on the image world's tape, START_BEFORE_M before ``office``'s patch."""
    world = _reference_image_world()
    x, y, heading = point_at(world, patch_entry_s(world, office) - START_BEFORE_M)
    return {"x_m": round(x, 4), "y_m": round(y, 4), "heading_deg": round(math.degrees(heading), 2)}


@functools.lru_cache(maxsize=1)
def _reference_image_world() -> World:
    """missions/lab_floor.yaml's world as drawn (start before office 0): the tape and patch geometry."""
    path = MISSIONS / "lab_floor.yaml"
    return world_for(load_mission_text(_text("lab_floor.yaml"), str(path), base_path=path))


def patch_entry_s(world: World, office: int) -> float:
    """Arc length where the tape centreline enters ``office``'s patch."""
    c = centre_s(world, office)
    for s in np.arange(c - 1.0, c, 0.005):
        x, y, _ = point_at(world, float(s))
        if world.office_at(x, y) == office:
            return float(s)
    return c
