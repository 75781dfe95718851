"""Perception on frames rendered by the simulator's camera (not synthetic drawings)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hal.sim.backend import FloorRenderer
from hal.sim.camera import PinholeCamera
from hal.sim.lighting import NoiseBank
from hal.sim.worlds import build_world
from missions.loader import load_mission
from perception.classifiers import make_classifier
from perception.colour import NOTHING, read_colour
from perception.line import detect_line, find_line_column, find_line_robust

NEUTRAL = (1.0, 1.0, 1.0)


def rig(path: str):
    mission = load_mission(path)
    spec = mission.spec
    world = build_world(list(mission.colours), mission.start_before, spec.sim, mission.base_dir)
    camera = PinholeCamera.from_spec(spec.sim.camera)
    renderer = FloorRenderer(world, camera, tuple(int(c) for c in spec.sim.palette["floor"]))
    noise = NoiseBank(camera.height, camera.width, spec.sim.noise_sigma, np.random.default_rng(0))
    return mission, world, camera, renderer, noise


def pose_along(world, s: float, lateral: float = 0.0, dheading: float = 0.0) -> tuple[float, float, float]:
    """A pose on the tape centreline at arc length ``s``, shifted ``lateral`` metres to the left."""
    i = int(np.searchsorted(world.path_s, s))
    a, b = world.path[i % len(world.path)], world.path[(i + 1) % len(world.path)]
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    x = a[0] - lateral * math.sin(heading)
    y = a[1] + lateral * math.cos(heading)
    return x, y, heading + dheading


@pytest.mark.parametrize("lateral_cm", [-4, -2, -1, 0, 1, 2, 4])
def test_robust_line_position_matches_the_projected_tape_centre(lateral_cm: float) -> None:
    mission, world, camera, renderer, noise = rig("missions/lab.yaml")
    pose = pose_along(world, 0.05, lateral=lateral_cm / 100.0)
    frame = noise.add(renderer.render(pose, NEUTRAL, None, 0), 3)
    line = detect_line(frame, mission.spec.perception.line)
    assert line.found
    # where the tape centre is in the line band's middle row, by the camera model
    band = mission.spec.perception.line.band.rows
    row = (band[0] + band[1]) / 2 * camera.height
    ahead = camera.image_to_floor(np.array([[camera.cx, row]]), pose)[0]
    # the tape runs along the heading; its centre is `lateral` to the right of the robot's track
    centre = ahead + np.array([math.sin(pose[2]), -math.cos(pose[2])]) * (lateral_cm / 100.0)
    expected = camera.project(centre[None, :], pose)[0][0]
    assert line.position_px == pytest.approx(expected, abs=3.0)
    # robot left of the tape -> tape right of the image centre
    if lateral_cm > 0:
        assert line.position_px > camera.cx + 20
    if lateral_cm < 0:
        assert line.position_px < camera.cx - 20


def test_line_is_lost_on_a_patch_and_the_column_method_does_not_notice() -> None:
    mission, world, camera, renderer, noise = rig("missions/lab.yaml")
    office = world.patches[3]
    pose = pose_along(world, office.centre_s - camera.x_m)
    frame = noise.add(renderer.render(pose, NEUTRAL, None, 0), 1)
    assert not find_line_robust(frame, mission.spec.perception.line).found
    assert find_line_column(frame, mission.spec.perception.line.band, 10).found  # the report's method: always


@pytest.mark.parametrize("path", ["missions/lab.yaml", "missions/seed.yaml", "missions/lab_floor.yaml"])
def test_each_patch_reads_as_its_colour_and_the_tape_as_nothing(path: str) -> None:
    mission, world, camera, renderer, noise = rig(path)
    classifier = make_classifier(mission.colour_spec)
    reading = mission.spec.perception.colour
    for patch in world.patches:
        pose = pose_along(world, patch.centre_s - camera.x_m)
        frame = noise.add(renderer.render(pose, NEUTRAL, None, 0), patch.office)
        assert classifier.classify(read_colour(frame, reading)) == patch.colour, f"office {patch.office}"
        # half way to the next patch: bare floor and tape
        between = pose_along(world, (patch.centre_s + 0.6 - camera.x_m) % world.loop_length_m)
        if world.office_at(*camera.centre_floor_point(between)) is None:
            frame = noise.add(renderer.render(between, NEUTRAL, None, 0), 50 + patch.office)
            assert classifier.classify(read_colour(frame, reading)) == NOTHING


def test_a_reading_straddling_a_patch_edge_is_not_a_confident_wrong_colour() -> None:
    mission, world, camera, renderer, noise = rig("missions/lab.yaml")
    classifier = make_classifier(mission.colour_spec)
    reading = mission.spec.perception.colour
    length = mission.spec.sim.world.patch_length_m
    for patch in world.patches:
        for k in np.linspace(-0.05, 0.05, 11):  # camera centre around the patch's leading edge
            pose = pose_along(world, patch.centre_s - length / 2 + k - camera.x_m)
            frame = noise.add(renderer.render(pose, NEUTRAL, None, 0), 7)
            assert classifier.classify(read_colour(frame, reading)) in (patch.colour, NOTHING)
