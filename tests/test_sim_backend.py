"""The simulated robot drives, sees, drifts and fails the way the mission runner must cope with."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hal.sim.backend import SimBackend
from hal.sim.config import (
    CameraDropout,
    Lighting,
    LightingStep,
    SimCamera,
    SimDrive,
    SimFaults,
    SimGyro,
    SimSpec,
    WheelSlip,
)
from hal.sim.kinematics import DifferentialDrive
from hal.sim.lighting import LightingSchedule, NoiseBank, apply_lighting
from hal.sim.synthetic import straight_world
from hal.sim.world import World
from missions.errors import BackendError

FLOOR = (200, 200, 200)
LINE = (30, 30, 30)
BLUE = (40, 70, 200)


def make_world(mpp: float = 0.002) -> World:
    """3 m x 1.2 m: a tape along world x at y = 0 and a blue patch (office 0) for 0.05 <= x <= 0.25."""
    return straight_world(mpp=mpp, floor=FLOOR, line=LINE, patch=("blue", BLUE, (0.05, 0.25)), path_x=(-1.4, 1.4))


def make_spec(**overrides: object) -> SimSpec:
    fields: dict[str, object] = {"palette": {"floor": list(FLOOR), "line": list(LINE), "blue": list(BLUE)}}
    fields.update(overrides)
    return SimSpec(**fields)  # type: ignore[arg-type]


def started(spec: SimSpec | None = None, *, seed: int = 0, world: World | None = None,
            heading: str = "imu") -> SimBackend:
    sim = SimBackend(world or make_world(), spec or make_spec(), seed=seed, heading=heading)  # type: ignore[arg-type]
    sim.start()
    return sim


def run(sim: SimBackend, seconds: float, dt: float = 0.05) -> None:
    for _ in range(round(seconds / dt)):
        sim.advance(dt)


# ------------------------------------------------------------------ lifecycle


def test_frames_exist_only_after_start_and_close_stops_the_robot() -> None:
    sim = SimBackend(make_world(), make_spec())
    assert sim.latest_frame() is None
    with pytest.raises(BackendError, match="start"):
        sim.advance(0.05)
    sim.start()
    frame = sim.latest_frame()
    assert frame is not None and frame.stamp == 0.0 and frame.image.shape == (480, 640, 3)
    assert frame.image.dtype == np.uint8
    sim.command(0.1, 0.3)
    sim.close()
    sim.close()
    assert sim.command_log[-1][1:] == (0.0, 0.0)
    assert len(sim.command_log) == 2


def test_stale_frame_is_the_same_object_until_the_next_capture() -> None:
    sim = started()
    first = sim.latest_frame()
    sim.advance(0.02)  # the next capture is at 1/30 s
    assert sim.latest_frame() is first
    sim.advance(0.02)
    newer = sim.latest_frame()
    assert newer is not first and newer is not None
    assert newer.stamp == pytest.approx(1 / 30) and newer.seq == first.seq + 1  # type: ignore[union-attr]
    assert sim.now() == pytest.approx(0.04)


def test_start_after_running_resets_to_the_start_pose() -> None:
    sim = started(make_spec(noise_sigma=0.0))
    first = sim.latest_frame()
    sim.command(0.2, 0.5)
    run(sim, 1.0)
    sim.close()
    sim.start()
    assert sim.now() == 0.0 and sim.true_pose.x == pytest.approx(-0.5) and sim.odometry().x == 0.0
    assert sim.command_log == []
    np.testing.assert_array_equal(sim.latest_frame().image, first.image)  # type: ignore[union-attr]


def test_realtime_paces_wall_time_to_sim_time() -> None:
    sim = SimBackend(make_world(), make_spec(), realtime=True)
    sim.start()
    t0 = time.monotonic()
    sim.advance(0.1)
    assert time.monotonic() - t0 >= 0.09


# ----------------------------------------------------------------------- drive


def test_commands_are_clamped_to_waffle_pi_limits() -> None:
    sim = started(make_spec(drive=SimDrive(wheel_noise=0.0)))
    sim.command(1.0, -5.0)
    assert sim.command_log[-1] == (0.0, 0.26, -1.82)
    sim.command(float("nan"), 0.0)
    assert sim.command_log[-1][1:] == (0.0, 0.0)
    sim.command(5.0, 0.0)
    run(sim, 1.0)
    x0 = sim.true_pose.x
    run(sim, 1.0)
    assert sim.true_pose.x - x0 == pytest.approx(0.26, abs=1e-3)
    sim.command(0.0, 9.0)
    run(sim, 1.0)
    h0 = sim.true_pose.theta
    run(sim, 0.5)
    assert (sim.true_pose.theta - h0) % (2 * math.pi) == pytest.approx(0.91, abs=1e-3)


def test_motor_lag_reaches_63_percent_after_tau() -> None:
    drive = DifferentialDrive(SimDrive(motor_tau_s=0.5, wheel_noise=0.0), np.random.default_rng(0), (0, 0, 0))
    drive.command(0.1, 0.0)  # 0.2 m/s^2 initial slope, below the acceleration clip
    drive.step(0.5)
    assert drive.body_velocity[0] == pytest.approx(0.1 * (1 - math.exp(-1)), rel=0.01)
    drive.step(3.0)
    assert drive.body_velocity[0] == pytest.approx(0.1, rel=1e-3)


def test_acceleration_is_clipped_at_1_m_per_s2() -> None:
    drive = DifferentialDrive(SimDrive(motor_tau_s=0.0, wheel_noise=0.0), np.random.default_rng(0), (0, 0, 0))
    drive.command(0.26, 0.0)
    drive.step(0.1)
    assert drive.body_velocity[0] == pytest.approx(0.1, abs=1e-9)


def test_timed_quarter_turn_turns_90_degrees() -> None:
    sim = started(make_spec(drive=SimDrive(motor_tau_s=0.0, wheel_noise=0.0)))
    sim.command(0.0, 0.2)
    duration = (math.pi / 2) / 0.2
    run(sim, 7.85)
    sim.advance(duration - 7.85)
    sim.command(0.0, 0.0)
    run(sim, 0.5)
    assert math.degrees(sim.true_pose.theta) == pytest.approx(90.0, abs=0.5)
    assert sim.true_pose.x == pytest.approx(-0.5, abs=1e-9)
    assert sim.ground_truth().distance_travelled_m == pytest.approx(0.0, abs=1e-9)


def drive_a_curve(wheel_noise: float, seed: int = 3, *, heading: str = "wheels", gyro: SimGyro = SimGyro(),
                  slip: tuple[float, float] = (0.0, 0.0)) -> SimBackend:
    world = make_world()
    world.start_pose = (0.0, 0.0, 0.0)  # odometry frame == world frame
    faults = SimFaults(wheel_slips=[WheelSlip(at_s=0.0, duration_s=10.0, left=slip[0], right=slip[1])] if any(slip) else [])
    sim = started(make_spec(drive=SimDrive(wheel_noise=wheel_noise, gyro=gyro), faults=faults), seed=seed, world=world,
                  heading=heading)
    sim.command(0.2, 0.4)
    run(sim, 5.0)
    return sim


def test_odometry_equals_truth_without_slip() -> None:
    sim = drive_a_curve(0.0)
    odo, true = sim.odometry(), sim.true_pose
    assert (odo.x, odo.y, odo.theta) == pytest.approx((true.x, true.y, true.theta), abs=1e-12)
    assert odo.stamp == sim.now()
    assert sim.ground_truth().distance_travelled_m == pytest.approx(0.2 * (5.0 - 0.1), abs=0.015)  # 0.1 s lag


def test_the_gyros_heading_follows_the_turn_a_slip_makes_the_wheels_heading_does_not() -> None:
    slip = (-0.2, 0.3)  # 5 s of the right wheel turning faster than its encoder says: the robot turns more
    wheels, imu = drive_a_curve(0.0, slip=slip), drive_a_curve(0.0, heading="imu", slip=slip)
    turned = wheels.true_pose.theta
    assert turned == imu.true_pose.theta  # the same drive: only the heading's source differs
    assert abs(math.degrees(wheels.odometry().theta - turned)) > 30.0
    assert abs(math.degrees(imu.odometry().theta - turned)) < 3.0  # the run's scale error and offset
    perfect = drive_a_curve(0.0, heading="imu", slip=slip, gyro=SimGyro(bias=0.0, scale_error=0.0, noise_density=0.0))
    assert perfect.odometry().theta == pytest.approx(turned, abs=1e-12)


def test_the_gyro_drifts_by_its_offset_and_noise_and_the_seed_draws_them() -> None:
    """Standing still for 60 s: the heading wanders by the run's offset (sigma 0.05 deg/s) and the noise."""
    def drift(seed: int) -> float:
        sim = started(make_spec(drive=SimDrive(wheel_noise=0.0)), seed=seed, heading="imu")
        run(sim, 60.0, dt=0.5)
        assert sim.true_pose.theta == sim.world.start_pose[2]
        return math.degrees(sim.odometry().theta)

    drifts = [drift(seed) for seed in range(20)]
    assert drift(3) == drifts[3] and len(set(drifts)) == 20
    assert 0.5 < float(np.std(drifts)) < 6.0  # 60 s x 0.05 deg/s = 3 deg
    assert drift(3) == drifts[3]


