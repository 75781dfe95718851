"""Random labs (issue 11, item 6): sim.randomize draws a lab from a documented envelope."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hal.config import CameraDevice
from hal.sim.config import Randomize, SimSpec
from hal.sim.randomize import (
    declared_camera,
    exposure_gain,
    paint_texture,
    randomized_spec,
)

ROOT = Path(__file__).resolve().parents[1]
PALETTE = {"floor": [178, 172, 160], "line": [70, 68, 66], "blue": [120, 138, 160], "green": [130, 160, 125],
           "yellow": [185, 178, 120], "orange": [200, 130, 95]}


def spec(seed: int, **envelope) -> SimSpec:
    return randomized_spec(SimSpec.model_validate({"palette": PALETTE, "randomize": {"seed": seed, **envelope}}))


def test_the_same_seed_draws_the_same_lab_and_another_seed_another() -> None:
    assert spec(7) == spec(7)
    assert spec(7).palette != spec(8).palette
    # validating the drawn spec again draws nothing new (the draw depends on the seed, not on the palette)
    assert randomized_spec(SimSpec.model_validate(spec(7).model_dump())) == spec(7)


@pytest.mark.parametrize("seed", range(40))
def test_every_draw_is_inside_the_envelope(seed: int) -> None:
    s = spec(seed)
    floor = np.array(s.palette["floor"])
    grey = floor.mean()
    assert 140 <= grey <= 200 and np.ptp(floor) <= 2 * 14
    assert grey - np.mean(s.palette["line"]) >= 30 - 6
    patches = {k: np.array(v) for k, v in s.palette.items() if k not in ("floor", "line")}
    for rgb in patches.values():
        assert 10 - 0.2 <= np.linalg.norm(rgb - floor) <= 60 + 0.2
    values = list(patches.values())
    assert min(np.linalg.norm(a - b) for i, a in enumerate(values) for b in values[i + 1:]) >= 18 - 0.3
    assert 0.015 <= s.world.line_width_m <= 0.05
    assert 0.3 <= s.world.patch_length_m <= 0.5 and 0.4 <= s.world.patch_width_m <= 0.6
    assert 0 <= s.camera.vignetting <= 0.3 and 2 <= s.noise_sigma <= 4
    declared = declared_camera(s.randomize, CameraDevice())
    assert declared.preset in ("picam-v2", "course-sim") and 60 <= declared.mount.pitch_deg <= 90
    assert abs(s.camera.pitch_deg - declared.mount.pitch_deg) <= 2 and s.camera.pitch_deg <= 90
    assert abs(s.camera.hfov_deg - declared.hfov_deg) <= 1


def test_over_many_labs_patches_are_brighter_and_darker_and_both_lenses_are_drawn() -> None:
    brighter = darker = 0
    presets = set()
    for seed in range(60):
        s = spec(seed)
        floor = np.mean(s.palette["floor"])
        for k, v in s.palette.items():
            if k not in ("floor", "line"):
                brighter += np.mean(v) > floor + 5
                darker += np.mean(v) < floor - 5
        presets.add(declared_camera(s.randomize, CameraDevice()).preset)
    assert brighter > 20 and darker > 20 and presets == {"picam-v2", "course-sim"}


def test_an_envelope_override_narrows_the_draw() -> None:
    s = spec(3, tape_width_m=[0.03, 0.03], lens_presets=["picam-v2"], patch_distance=[10, 20])
    assert s.world.line_width_m == pytest.approx(0.03)
    assert declared_camera(s.randomize, CameraDevice()).hfov_deg == pytest.approx(62.2)
    floor = np.array(s.palette["floor"])
    assert all(np.linalg.norm(np.array(v) - floor) <= 20.2 for k, v in s.palette.items() if k not in ("floor", "line"))
    with pytest.raises(ValueError):
        SimSpec.model_validate({"palette": PALETTE, "randomize": {"seed": 1, "unknown": 2}})
    with pytest.raises(ValueError, match="no palette"):  # an envelope nothing fits is refused, saying so
        spec(1, patch_distance=[10, 20], min_patch_separation=39)
    # colours at most 11 from the floor cannot be 30 apart: refused at once, naming both fields
    # (it took 1000 x 1000 draws, ~25 s, before)
    with pytest.raises(ValueError, match="at most 22 apart, expected min_patch_separation <= 22, found 30"):
        spec(1, patch_distance=[10, 11], min_patch_separation=30)


def test_floor_texture_and_exposure_drift() -> None:
    r = Randomize(seed=5, texture={"speckle": [3, 3], "seam_darkness": [15, 15], "glare_spots": [3, 3], "scuffs": [5, 5]})
    floor = np.full((400, 400, 3), 170, np.uint8)
    textured = paint_texture(floor, 0.004, r)
    assert textured.shape == floor.shape and textured.dtype == np.uint8
    assert 2.0 < float(np.std(textured.astype(float))) < 15.0
    assert textured.min() < 170 - 10 and textured.max() > 170 + 8  # seams and scuffs darker, glare brighter
    assert np.array_equal(textured, paint_texture(floor, 0.004, r))
    gain = exposure_gain(Randomize(seed=5, exposure_drift=0.1))
    values = [gain(t) for t in np.arange(0.0, 300.0, 0.5)]
    assert 0.9 - 1e-9 <= min(values) < 0.99 and 1.01 < max(values) <= 1.1 + 1e-9


def test_a_mission_with_sim_randomize_declares_the_lens_and_renders_the_true_camera(tmp_path: Path) -> None:
    from hal.sim.worlds import build_world
    from missions.loader import load_mission

    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    data["sim"]["randomize"] = {"seed": 11}
    path = tmp_path / "random.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    mission = load_mission(path)
    r = mission.spec.sim.randomize
    declared = declared_camera(r, CameraDevice())
    assert mission.spec.robot.camera.preset == declared.preset
    assert mission.spec.robot.camera.mount.pitch_deg == pytest.approx(declared.mount.pitch_deg)
    assert mission.spec.sim.camera.pitch_deg != mission.spec.robot.camera.mount.pitch_deg  # within tolerance
    assert mission.spec.sim.camera.width == mission.spec.robot.camera.width
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    flat = {"speckle": [0, 0], "seam_darkness": [0, 0], "scuffs": [0, 0], "glare_spots": [0, 0]}
    untextured = r.model_copy(update={"texture": r.texture.model_copy(update=flat)})
    plain = build_world(list(mission.colours), mission.start_before,
                        mission.spec.sim.model_copy(update={"randomize": untextured}), mission.base_dir)
    assert not np.array_equal(world.floor, plain.floor)  # the texture is painted where the world is built
