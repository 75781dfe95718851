"""World builders: generated loop and the shipped lab floor image, plus user mistakes."""

from __future__ import annotations

import math
import pathlib

import cv2
import numpy as np
import pytest

from hal.errors import ConfigError
from hal.sim.config import SimSpec
from hal.sim.world import World
from hal.sim.worlds import build_world

MISSIONS = pathlib.Path(__file__).resolve().parents[1] / "missions"
OFFICES = [
    "green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"
]
PALETTE = {
    "floor": [200, 200, 200],
    "line": [25, 25, 25],
    "blue": [25, 105, 215],
    "orange": [240, 90, 0],
    "yellow": [225, 205, 0],
    "green": [60, 195, 0],
}
LAB_START = {"x_m": 1.895, "y_m": 0.270, "heading_deg": 104.1}


def lab_sim(**world: object) -> SimSpec:
    spec = {"kind": "image", "image": "worlds/lab_floor.png", "size_m": [5.0, 5.0], "start": LAB_START}
    return SimSpec.model_validate({"palette": PALETTE, "world": {**spec, **world}})


def point_at(world: World, s: float) -> np.ndarray:
    """The path point at arc length s from the start."""
    s = s % world.loop_length_m
    closed = np.vstack([world.path, world.path[:1]])
    return np.array([np.interp(s, world.path_s, closed[:, i]) for i in range(2)])


def pixel(world: World, xy: np.ndarray) -> np.ndarray:
    u, v = np.rint(world.to_px(np.asarray(xy))).astype(int)
    return world.floor[v, u].astype(int)


def covered_length(world: World, office: int) -> float:
    """Arc length of the path over which office_at() reports `office`."""
    s = np.arange(0.0, world.loop_length_m, 0.005)
    hits = [world.office_at(*point_at(world, x)) == office for x in s]
    return 0.005 * sum(hits)


@pytest.fixture(scope="module")
def generated() -> World:
    return build_world(OFFICES, 0, SimSpec(palette=PALETTE), MISSIONS)


@pytest.fixture(scope="module")
def lab() -> World:
    return build_world(OFFICES, 0, lab_sim(), MISSIONS, "lab.yaml")


def test_default_loop_length_and_patch_size(generated: World) -> None:
    assert 12.0 <= generated.loop_length_m <= 20.0
    for p in generated.patches:
        assert 0.3 <= covered_length(generated, p.office) <= 0.5


def test_patches_in_map_order_with_palette_colours(generated: World) -> None:
    assert [p.office for p in generated.patches] == list(range(12))
    assert [p.colour for p in generated.patches] == OFFICES
    s = [p.centre_s for p in generated.patches]
    assert s == sorted(s)
    for p in generated.patches:
        assert np.abs(pixel(generated, p.centre_xy) - PALETTE[p.colour]).max() <= 2


def test_office_at_patch_centres_and_bare_floor(generated: World) -> None:
    for p in generated.patches:
        assert generated.office_at(*p.centre_xy) == p.office
    assert generated.office_at(0.0, 0.0) is None
    assert generated.office_at(100.0, 100.0) is None


@pytest.mark.parametrize("start_before", [0, 5])
def test_start_pose_before_leading_edge(start_before: int) -> None:
    sim = SimSpec(palette=PALETTE, start_offset_m=0.3)
    world = build_world(OFFICES, start_before, sim, MISSIONS)
    x, y, heading = world.start_pose
    assert np.allclose(world.path[0], [x, y], atol=1e-6)
    step = world.path[1] - world.path[0]
    assert abs(math.remainder(heading - math.atan2(step[1], step[0]), math.tau)) < 0.05
    patch = world.patches[start_before]
    assert patch.centre_s - 0.4 / 2 == pytest.approx(0.3, abs=0.01)
    assert world.office_at(*point_at(world, 0.28)) is None
    assert world.office_at(*point_at(world, 0.32)) == start_before
    # the first patch the robot reaches is start_before
    assert min(world.patches, key=lambda p: p.centre_s).office == start_before


def test_tape_is_line_colour_away_from_patches(generated: World) -> None:
    centres = np.array([p.centre_s for p in generated.patches])
    checked = 0
    for s in np.arange(0.0, generated.loop_length_m, 0.1):
        if np.min(np.abs((s - centres + 7.5) % generated.loop_length_m - 7.5)) < 0.4:
            continue
        assert np.abs(pixel(generated, point_at(generated, s)) - PALETTE["line"]).max() <= 3
        checked += 1
    assert checked > 50
    assert np.abs(pixel(generated, np.array([0.0, 0.0])) - PALETTE["floor"]).max() == 0


