"""The simulated world's spacing map: along-loop distance from each office's patch to the next.

For ``localization.odometry.spacing_m: world``. A generated world places its patches from its
spec alone (:func:`hal.sim.world_generated.place_on_straights`), so the spacing is computed
without painting the floor; an image or Gazebo world is built to find its patches.
"""

from __future__ import annotations

import functools
import pathlib
from collections.abc import Sequence

import numpy as np

from hal.errors import ConfigError
from hal.sim.config import GeneratedWorld, SimSpec
from hal.sim.randomize import randomized_spec
from hal.sim.world_generated import RoundedLoop, fitting_patch_length, place_on_straights

FIELD = "localization.odometry.spacing_m"


def world_spacing(offices: Sequence[str], start_before: int, sim: SimSpec,
                  base_dir: str | pathlib.Path = ".") -> tuple[float, ...]:
    """Patch-centre to next patch-centre arc length (metres) for each office of ``offices`` (colour
    names in map order). A generated world's comes from its spec; an image or Gazebo world's from
    the patches found on its drawing (the world is built once per process for this)."""
    return _spacing(tuple(offices), start_before, sim.model_dump_json(), str(base_dir))


@functools.lru_cache(maxsize=32)
def _spacing(offices: tuple[str, ...], start_before: int, sim_json: str, base_dir: str) -> tuple[float, ...]:
    sim = SimSpec.model_validate_json(sim_json)
    if sim.randomize is not None:
        sim = randomized_spec(sim)
    n_offices = len(offices)
    g = sim.world
    if not isinstance(g, GeneratedWorld):
        from hal.sim.worlds import build_world  # an image or Gazebo world: where its drawing has the patches

        world = build_world(list(offices), start_before, sim, pathlib.Path(base_dir))
        return _ahead(np.array([patch.centre_s for patch in world.patches], dtype=float), world.loop_length_m)
    loop = RoundedLoop(g.width_m, g.height_m, g.corner_radius_m)
    length = fitting_patch_length(loop, n_offices, g.patch_length_m) if sim.randomize is not None else g.patch_length_m
    centres = place_on_straights(loop, n_offices, length)
    if len(centres) != n_offices:
        raise ConfigError(f"the patches of {n_offices} offices do not fit this world, so it has no spacing map",
                          field=FIELD)
    return _ahead(np.asarray(centres, dtype=float), loop.total)


def _ahead(centres: np.ndarray, total: float) -> tuple[float, ...]:
    """From each patch centre (arc length, map order) to the next, round a loop of ``total`` metres
    (a single office: the whole loop)."""
    ahead = np.mod(np.roll(centres, -1) - centres, total)
    return tuple(float(v) if v > 0 else total for v in ahead)
