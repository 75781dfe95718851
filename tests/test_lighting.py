"""The simulator's light and camera: presets, changes during a run, glare, casts, vignetting, blur, flicker."""

from __future__ import annotations

import math
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml

from hal.sim.backend import FloorRenderer, Optics, SimBackend
from hal.sim.camera import PinholeCamera
from hal.sim.config import Lighting, LightingPreset, LightingStep, SimCamera, SimSpec
from hal.sim.lighting import (
    PRESETS,
    Light,
    LightingSchedule,
    apply_lighting,
    lit_colour,
)
from hal.sim.synthetic import SyntheticFloor
from hal.sim.world import World
from missions.errors import MissionError
from missions.loader import load_mission_text

FLOOR = (180, 172, 160)
TAPE = (70, 68, 66)
BLUE = (120, 138, 160)
CAMERA = SimCamera(width=160, height=120)  # small frames: these tests need no detail


def floor_world(mpp: float = 0.002, *, patch_from_x: float | None = None) -> World:
    """2 m x 1 m of floor, a tape along x at y = 0 and, optionally, blue floor from ``patch_from_x`` on."""
    floor = SyntheticFloor(2.0, 1.0, mpp=mpp, colour=FLOOR).tape_along_x(0.0, TAPE)
    if patch_from_x is not None:
        floor.patch(0, "blue", BLUE, x=(patch_from_x, np.inf), centre_s=0.0)
    return floor.world([[-0.9, 0.0], [0.9, 0.0]], (-0.5, 0.0, 0.0))


def renderer(world: World, *, vignetting: float = 0.0, motion: tuple[float, float] | None = None) -> FloorRenderer:
    optics = Optics(vignetting, 30.0, (lambda: motion) if motion is not None else None)
    return FloorRenderer(world, PinholeCamera.from_spec(CAMERA), FLOOR, optics)


# ------------------------------------------------------------------- presets


def test_every_preset_the_schema_accepts_exists_and_only_those() -> None:
    assert set(PRESETS) == set(typing.get_args(LightingPreset))


def test_presets_differ_the_way_the_rooms_do() -> None:
    night, sunny, fluorescent = PRESETS["night"], PRESETS["sunny"], PRESETS["fluorescent"]
    assert night.gain < PRESETS["cloudy"].gain < PRESETS["neutral"].gain < sunny.gain
    assert night.cast[0] > night.cast[2]  # warm lamps
    assert PRESETS["cloudy"].cast[2] > PRESETS["cloudy"].cast[0]  # bluish daylight
    assert sunny.flare > 0 and sunny.saturation < 1  # glare washes colours out
    assert night.exposure_s > sunny.exposure_s  # dim light, long exposure: motion blur
    assert fluorescent.flicker > 0 and fluorescent.cast[1] > 1  # greenish tubes that flicker


def test_a_preset_scaled_by_gain_and_cast() -> None:
    light = LightingSchedule(Lighting(preset="night", gain=0.5, cast=[1.0, 1.0, 2.0])).light(0.0)
    night = PRESETS["night"]
    assert light.gain == pytest.approx(night.gain * 0.5)
    assert light.cast == pytest.approx((night.cast[0], night.cast[1], 2 * night.cast[2]))
    assert light.exposure_s == night.exposure_s and light.flare == night.flare


def test_the_light_can_switch_preset_during_a_run_in_a_step_or_a_ramp() -> None:
    sched = LightingSchedule(Lighting(preset="sunny", changes=[
        LightingStep(at_s=10.0, preset="night", ramp_s=10.0),
        LightingStep(at_s=30.0, preset="fluorescent"),
        LightingStep(at_s=40.0, gain=0.5),  # no preset: keeps fluorescent, sets its gain
    ]))
    sunny, night, tubes = PRESETS["sunny"], PRESETS["night"], PRESETS["fluorescent"]
    assert sched.light(9.9) == sunny
    half = sched.light(15.0)
    assert half.gain == pytest.approx((sunny.gain + night.gain) / 2)
    assert half.flare == pytest.approx(sunny.flare / 2)
    assert half.exposure_s == pytest.approx((sunny.exposure_s + night.exposure_s) / 2)
    assert sched.light(25.0) == night
    assert sched.light(30.0) == tubes  # a step
    assert sched.light(45.0).gain == pytest.approx(tubes.gain * 0.5)
    assert sched.light(45.0).flicker == tubes.flicker


def test_a_mission_naming_an_unknown_preset_is_an_error_with_its_position() -> None:
    data = yaml.safe_load(Path("missions/lab.yaml").read_text())
    data["sim"]["lighting"] = {"preset": "sunny", "changes": [{"at_s": 5, "preset": "sunnny"}]}
    text = yaml.safe_dump(data, sort_keys=False)
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "lab.yaml", base_path=Path("missions/lab.yaml"))
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "sunnny" in t)
    message = str(info.value)
    assert message.startswith(f"lab.yaml:{line}:") and "sim.lighting.changes.0.preset" in message
    assert "'sunny'" in message and "'night'" in message  # what would have been accepted


# ------------------------------------------------------------------ the camera


