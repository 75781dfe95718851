"""The simulated camera sees the floor where a real pinhole camera on the robot would."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hal.sim.backend import SimBackend
from hal.sim.camera import PinholeCamera
from hal.sim.config import SimCamera, SimSpec
from hal.sim.synthetic import straight_world
from hal.sim.world import Patch, World

FLOOR = (200, 200, 200)
LINE = (30, 30, 30)


def make_world(tapes_y: tuple[float, ...] = (0.0,), *, floor: tuple[int, int, int] = FLOOR, mpp: float = 0.002,
               size_m: tuple[float, float] = (3.0, 1.2)) -> World:
    """A floor with straight tapes along world x at the given y offsets (1.5 cm wide)."""
    return straight_world(size_m=size_m, mpp=mpp, floor=floor, line=LINE, tapes_y=tapes_y, path_x=(-1.0, 1.0),
                          start_pose=(0.0, 0.0, 0.0))


def make_spec(**camera: float) -> SimSpec:
    return SimSpec(palette={"floor": list(FLOOR), "line": list(LINE)}, noise_sigma=0.0, camera=SimCamera(**camera))


def render(world: World, spec: SimSpec) -> np.ndarray:
    sim = SimBackend(world, spec)
    sim.start()
    frame = sim.latest_frame()
    assert frame is not None
    return frame.image.astype(float)


def closed_form(cam: PinholeCamera, fwd: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sim-perception-telemetry.md 2.1: z' = h sin + D cos, u = cx - fY/z', v = cy + f(h cos - D sin)/z'."""
    th = math.radians(cam.pitch_deg)
    d = fwd - cam.x_m
    z = cam.z_m * math.sin(th) + d * math.cos(th)
    return cam.cx - cam.f * left / z, cam.cy + cam.f * (cam.z_m * math.cos(th) - d * math.sin(th)) / z


@pytest.mark.parametrize("pitch", [30.0, 60.0, 75.0, 90.0])
def test_projection_matches_closed_form(pitch: float) -> None:
    cam = PinholeCamera(640, 480, 500.0, x_m=0.13, z_m=0.10, pitch_deg=pitch)
    rng = np.random.default_rng(1)
    fwd = rng.uniform(0.15, 0.6, 50)
    left = rng.uniform(-0.1, 0.1, 50)
    u, v = closed_form(cam, fwd, left)
    uv = cam.project(np.stack([fwd, left], axis=-1))
    np.testing.assert_allclose(uv[:, 0], u, atol=1e-9)
    np.testing.assert_allclose(uv[:, 1], v, atol=1e-9)


def test_projection_follows_the_robot_pose() -> None:
    cam = PinholeCamera(640, 480, 500.0, x_m=0.13, z_m=0.10, pitch_deg=45.0)
    pose = (1.0, -0.5, math.radians(120.0))
    fwd, left = 0.3, 0.04
    c, s = math.cos(pose[2]), math.sin(pose[2])
    world = (pose[0] + c * fwd - s * left, pose[1] + s * fwd + c * left)
    np.testing.assert_allclose(cam.project(np.array(world), pose), cam.project(np.array([fwd, left])), atol=1e-9)


def test_reference_numbers_for_a_tilted_camera() -> None:
    """The numeric check of 2.1: h = 0.10 m, pitch 30 deg, f = 500, 640x480, camera over the axle."""
    cam = PinholeCamera(640, 480, 500.0, x_m=0.0, z_m=0.10, pitch_deg=30.0)
    centre, bottom, corner, top = cam.image_to_floor(np.array([[cam.cx, cam.cy], [cam.cx, 479], [0, 479], [cam.cx, 0]]))
    assert centre == pytest.approx([0.173, 0.0], abs=1e-3)
    assert bottom[0] == pytest.approx(0.069, abs=1e-3)
    assert corner[1] == pytest.approx(0.07, abs=1e-3)  # bottom row is +-0.07 m wide
    assert top[0] == pytest.approx(1.31, abs=0.02)  # 1.31 with cy = 240, 1.30 with cy = 239.5
    assert cam.centre_floor_point((0.0, 0.0, 0.0)) == pytest.approx((0.1732, 0.0), abs=1e-4)


def test_default_camera_sees_a_small_patch_of_floor_centred_ahead() -> None:
    cam = PinholeCamera.from_spec(SimCamera())
    corners = cam.image_to_floor(np.array([[0, 0], [639, 479]]))
    (far, left), (near, right) = corners
    assert far - near == pytest.approx(0.126, abs=1e-3)
    assert left - right == pytest.approx(0.168, abs=1e-3)
    assert (far + near) / 2 == pytest.approx(0.13, abs=1e-9)
    assert far > near and left > 0 > right  # top of the image is ahead, left is left
    assert cam.centre_floor_point((1.0, 2.0, math.pi / 2)) == pytest.approx((1.0, 2.13))