def test_odometry_drifts_from_truth_with_slip() -> None:
    sim = drive_a_curve(0.05)
    odo, true = sim.odometry(), sim.true_pose
    assert math.hypot(odo.x - true.x, odo.y - true.y) > 0.005
    again = drive_a_curve(0.05)
    assert again.true_pose == true  # slip is seeded
    assert drive_a_curve(0.05, seed=4).true_pose != true


# ----------------------------------------------------------------------- camera


def test_same_seed_gives_identical_frames_and_another_seed_other_noise() -> None:
    def frames(seed: int) -> list[np.ndarray]:
        sim = started(seed=seed)
        sim.command(0.1, 0.1)
        out = []
        for _ in range(5):
            run(sim, 0.1)
            out.append(sim.latest_frame().image)  # type: ignore[union-attr]
        return out

    a, b, c = frames(7), frames(7), frames(8)
    for x, y, z in zip(a, b, c):
        np.testing.assert_array_equal(x, y)
        diff = x.astype(int) - z.astype(int)
        assert diff.std() > 2.0 and abs(diff.mean()) < 0.5  # same scene, independent noise


def test_noise_has_the_configured_sigma_and_zero_means_none() -> None:
    quiet = started(make_spec(noise_sigma=0.0)).latest_frame().image.astype(int)  # type: ignore[union-attr]
    noisy = started(make_spec(noise_sigma=3.0)).latest_frame().image.astype(int)  # type: ignore[union-attr]
    assert (noisy - quiet).std() == pytest.approx(3.0, rel=0.05)
    exactly_floor = (quiet == FLOOR).all(axis=-1).mean()
    assert exactly_floor > 0.8 and (noisy == FLOOR).all(axis=-1).mean() < 0.1


