"""Lift detection: the pure detector over IMU samples, and the simulator's IMU during a kidnap."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from behaviours.config import LiftDetection
from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.loader import load_mission_text
from perception.lift import GRAVITY, LiftDetector, LiftLimits

LAB = "missions/lab.yaml"
DEFAULTS = LiftDetection()
LIMITS = LiftLimits(math.radians(DEFAULTS.max_tilt_deg), DEFAULTS.max_accel_dev, DEFAULTS.confirm_s,
                    DEFAULTS.settle_s)
LEVEL = (0.0, 0.0, GRAVITY)


def feed(detector: LiftDetector, samples: list[tuple[float, tuple[float, float, float]]], t0: float = 0.0,
         dt: float = 0.05) -> list[tuple[float, str]]:
    out = []
    for i, (tilt, accel) in enumerate(samples):
        change = detector.observe(tilt, accel, t0 + i * dt)
        if change:
            out.append((round(t0 + i * dt, 3), change))
    return out


def tilted(deg: float) -> tuple[float, tuple[float, float, float]]:
    t = math.radians(deg)
    return t, (0.0, GRAVITY * math.sin(t), GRAVITY * math.cos(t))


def test_standing_and_driving_never_count_as_lifted() -> None:
    rng = np.random.default_rng(1)
    samples = [(abs(rng.normal(0, 0.01)), (rng.normal(0, 0.3), rng.normal(0, 0.3), GRAVITY + rng.normal(0, 0.3)))
               for _ in range(2000)]  # 100 s of driving: vibration and accelerations well under 1 m/s^2
    assert feed(LiftDetector(LIMITS), samples) == []


def test_a_bump_shorter_than_confirm_s_is_not_a_lift() -> None:
    bump = [(0.0, LEVEL)] * 5 + [(0.0, (0.0, 0.0, GRAVITY + 6.0))] * 2 + [(0.0, LEVEL)] * 40  # 0.1 s of a jolt
    assert feed(LiftDetector(LIMITS), bump) == []


def test_tilt_is_a_lift_and_level_and_still_for_settle_s_puts_it_down() -> None:
    samples = [(0.0, LEVEL)] * 10 + [tilted(15.0)] * 30 + [(0.0, LEVEL)] * 40
    assert feed(LiftDetector(LIMITS), samples) == [(0.6, "lifted"), (3.0, "put_down")]


def test_held_level_but_jerked_up_is_a_lift_too_and_shaking_delays_the_put_down() -> None:
    up = [(0.0, (0.0, 0.0, GRAVITY + 3.0))] * 6  # 0.3 s of 0.3 g upwards
    shaky = [(0.0, (0.0, 0.0, GRAVITY + (1.5 if i % 2 else -1.5))) for i in range(20)]  # carried: above half the limit
    samples = [(0.0, LEVEL)] * 4 + up + shaky + [(0.0, LEVEL)] * 30
    assert feed(LiftDetector(LIMITS), samples) == [(0.3, "lifted"), (2.5, "put_down")]


def sim(kidnap: dict) -> SimBackend:
    data = yaml.safe_load(Path(LAB).read_text())
    data["sim"]["faults"] = {"kidnaps": [kidnap]}
    mission = load_mission_text(yaml.safe_dump(data), LAB, base_path=Path(LAB))
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    return SimBackend(world, mission.spec.sim, seed=3)


def test_the_simulated_imu_feels_the_lift_and_the_wheels_spin_in_the_air() -> None:
    hal = sim({"at_s": 1.0, "to_office": 5, "lift_s": 1.0, "tilt_deg": 20})
    hal.start()
    samples = []
    while hal.now() < 3.0:
        hal.command(0.1, 0.0)
        imu = hal.imu()
        samples.append((imu.stamp, math.degrees(imu.tilt), np.linalg.norm(imu.accel)))
        if abs(hal.now() - 1.2) < 1e-6:
            in_air_pose, in_air_odo = hal.true_pose, hal.odometry()
        hal.advance(0.05)
        if abs(hal.now() - 1.9) < 1e-6:
            assert hal.true_pose == in_air_pose  # the wheels turn ...
            # ... the encoders count, and the gyro (odometry's heading) feels no turn: straight on
            assert hal.odometry().y == pytest.approx(in_air_odo.y, abs=1e-3) and hal.odometry().x > in_air_odo.x + 0.05
    level = [tilt for t, tilt, _ in samples if t < 1.0 or t >= 2.0]
    air = [tilt for t, tilt, _ in samples if 1.0 <= t < 2.0]
    assert max(level) < 1.0 and min(air) > 19.0
    jerk = [a for t, _, a in samples if 1.0 <= t < 1.3]
    assert min(jerk) > GRAVITY + 2.5
    hal.close()