def test_image_to_floor_inverts_project_and_rejects_the_sky() -> None:
    cam = PinholeCamera(640, 480, 500.0, x_m=0.13, z_m=0.10, pitch_deg=20.0)
    pose = (0.3, 0.2, 0.7)
    uv = np.array([[10.0, 470.0], [600.0, 300.0], [320.0, cam.horizon_row + 2.0]])
    np.testing.assert_allclose(cam.project(cam.image_to_floor(uv, pose), pose), uv, atol=1e-6)
    assert np.isnan(cam.image_to_floor(np.array([320.0, cam.horizon_row - 1.0]), pose)).all()


def test_floor_image_homography_agrees_with_world_to_px() -> None:
    world = make_world()
    cam = PinholeCamera.from_spec(SimCamera(pitch_deg=50.0))
    pose = (0.2, 0.1, 0.4)
    pts = np.array([[0.4, 0.1], [0.5, 0.3], [0.35, 0.05]])
    px = np.concatenate([world.to_px(pts), np.ones((3, 1))], axis=1) @ cam.floor_image_homography(
        pose, world.metres_per_px, world.origin_px).T
    np.testing.assert_allclose(px[:, :2] / px[:, 2:], cam.project(pts, pose), atol=1e-6)


def dark_columns(row: np.ndarray) -> np.ndarray:
    """Centres of the dark runs in one image row."""
    dark = row.mean(axis=-1) < 115
    edges = np.flatnonzero(np.diff(dark.astype(int)))
    return (edges[0::2] + edges[1::2]) / 2.0 + 0.5


def test_tape_on_the_left_appears_left_of_the_image_centre() -> None:
    spec = make_spec()
    cam = PinholeCamera.from_spec(spec.camera)
    expected = cam.cx - cam.f * 0.02 / cam.z_m  # about 243
    left = dark_columns(render(make_world((0.02,)), spec)[-20])
    right = dark_columns(render(make_world((-0.02,)), spec)[-20])
    assert left == pytest.approx([expected], abs=2.0)
    assert right == pytest.approx([2 * cam.cx - expected], abs=2.0)


def test_parallel_tapes_converge_towards_the_top_at_pitch_60() -> None:
    spec = make_spec(pitch_deg=60.0)
    image = render(make_world((0.05, -0.05)), spec)
    bottom, top = dark_columns(image[470]), dark_columns(image[40])
    assert len(bottom) == len(top) == 2
    assert top[1] - top[0] < 0.8 * (bottom[1] - bottom[0])
    assert bottom.mean() == pytest.approx(319.5, abs=2.0) and top.mean() == pytest.approx(319.5, abs=2.0)


def test_rows_above_the_horizon_are_floor_coloured() -> None:
    spec = make_spec(pitch_deg=20.0)
    cam = PinholeCamera.from_spec(spec.camera)
    assert cam.sky_rows > 50
    image = render(make_world((0.0,), floor=(90, 90, 90)), spec)  # floor image darker than the palette
    assert (image[: cam.sky_rows] == FLOOR).all()
    assert (image[-1].mean(axis=-1) < 100).all()  # near floor comes from the floor image


def test_rows_above_the_horizon_take_the_room_light_like_the_floor() -> None:
    """The light is applied before the upsample (hal/sim/backend.py FloorRenderer): the rows the
    renderer fills afterwards, above the horizon, must be lit as well, not left at the bare palette."""
    from hal.sim.config import Lighting
    from hal.sim.lighting import Light, lit_colour

    spec = make_spec(pitch_deg=20.0).model_copy(update={"lighting": Lighting(gain=0.6, cast=[1.0, 0.9, 0.8])})
    cam = PinholeCamera.from_spec(spec.camera)
    image = render(make_world((0.0,)), spec)
    lit = lit_colour(FLOOR, Light(0.6, (1.0, 0.9, 0.8)))
    assert (image[: cam.sky_rows] == lit).all()
    assert np.abs(image[-1][:50] - lit).max() <= 1  # the bare floor below the horizon: the same light


def test_patch_ahead_comes_into_view_at_the_top_first() -> None:
    world = make_world()
    cx, cy = world.origin_px
    u0 = int(cx + 0.5 / world.metres_per_px)
    world.floor[:, u0 : u0 + 150] = (220, 120, 30)  # orange from x = 0.5 m
    world.office_label[:, u0 : u0 + 150] = 0
    world.patches.append(Patch(0, "orange", 0.6, (0.65, 0.0)))
    sim = SimBackend(world, make_spec())
    sim.start()
    sim.command(0.1, 0.0)
    for _ in range(200):
        sim.advance(0.05)
        frame = sim.latest_frame()
        assert frame is not None
        orange = ((frame.image[..., 0] > 180) & (frame.image[..., 2] < 80)).any(axis=1)
        if orange.any():
            break
    rows = np.flatnonzero(orange)
    assert rows.max() < 240 and rows.min() == 0
    assert sim.ground_truth().office_under_camera is None