def test_map_too_long_for_loop() -> None:
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES * 2, 0, SimSpec(palette=PALETTE), MISSIONS, "m.yaml")
    assert err.value.field == "sim.world"
    assert "sim.world" in str(err.value) and "do not fit" in str(err.value)


def test_missing_palette_colour() -> None:
    palette = {k: v for k, v in PALETTE.items() if k != "blue"}
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, SimSpec(palette=palette), MISSIONS)
    assert err.value.field == "sim.palette" and "'blue'" in str(err.value)


def test_lab_floor_builds(lab: World) -> None:
    assert 12.0 <= lab.loop_length_m <= 16.0
    assert [p.office for p in lab.patches] == list(range(12))
    assert [p.colour for p in lab.patches] == OFFICES
    x, y, _ = lab.start_pose
    assert lab.distance_to_line(x, y) < 0.01
    assert np.abs(pixel(lab, np.array([x, y])) - PALETTE["line"]).max() <= 3
    assert lab.patches[0].centre_s - 0.2 == pytest.approx(0.3, abs=0.03)
    for p in lab.patches:  # repainted in the mission's palette, not the image's colours
        assert lab.office_at(*p.centre_xy) == p.office
        assert np.abs(pixel(lab, p.centre_xy) - PALETTE[p.colour]).max() <= 2
        assert 0.3 <= covered_length(lab, p.office) <= 0.5
    assert lab.office_at(0.0, 0.0) is None


def test_lab_floor_start_before_shifts_numbering() -> None:
    rotated = OFFICES[-3:] + OFFICES[:-3]  # office 3 is now the first patch after the start
    world = build_world(rotated, 3, lab_sim(), MISSIONS)
    assert min(world.patches, key=lambda p: p.centre_s).office == 3
    assert [p.colour for p in world.patches] == rotated


def test_missing_image() -> None:
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, lab_sim(image="worlds/nope.png"), MISSIONS, "lab.yaml")
    assert err.value.field == "sim.world.image" and err.value.where == "lab.yaml"
    assert str((MISSIONS / "worlds/nope.png").resolve()) in str(err.value)


def test_unreadable_image(tmp_path: pathlib.Path) -> None:
    (tmp_path / "floor.png").write_text("not a png")
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, lab_sim(image="floor.png"), tmp_path)
    assert "sim.world.image" in str(err.value)


def test_map_with_fewer_offices_than_patches() -> None:
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES[:11], 0, lab_sim(), MISSIONS)
    assert err.value.field == "sim.world.image"
    assert "found 12 patches along the line, the map has 11 offices" in str(err.value)


def test_map_with_two_colours_swapped() -> None:
    swapped = OFFICES.copy()
    swapped[3], swapped[4] = swapped[4], swapped[3]  # yellow <-> blue
    with pytest.raises(ConfigError) as err:
        build_world(swapped, 0, lab_sim(), MISSIONS)
    message = str(err.value)
    assert err.value.field == "sim.world.image" and "sim.world.image" in message
    assert "office 3" in message and "'yellow'" in message and "'blue'" in message


def test_bad_aspect_ratio() -> None:
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, lab_sim(size_m=[5.0, 4.0]), MISSIONS)
    assert err.value.field == "sim.world.size_m" and "sim.world.size_m" in str(err.value)


def test_start_off_the_tape() -> None:
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, lab_sim(start={"x_m": 0.0, "y_m": 0.0, "heading_deg": 0.0}), MISSIONS)
    assert err.value.field == "sim.world.start" and "sim.world.start" in str(err.value)


def test_lab_floor_script_matches_png(tmp_path: pathlib.Path) -> None:
    """The committed PNG is what the script draws (so it can be regenerated and reviewed)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_lab_floor", MISSIONS / "worlds" / "make_lab_floor.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    xy, kappa = module.centreline()
    drawn = module.draw(xy, module.place_patches(kappa, 0.001, len(module.OFFICES)))
    shipped = cv2.cvtColor(cv2.imread(str(MISSIONS / "worlds" / "lab_floor.png")), cv2.COLOR_BGR2RGB)
    # Allow anti-aliasing differences between OpenCV builds, not a different drawing.
    differs = np.any(drawn != shipped, axis=2)
    assert differs.mean() < 0.002
    assert np.abs(drawn.astype(int) - shipped.astype(int)).mean() < 0.5