def test_noise_is_added_with_saturation() -> None:
    bank = NoiseBank(40, 50, 30.0, np.random.default_rng(0), frames=2, pad=4)
    image = np.random.default_rng(1).integers(0, 256, (40, 50, 3), dtype=np.uint8)
    image[:10] = 0
    image[10:20] = 255
    out = bank.add(image, key=5)
    expected = np.clip(image.astype(int) + bank.noise(5), 0, 255)
    np.testing.assert_array_equal(out, expected)
    assert bank.noise(5).std() == pytest.approx(30.0, rel=0.1)
    assert not np.array_equal(bank.noise(5), bank.noise(6))


def test_camera_dropout_freezes_the_stamp_then_resumes() -> None:
    faults = SimFaults(camera_dropouts=[CameraDropout(at_s=1.0, duration_s=0.5)])
    sim = started(make_spec(faults=faults))
    stamps = []
    for _ in range(40):
        sim.advance(0.05)
        stamps.append((sim.now(), sim.latest_frame().stamp))  # type: ignore[union-attr]
    during = [stamp for now, stamp in stamps if 1.0 <= now < 1.5]
    after = [stamp for now, stamp in stamps if now >= 1.55]
    assert during and max(during) < 1.0 and len(set(during)) == 1
    assert min(after) >= 1.5 and after[-1] == pytest.approx(2.0)
    assert all(now - stamp < 1 / 30 + 1e-9 for now, stamp in stamps if not 1.0 <= now < 1.55)


def test_clock_does_not_drift_and_frames_are_never_from_the_future() -> None:
    sim = started(make_spec(camera=SimCamera(width=64, height=48)))
    for _ in range(100):
        sim.advance(0.05)
        assert sim.latest_frame().stamp <= sim.now()  # type: ignore[union-attr]
    assert sim.now() == 5.0 and sim.latest_frame().stamp == 5.0  # type: ignore[union-attr]
    for _ in range(3000):
        sim.advance(1 / 30)
    assert sim.now() == 105.0 and sim.latest_frame().seq == 3150  # type: ignore[union-attr]


def test_frame_stamps_follow_the_camera_rate() -> None:
    sim = started(make_spec(camera=SimCamera(fps=10.0, width=64, height=48)))
    sim.advance(0.25)
    frame = sim.latest_frame()
    assert frame.stamp == pytest.approx(0.2) and frame.seq == 2  # type: ignore[union-attr]


