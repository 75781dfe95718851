"""A bright, warm light step: the grey floor itself then reads as "saturated" (soak lighting_steps seed 38).

Under a 1.235x gain with a warm cast the lab floor (147, 142, 133) becomes (240, 211, 183), 57 RGB
units from grey: above the floor reading's saturation limit, so the floor was never read again, the
classifier's floor never followed the light, office 4's blue patch read as nothing on every pass and
the run timed out after 600 s. The floor reading now looks again with the band balanced on its
brighter half where the tape shows (every strip of the view then is floor and tape).
"""

from __future__ import annotations

import numpy as np
from test_faults import assert_recovered, run_lab

from perception.colour import read_floor
from perception.config import Band, ColourReading

READING = ColourReading(band=Band(rows=[0.35, 0.65]))


def band_image(floor: tuple[int, int, int], tape: tuple[int, int, int]) -> np.ndarray:
    """A 480x640 frame of floor with a 60 px tape down the middle and a little sensor noise."""
    rng = np.random.default_rng(0)
    image = np.empty((480, 640, 3), np.float64)
    image[:] = floor
    image[:, 290:350] = tape
    return np.clip(np.rint(image + rng.normal(0.0, 3.0, image.shape)), 0, 255).astype(np.uint8)


def test_a_warm_bright_floor_beside_the_tape_is_read_when_balanced() -> None:
    image = band_image((240, 211, 183), (105, 92, 80))
    assert read_floor(image, READING) is None  # 57 from grey: "saturated" to the plain reading
    floor = read_floor(image, READING, balance=True)
    assert floor is not None and np.abs(floor - (240, 211, 183)).max() < 2.0  # raw RGB, not the balanced band
    plain = band_image((147, 142, 133), (40, 40, 40))  # no cast: the balanced look changes nothing
    np.testing.assert_array_equal(read_floor(plain, READING, balance=True), read_floor(plain, READING))


def test_a_bright_warm_light_step_before_a_target_no_longer_keeps_it_waiting() -> None:
    result, hal = run_lab({"lighting_steps": [{"at_s": 19.06, "gain": 1.235, "cast": [1.091, 0.99, 0.924]}]},
                          seed=38, overrides={"stop_when": {"time_s": 150}})
    assert_recovered(result, hal)
    assert result.summary()["sim_time_s"] < 150.0
