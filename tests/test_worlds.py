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


def test_absurd_stretch_refused() -> None:
    """Non-square pixels are fine (a stretched Gazebo texture); 8:1 is a mistake in size_m."""
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, lab_sim(size_m=[5.0, 40.0]), MISSIONS)
    assert err.value.field == "sim.world.size_m" and "sim.world.size_m" in str(err.value)
    assert "5 x 40 m" in str(err.value) and "swapped" in str(err.value)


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


# --- Course worlds as Gazebo has them (issue 11, item 5) --------------------------------------------
# The course's ground models are a 583 x 653 px texture stretched over a 5 m x 5 m plane (pixels
# 8.58 x 7.66 mm), with the tape 2 px wide. We draw such a model ourselves: the lab floor's loop and
# patches (missions/worlds/make_lab_course.py), in a Gazebo model folder with model.config, a
# model.sdf with a <plane> visual, an OGRE material script and the texture PNG.

COURSE_PX = (583, 653)


def _script(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, MISSIONS / "worlds" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def course():
    return _script("make_lab_course")


@pytest.fixture(scope="module")
def course_layout(course) -> tuple[np.ndarray, np.ndarray]:
    return course.layout()  # the true centreline (1 mm steps) and patch centres


@pytest.fixture(scope="module")
def course_model(course, course_layout, tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    texture = course.draw(*course_layout, *COURSE_PX, tape_px=2, size_m=(5.0, 5.0))
    assert texture.shape == (653, 583, 3)
    value, low = texture.max(axis=2).astype(float), texture.min(axis=2).astype(float)
    ink = np.clip((222 - value) / (222 - 25), 0, 1) * (value - low < 30)  # tape share of each pixel
    across = ink[:, : 583 // 2].sum(axis=1)  # rows across the loop's (steep) left side
    assert 1.9 <= np.median(across[across > 1]) <= 2.5  # 2 px tape
    return course.write_model(tmp_path_factory.mktemp("gazebo") / "course", texture, (5.0, 5.0), name="course")


def gazebo_sim(model: pathlib.Path | str, palette: dict[str, list[float]] = PALETTE) -> SimSpec:
    return SimSpec.model_validate({"palette": palette, "world": {"gazebo_model": str(model), "start": LAB_START}})


def assert_traces_the_drawn_loop(world: World, truth: np.ndarray) -> None:
    assert world.loop_length_m == pytest.approx(13.346, abs=0.05)
    assert [p.colour for p in world.patches] == OFFICES
    assert max(world.distance_to_line(*p) for p in truth[::100]) < 0.006  # every 10 cm of the drawn tape
    for p in world.patches:
        assert world.office_at(*p.centre_xy) == p.office
        assert np.abs(pixel(world, p.centre_xy) - PALETTE[p.colour]).max() <= 2
        assert 0.3 <= covered_length(world, p.office) <= 0.5


def test_gazebo_model_folder_loads(course_model: pathlib.Path, course_layout) -> None:
    world = build_world(OFFICES, 0, gazebo_sim(course_model), MISSIONS)
    assert world.size_m == pytest.approx((5.0, 5.0), abs=0.01)  # the plane's <size>, pixels made square
    assert_traces_the_drawn_loop(world, course_layout[0])
    x, y, _ = world.start_pose
    assert world.distance_to_line(x, y) < 0.01
    assert world.patches[0].centre_s - 0.2 == pytest.approx(0.3, abs=0.03)


def test_gazebo_model_sdf_file_and_relative_path(course_model: pathlib.Path) -> None:
    by_file = build_world(OFFICES, 0, gazebo_sim("course/model.sdf"), course_model.parent)
    assert by_file.loop_length_m == pytest.approx(13.346, abs=0.05)


def test_ground_plane_size_and_material_texture(course_model: pathlib.Path, tmp_path: pathlib.Path) -> None:
    from hal.sim.gazebo_model import read_ground_plane

    ground = read_ground_plane(course_model)
    assert ground.size_m == (5.0, 5.0) and ground.sdf == course_model / "model.sdf"
    assert ground.texture == course_model / "materials" / "textures" / "course.png"
    # The layout of turtlebot3_autorace/course: model://<parent>/<model>/..., size 4 x 4, two URIs,
    # and a model.config that lists several SDF versions (the newest one present is read).
    model = tmp_path / "turtlebot3_autorace" / "course"
    (model / "materials" / "scripts").mkdir(parents=True)
    (model / "materials" / "textures").mkdir(parents=True)
    cv2.imwrite(str(model / "materials" / "textures" / "floor.png"), np.zeros((8, 8, 3), np.uint8))
    (model / "materials" / "scripts" / "course.material").write_text(
        "// a comment\nmaterial other { technique { pass { texture_unit { texture nope.png } } } }\n"
        "material course\n{\n  receive_shadows off\n  technique\n  {\n    pass\n    {\n      texture_unit\n"
        "      {\n        texture floor.png\n        filtering anisotropic\n      }\n    }\n  }\n}\n"
    )
    (model / "model.config").write_text(
        '<?xml version="1.0"?><model><name>course</name><sdf version="1.5">old.sdf</sdf>'
        '<sdf version="1.6">model.sdf</sdf></model>'
    )
    (model / "model.sdf").write_text(
        '<?xml version="1.0" ?><sdf version="1.6"><model name="course"><static>true</static><link name="l">'
        "<collision name='c'><geometry><plane><normal>0 0 1</normal><size>4 4</size></plane></geometry></collision>"
        "<visual name='course_visual'><geometry><plane><normal>0 0 1</normal><size>4 3.5</size></plane></geometry>"
        "<material><script><uri>model://turtlebot3_autorace/course/materials/scripts</uri>"
        "<uri>model://turtlebot3_autorace/course/materials/textures</uri><name>course</name></script></material>"
        "</visual></link></model></sdf>"
    )
    ground = read_ground_plane(model)
    assert ground.size_m == (4.0, 3.5) and ground.visual == "course_visual"
    assert ground.texture == model / "materials" / "textures" / "floor.png"
    # gz-sim models name the texture in a PBR material (turtlebot3_autorace_2025/ground)
    (model / "model.sdf").write_text(
        "<sdf version='1.5'><model name='ground_plane'><link name='link'><visual name='visual'><geometry><plane>"
        "<normal>0 0 1</normal><size>3 3</size></plane></geometry><material><pbr><metal><albedo_map>"
        "model://course/materials/textures/floor.png</albedo_map></metal></pbr></material></visual></link></model></sdf>"
    )
    ground = read_ground_plane(model / "model.sdf")
    assert ground.size_m == (3.0, 3.0) and ground.texture == model / "materials" / "textures" / "floor.png"


@pytest.mark.parametrize(
    "mistake, expected",
    [
        ("no folder", "no such file"),
        ("no plane", "<geometry><plane>"),
        ("no such material", "material 'course' of"),
        ("no texture file", "texture 'course.png'"),
        ("grey plane", "Gazebo built-in material"),
    ],
)
def test_gazebo_model_mistakes(course_model: pathlib.Path, tmp_path: pathlib.Path, mistake: str, expected: str) -> None:
    import shutil

    model = tmp_path / "course"
    shutil.copytree(course_model, model)
    sdf = model / "model.sdf"
    if mistake == "no folder":
        model = tmp_path / "nope"
    elif mistake == "no plane":
        sdf.write_text(sdf.read_text().replace("<plane>", "<box>").replace("</plane>", "</box>"))
    elif mistake == "no such material":
        script = model / "materials" / "scripts" / "course.material"
        script.write_text(script.read_text().replace("material course", "material something_else"))
    elif mistake == "no texture file":
        (model / "materials" / "textures" / "course.png").unlink()
    elif mistake == "grey plane":  # Gazebo's own ground_plane model: a built-in colour, no texture
        text = sdf.read_text().replace("model://course/materials/scripts", "file://media/materials/scripts/gazebo.material")
        sdf.write_text(text.replace("<name>course</name>", "<name>Gazebo/Grey</name>"))
    with pytest.raises(ConfigError) as err:
        build_world(OFFICES, 0, gazebo_sim(model), tmp_path, "m.yaml")
    assert err.value.field == "sim.world.gazebo_model" and expected in str(err.value)


def test_non_square_pixels_are_resampled(course_model: pathlib.Path, course_layout) -> None:
    """The texture as a plain image world: 583 x 653 px over 5 x 5 m used to be refused."""
    texture = course_model / "materials" / "textures" / "course.png"
    world = build_world(OFFICES, 0, lab_sim(image=str(texture), size_m=[5.0, 5.0]), MISSIONS)
    assert world.metres_per_px == pytest.approx(0.005)
    assert world.size_m == pytest.approx((5.0, 5.0), abs=0.01)
    assert_traces_the_drawn_loop(world, course_layout[0])


@pytest.mark.parametrize("size_m", [[5.0, 5.0 * 653 / 583], [5.0 * 583 / 653, 5.0], [5.0, 5.0]], ids=["8.6mm", "7.7mm", "5mm"])
def test_two_px_tape_traces(course, course_layout, tmp_path: pathlib.Path, size_m: list[float]) -> None:
    """2 px tape at square pixels of 8.6 mm and 7.7 mm (583 x 653 px), and of 5 mm (1000 x 1000 px)."""
    px = (1000, 1000) if size_m == [5.0, 5.0] else COURSE_PX
    texture = course.draw(*course_layout, *px, tape_px=2, size_m=tuple(size_m))
    cv2.imwrite(str(tmp_path / "floor.png"), cv2.cvtColor(texture, cv2.COLOR_RGB2BGR))
    world = build_world(OFFICES, 0, lab_sim(image="floor.png", size_m=size_m), tmp_path)
    assert_traces_the_drawn_loop(world, course_layout[0])


PALE = {  # a real camera's white balance: orange reads salmon, yellow beige, blue lavender-grey
    "floor": [200, 196, 188],
    "line": [70, 68, 66],
    "orange": [210, 160, 150],
    "yellow": [195, 185, 160],
    "green": [150, 175, 145],
    "blue": [160, 160, 185],
}


def test_patch_colours_matched_by_the_drawings_hues_not_the_palette() -> None:
    """The drawing's orange (hue 29) is nearer the pale palette's yellow (43) than its orange (10):
    the palette says what the camera sees, the drawing says which patch is which."""
    sim = SimSpec.model_validate({"palette": PALE, "world": lab_sim().world.model_dump()})
    world = build_world(OFFICES, 0, sim, MISSIONS)
    assert [p.colour for p in world.patches] == OFFICES
    for p in world.patches:
        assert np.abs(pixel(world, p.centre_xy) - PALE[p.colour]).max() <= 2


def test_drawing_colours_by_structure() -> None:
    from hal.sim.world_image import drawing_colours

    # drawn in odd hues (blue as purple, yellow as gold): the map's structure names them
    hues = [130, 25, 128, 45, 272, 131, 27, 44, 268, 270, 24, 46]
    names, hue_of = drawing_colours(hues, OFFICES)
    assert names == OFFICES and hue_of["blue"] == pytest.approx(270, abs=2)
    swapped = OFFICES.copy()
    swapped[3], swapped[4] = swapped[4], swapped[3]
    names, _ = drawing_colours(hues, swapped)
    assert names == OFFICES  # patches 4 and 5 are drawn unlike what the swapped map says


def test_course_script_matches_shipped_model(course, course_layout) -> None:
    from hal.sim.gazebo_model import read_ground_plane

    ground = read_ground_plane(MISSIONS / "worlds" / "lab_course")
    assert ground.size_m == (5.0, 5.0)
    shipped = cv2.cvtColor(cv2.imread(str(ground.texture)), cv2.COLOR_BGR2RGB)
    drawn = course.draw(*course_layout)
    assert shipped.shape == (653, 583, 3)
    assert np.any(drawn != shipped, axis=2).mean() < 0.002
    assert np.abs(drawn.astype(int) - shipped.astype(int)).mean() < 0.5


@pytest.mark.parametrize("name", ["lab.yaml", "lab_floor.yaml"])
def test_shipped_missions_deliver_on_a_gazebo_course(course_model: pathlib.Path, tmp_path: pathlib.Path, name: str) -> None:
    """The shipped missions' settings, their world replaced by the course model, deliver exactly 4, 6, 8."""
    import re

    from missions.backends import open_backend
    from missions.compiler import compile_mission
    from missions.loader import load_mission
    from missions.runner import run_mission

    text = (MISSIONS / name).read_text()
    world = (f"  world:\n    gazebo_model: {course_model}\n"
             f"    start: {{x_m: {LAB_START['x_m']}, y_m: {LAB_START['y_m']}, heading_deg: {LAB_START['heading_deg']}}}\n")
    text, count = re.subn(r"(?m)^  world:\n(?:    .*\n)+", world, text)
    assert count == 1
    (tmp_path / name).write_text(text)
    mission = load_mission(tmp_path / name)
    hal = open_backend(mission, name="sim", seed=1)
    summary = run_mission(compile_mission(mission), hal).summary()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["delivered"] == [4, 6, 8]
    assert [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8]
    assert summary["false_deliveries"] == [] and summary["missed_targets"] == []


def test_the_shipped_course_mission_delivers_on_its_first_lap_on_seed_2() -> None:
    """lab_course.yaml seed 2 delivered office 8 a lap later (176.9 s): after office 7 its reading stayed
    ambiguous with blue office 9. The Gazebo ground's patch spacing in the filter (localization.odometry,
    spacing_m: world) tells them apart: 82.75 s."""
    from missions.backends import open_backend
    from missions.compiler import compile_mission
    from missions.loader import load_mission
    from missions.runner import run_mission

    mission = load_mission(MISSIONS / "lab_course.yaml")
    summary = run_mission(compile_mission(mission), open_backend(mission, name="sim", seed=2)).summary()
    assert summary["outcome"] == "completed" and [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8]
    assert summary["false_deliveries"] == [] and summary["sim_time_s"] < 120, summary["sim_time_s"]


@pytest.mark.parametrize("sigma_px", [0.0, 0.6, 2.5, 4.0])
def test_blurred_edges_are_the_rounded_saturated_gaussian_blur(sigma_px: float) -> None:
    """blur_edges skips the float copies of the plain formula (fresh memory is most of a world's
    cost); the bytes it gives must be the formula's, half-way values and the palette's ends included."""
    from hal.sim.world_generated import blur_edges

    rng = np.random.default_rng(3)
    floor = np.full((120, 160, 3), 178.0, np.float32)
    for _ in range(30):
        r, c, h, w = rng.integers(0, 110), rng.integers(0, 150), rng.integers(1, 30), rng.integers(1, 30)
        floor[r:r + h, c:c + w] = rng.choice([0, 25, 254.5, 255, 60.5], size=3)
    got = blur_edges(floor, sigma_px * 0.004, 0.004)
    blurred = cv2.GaussianBlur(floor, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE) if sigma_px else floor
    assert got.dtype == np.uint8
    np.testing.assert_array_equal(got, np.clip(np.rint(blurred), 0, 255).astype(np.uint8))
    below = floor - 40.0  # not a floor's colours: negative values saturate at 0, not fold
    np.testing.assert_array_equal(blur_edges(below, 0.0, 0.004), np.clip(np.rint(below), 0, 255).astype(np.uint8))
