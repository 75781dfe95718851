"""Build the simulated :class:`~hal.sim.world.World` a mission asks for.

One entry point so the CLI and the sim backend need not know which kind of world the
mission file describes; palette checks live here because both kinds paint with it.
"""

from __future__ import annotations

import math
import pathlib

from hal.errors import ConfigError
from hal.sim.config import GazeboWorld, GeneratedWorld, SimSpec
from hal.sim.gazebo_model import gazebo_world
from hal.sim.randomize import paint_texture, randomized_spec
from hal.sim.world import World
from hal.sim.world_generated import generated_world
from hal.sim.world_image import image_world


def check_palette(offices: list[str], palette: dict[str, list[float]], where: str = "") -> None:
    """Every colour we paint needs an RGB, else the floor image cannot be drawn."""
    needed = ["floor", "line", *dict.fromkeys(offices)]
    missing = [name for name in needed if name not in palette]
    if missing:
        raise ConfigError(
            f"expected an RGB for {', '.join(repr(m) for m in missing)}; the palette has "
            f"{', '.join(sorted(palette)) or 'nothing'} (it needs floor, line and every map colour)",
            where=where,
            field="sim.palette",
        )


def build_world(
    offices: list[str], start_before: int, sim: SimSpec, base_dir: pathlib.Path, mission_file: str = ""
) -> World:
    """The world for `offices` (colour names in driving order), starting before office `start_before`."""
    if not offices:
        raise ConfigError("expected at least one office, found none", where=mission_file, field="map.offices")
    if not 0 <= start_before < len(offices):
        raise ConfigError(
            f"expected an office index 0..{len(offices) - 1}, found {start_before}",
            where=mission_file,
            field="map.start_before",
        )
    if sim.randomize is not None:  # a random lab (the same spec again if already drawn)
        sim = randomized_spec(sim)
    check_palette(offices, sim.palette, mission_file)
    if isinstance(sim.world, GeneratedWorld):
        world = generated_world(offices, start_before, sim, where=mission_file)
    elif isinstance(sim.world, GazeboWorld):
        world = gazebo_world(offices, start_before, sim, pathlib.Path(base_dir), where=mission_file)
    else:
        world = image_world(offices, start_before, sim, pathlib.Path(base_dir), where=mission_file)
    if sim.randomize is not None:  # a random lab's floor texture: speckle, seams, scuffs, glare spots
        world.floor = paint_texture(world.floor, world.metres_per_px, sim.randomize)
    if sim.start_facing == "against" and not isinstance(sim.world, GeneratedWorld):  # turned round on the spot
        x, y, heading = world.start_pose  # (a generated world mirrors the start: hal/sim/world_generated.py)
        world.start_pose = (x, y, math.remainder(heading + math.pi, 2.0 * math.pi))
    return world