def test_glare_lifts_the_dark_tape_and_desaturation_washes_colours_out() -> None:
    sunny = Light(gain=1.0, flare=20.0, saturation=0.5)
    tape = lit_colour(TAPE, sunny)
    assert min(tape) >= TAPE[0] // 2 + 20  # the tape is no longer near black
    blue = lit_colour(BLUE, sunny)
    assert max(blue) - min(blue) == pytest.approx((max(BLUE) - min(BLUE)) / 2, abs=1.5)  # half the chroma


def test_a_light_is_one_colour_matrix_on_every_pixel() -> None:
    light = Light(gain=0.8, cast=(1.1, 1.0, 0.9), flare=10.0, saturation=0.9)
    image = np.array([[FLOOR, TAPE, BLUE]], dtype=np.uint8)
    out = apply_lighting(image, light)
    expected = np.array([lit_colour(c, light) for c in (FLOOR, TAPE, BLUE)])
    assert np.abs(out[0].astype(int) - expected).max() <= 1  # cv2 rounds in float32


def test_vignetting_darkens_the_corners_by_the_configured_share() -> None:
    world = floor_world()
    plain = np.asarray(renderer(world).render((0.3, 0.3, 0.0), Light(), None, 0), dtype=float)  # bare floor
    dark = np.asarray(renderer(world, vignetting=0.3).render((0.3, 0.3, 0.0), Light(), None, 0), dtype=float)
    h, w = dark.shape[:2]
    assert dark[h // 2 - 2 : h // 2 + 2, w // 2 - 2 : w // 2 + 2].mean() == pytest.approx(plain.mean(), abs=1.0)
    corner = dark[:3, :3].mean() / plain[:3, :3].mean()
    assert corner == pytest.approx(0.7, abs=0.03)


def edge_width(image: np.ndarray) -> int:
    """Rows over which the centre column goes from floor to blue (10% to 90% of the step in red)."""
    red = np.asarray(image, dtype=float)[:, image.shape[1] // 2, 0]
    lo, hi = BLUE[0], FLOOR[0]
    mixed = (red < hi - 0.1 * (hi - lo)) & (red > lo + 0.1 * (hi - lo))
    return int(np.count_nonzero(mixed))


def test_motion_blur_grows_with_speed_and_with_the_exposure() -> None:
    world = floor_world(0.0005, patch_from_x=0.0)  # a sharp floor-to-blue edge across the view
    pose = (-0.13, 0.3, 0.0)  # the camera centre right on the edge
    long_exposure = Light(exposure_s=0.033)
    still = edge_width(renderer(world, motion=(0.0, 0.0)).render(pose, long_exposure, None, 0))
    slow = edge_width(renderer(world, motion=(0.1, 0.0)).render(pose, long_exposure, None, 0))
    fast = edge_width(renderer(world, motion=(0.2, 0.0)).render(pose, long_exposure, None, 0))
    short = edge_width(renderer(world, motion=(0.2, 0.0)).render(pose, Light(exposure_s=0.004), None, 0))
    assert still == 0 and short <= 2 and 2 <= slow < fast
    # 0.2 m/s for 33 ms is 6.6 mm of floor, 6.3 rows (0.126 m over 120 rows); 80% of it is 10-90%
    assert fast == pytest.approx(0.8 * 0.0066 / (0.126 / 120), abs=1.5)


def test_mains_flicker_shows_with_a_short_exposure_and_averages_out_over_one_period() -> None:
    short = Light(flicker=0.1, exposure_s=0.002)
    factors = [short.flicker_factor(k / 30.0) for k in range(30)]
    # 100 Hz against 30 fps: three phases, 1 and twice -1/2 of a 9% swing (sinc of 0.2 periods)
    assert max(factors) - min(factors) == pytest.approx(1.5 * 0.1 * math.sin(0.2 * math.pi) / (0.2 * math.pi))
    one_period = Light(flicker=0.1, exposure_s=0.010)
    assert all(one_period.flicker_factor(k / 30.0) == pytest.approx(1.0, abs=1e-9) for k in range(30))


def test_the_simulator_changes_the_light_during_a_run() -> None:
    spec = SimSpec(palette={"floor": list(FLOOR), "line": list(TAPE), "blue": list(BLUE)}, noise_sigma=0.0,
                   camera=CAMERA, lighting=Lighting(preset="neutral", changes=[LightingStep(at_s=1.0, preset="night")]))
    sim = SimBackend(floor_world(), spec)
    sim.start()
    before = np.asarray(sim.latest_frame().image, dtype=float).mean(axis=(0, 1))  # type: ignore[union-attr]
    for _ in range(30):
        sim.advance(0.05)
    after = np.asarray(sim.latest_frame().image, dtype=float).mean(axis=(0, 1))  # type: ignore[union-attr]
    night = PRESETS["night"]
    ratio = after / before
    assert ratio[1] == pytest.approx(night.gain * night.cast[1], abs=0.05)
    assert ratio[0] > ratio[2]  # warmer
    assert math.isclose(sim.lighting.light(1.5).exposure_s, night.exposure_s)
