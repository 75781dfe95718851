"""The simulated world's spacing map: along-loop distance from each office's patch to the next.

For ``localization.odometry.spacing_m: world``. A generated world places its patches from its
spec alone (:func:`hal.sim.world_generated.place_on_straights`), so the spacing is computed
without painting the floor.
"""

from __future__ import annotations

import functools

import numpy as np

from hal.errors import ConfigError
from hal.sim.config import GeneratedWorld, SimSpec
from hal.sim.randomize import randomized_spec
from hal.sim.world_generated import RoundedLoop, fitting_patch_length, place_on_straights

FIELD = "localization.odometry.spacing_m"


def world_spacing(n_offices: int, sim: SimSpec) -> tuple[float, ...]:
    """Patch-centre to next patch-centre arc length (metres) for each of the ``n_offices`` offices."""
    return _spacing(n_offices, sim.model_dump_json())


@functools.lru_cache(maxsize=32)
def _spacing(n_offices: int, sim_json: str) -> tuple[float, ...]:
    sim = SimSpec.model_validate_json(sim_json)
    if sim.randomize is not None:
        sim = randomized_spec(sim)
    g = sim.world
    if not isinstance(g, GeneratedWorld):
        raise ConfigError(f"'world' takes the spacing from a generated world (sim.world kind generated), this "
                          f"mission's is {g.kind!r}: give the measured distances between patches, one per office",
                          field=FIELD)
    loop = RoundedLoop(g.width_m, g.height_m, g.corner_radius_m)
    length = fitting_patch_length(loop, n_offices, g.patch_length_m) if sim.randomize is not None else g.patch_length_m
    centres = place_on_straights(loop, n_offices, length)
    if len(centres) != n_offices:
        raise ConfigError(f"the patches of {n_offices} offices do not fit this world, so it has no spacing map",
                          field=FIELD)
    ahead = np.mod(np.roll(centres, -1) - centres, loop.total)
    return tuple(float(v) if v > 0 else loop.total for v in ahead)