# --------------------------------------------------------------------- lighting


def test_lighting_gain_half_halves_the_mean() -> None:
    bright = started(make_spec(noise_sigma=0.0)).latest_frame().image  # type: ignore[union-attr]
    dim = started(make_spec(noise_sigma=0.0, lighting=Lighting(gain=0.5))).latest_frame().image  # type: ignore[union-attr]
    assert dim.mean() == pytest.approx(bright.mean() / 2, abs=0.6)


def test_lighting_schedule_steps_ramps_and_keeps_the_cast() -> None:
    lighting = Lighting(
        gain=1.0,
        cast=[1.0, 1.0, 0.8],
        changes=[
            LightingStep(at_s=10.0, gain=0.5, cast=[1.2, 1.0, 1.0], ramp_s=0.0),
            LightingStep(at_s=20.0, gain=1.5, ramp_s=4.0),
        ],
    )
    sched = LightingSchedule(lighting)
    assert sched.multipliers(9.99) == pytest.approx((1.0, 1.0, 0.8))
    assert sched.multipliers(10.0) == pytest.approx((0.6, 0.5, 0.5))
    assert sched.multipliers(22.0) == pytest.approx((1.2, 1.0, 1.0))  # halfway from 0.5 to 1.5, cast kept
    assert sched.multipliers(100.0) == pytest.approx((1.8, 1.5, 1.5))


def test_lighting_is_the_same_while_ramping_and_when_steady() -> None:
    """The cached lit floor (steady light) and the per-frame table (changing light) agree."""
    ramp = Lighting(changes=[LightingStep(at_s=0.0, gain=0.6, cast=[1.0, 0.9, 1.1], ramp_s=0.5)])
    sim = started(make_spec(noise_sigma=0.0, lighting=ramp))
    ramping = []
    for _ in range(4):
        sim.advance(0.1)
        ramping.append(sim.latest_frame().image.mean())  # type: ignore[union-attr]
    assert ramping == sorted(ramping, reverse=True)
    run(sim, 1.0)
    steady = sim.latest_frame().image.astype(int)  # type: ignore[union-attr]
    reference = started(make_spec(noise_sigma=0.0)).latest_frame().image  # type: ignore[union-attr]
    expected = apply_lighting(reference, (0.6, 0.54, 0.66)).astype(int)
    assert np.abs(steady - expected).max() <= 1


# ----------------------------------------------------------------- ground truth


def test_ground_truth_names_the_office_under_the_camera() -> None:
    world = make_world()
    world.start_pose = (0.0, 0.0, 0.0)  # camera 0.13 m ahead: on the patch
    sim = started(world=world)
    truth = sim.ground_truth()
    assert truth.office_under_camera == 0
    assert sim.camera_floor_point() == pytest.approx((0.13, 0.0))
    frame = sim.latest_frame().image  # type: ignore[union-attr]
    assert np.abs(frame[200:280, :200].mean(axis=(0, 1)) - BLUE).max() < 2
    sim.command(0.2, 0.0)
    run(sim, 1.5)
    assert sim.ground_truth().office_under_camera is None


def test_coarse_warp_and_upsampling_matches_a_full_resolution_warp() -> None:
    """The speed-up (warp at 1/4 size, upsample) shows the same image as a full-size warp."""
    sim = started(make_spec(noise_sigma=0.0), world=make_world(mpp=0.004))
    renderer = sim._renderer
    assert renderer.scale > 1  # the default down-looking camera magnifies the floor
    run(sim, 1.0)
    coarse = np.array(sim.latest_frame().image, dtype=int)
    renderer.scale = 1
    pose = sim._capture.pose
    full = np.array(renderer.render(pose, (1.0, 1.0, 1.0), None, 0), dtype=int)
    assert np.abs(coarse - full).mean() < 1.0
    assert np.abs(coarse - full).max() < 40


def test_the_simulated_heading_is_the_robots_own_source() -> None:
    """robot.heading where the backend table gives the robot an IMU; the wheels on bare XM430s (dynamixel)."""
    from hal.config import RobotSpec
    from hal.sim.backend import odometry_heading

    assert [odometry_heading(RobotSpec(backend=b)) for b in ("sim", "turtlebot", "dynamixel")] == ["imu", "imu", "wheels"]
    assert odometry_heading(RobotSpec(backend="turtlebot", heading="wheels")) == "wheels"
