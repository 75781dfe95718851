"""Settings of the simulator: world, palette, light, camera, drive, faults.

The mission file's ``sim`` section; composed by missions/schema.py.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag

from hal.config import CameraDevice

Channel = Annotated[float, Field(ge=0.0, le=255.0)]
RGB = Annotated[list[Channel], Field(min_length=3, max_length=3, description="[R, G, B], 0-255")]
Positive = Annotated[float, Field(gt=0.0)]
Cast = Annotated[
    list[Annotated[float, Field(gt=0.0, le=4.0)]],
    Field(min_length=3, max_length=3, description="[R, G, B] multipliers, 1 = neutral"),
]
NonNegative = Annotated[float, Field(ge=0.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class GeneratedWorld(Strict):
    kind: Literal["generated"] = Field("generated", description="A rounded-rectangle tape loop built from the map.")
    width_m: Annotated[float, Field(gt=0.5, le=50.0)] = Field(5.0, description="Loop width (tape centreline).")
    height_m: Annotated[float, Field(gt=0.5, le=50.0)] = Field(3.0, description="Loop height (tape centreline).")
    corner_radius_m: Annotated[float, Field(gt=0.05, le=10.0)] = Field(0.6, description="Radius of the curves.")
    line_width_m: Annotated[float, Field(gt=0.005, le=0.2)] = Field(0.05, description="Tape width.")
    patch_length_m: Annotated[float, Field(gt=0.05, le=2.0)] = Field(0.4, description="Patch size along the line.")
    patch_width_m: Annotated[float, Field(gt=0.05, le=2.0)] = Field(0.5, description="Patch size across the line.")
    margin_m: NonNegative = Field(0.6, description="Floor around the loop.")
    resolution_m: Annotated[float, Field(gt=0.0005, le=0.05)] = Field(0.004, description="Floor image metres per pixel.")


class StartPose(Strict):
    x_m: float = Field(description="Metres right of the image centre.")
    y_m: float = Field(description="Metres above the image centre.")
    heading_deg: float = Field(description="Heading, 0 along +x, counter-clockwise positive.")


class ImageWorld(Strict):
    kind: Literal["image"] = Field("image", description="A world read from a top-down floor image.")
    image: str = Field(description="Floor image path, relative to the mission file.")
    size_m: Annotated[list[Positive], Field(min_length=2, max_length=2)] = Field(
        description="[width, height] of the image in metres."
    )
    start: StartPose = Field(description="Where the robot starts (origin at the image centre, y up).")


class GazeboWorld(Strict):
    kind: Literal["gazebo"] = Field("gazebo", description="The textured ground plane of a Gazebo model (a course floor).")
    gazebo_model: str = Field(
        description="Gazebo model folder (model.config, model.sdf, materials/) or its .sdf file, relative to the "
        "mission file. The first <plane> visual with a texture gives the floor: its <size> in metres and its "
        "material's texture (an OGRE material script's `texture`, or a PBR albedo_map), stretched over the plane."
    )
    start: StartPose = Field(description="Where the robot starts (origin at the plane's centre, y up = the texture's top).")


def _world_kind(value: Any) -> str:
    if isinstance(value, dict):
        implied = "gazebo" if "gazebo_model" in value else "image" if "image" in value else "generated"
        return str(value.get("kind") or implied)
    return str(getattr(value, "kind", "generated"))


WorldSpec = Annotated[
    Union[
        Annotated[GeneratedWorld, Tag("generated")],
        Annotated[ImageWorld, Tag("image")],
        Annotated[GazeboWorld, Tag("gazebo")],
    ],
    Discriminator(_world_kind),
]


LightingPreset = Literal["neutral", "sunny", "cloudy", "night", "fluorescent"]
PRESET_HELP = (
    "A named room light (neutral: the light the palette describes; sunny: bright with glare; cloudy: dim "
    "and bluish; night: dim, warm lamps, long exposure; fluorescent: greenish with 100 Hz flicker)"
)


class LightingStep(Strict):
    at_s: NonNegative = Field(description="Simulated time of the change.")
    preset: LightingPreset | None = Field(
        None, description=f"{PRESET_HELP} to switch to; gain and cast then scale it (unset: keep the current one)."
    )
    gain: Positive = Field(1.0, description="Overall brightness gain from then on (times the preset's).")
    cast: Cast | None = Field(None, description="Per-channel colour cast multipliers from then on (None = keep).")
    ramp_s: NonNegative = Field(0.0, description="Blend to the new lighting over this many seconds (0 = a step).")


class Lighting(Strict):
    preset: LightingPreset | None = Field(
        None, description=f"{PRESET_HELP} at the start; gain and cast scale it (unset: neutral, no blur)."
    )
    gain: Positive = Field(1.0, description="Overall brightness gain at the start.")
    cast: Cast = Field([1.0, 1.0, 1.0], description="Per-channel colour cast multipliers at the start.")
    changes: list[LightingStep] = Field([], description="Lighting changes over time.")


#: SimCamera fields that describe the camera itself: a mission declares them once, under
#: ``robot.camera`` (missions/checks.py refuses them here); set in code they override it.
CAMERA_GEOMETRY = ("x_m", "z_m", "pitch_deg", "width", "height", "hfov_deg", "fps")


class SimCamera(Strict):
    """What the simulator adds to the robot's camera: lens fall-off (noise and blur: ``sim.noise_sigma``,
    ``sim.edge_blur_m``, ``sim.lighting``). The optics and mount are ``robot.camera``'s; the geometry
    fields here are None (taken from it) in a mission, and set only by code that renders without one."""

    x_m: float | None = Field(None, description="Not in a mission file: robot.camera.mount.x_m.")
    z_m: Positive | None = Field(None, description="Not in a mission file: robot.camera.mount.z_m.")
    pitch_deg: Annotated[float, Field(gt=10.0, le=90.0)] | None = Field(
        None, description="Not in a mission file: robot.camera.mount.pitch_deg.")
    width: Annotated[int, Field(ge=16, le=4096)] | None = Field(None, description="Not in a mission file: robot.camera.width.")
    height: Annotated[int, Field(ge=16, le=4096)] | None = Field(None, description="Not in a mission file: robot.camera.height.")
    hfov_deg: Annotated[float, Field(gt=5.0, lt=170.0)] | None = Field(
        None, description="Not in a mission file: robot.camera.hfov_deg.")
    fps: Annotated[float, Field(gt=0.0, le=240.0)] | None = Field(None, description="Not in a mission file: robot.camera.fps.")
    vignetting: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        0.0, description="Share of the brightness lost in the image corners (lens fall-off; 0 = none)."
    )

    def resolved(self, device: CameraDevice | None = None) -> "SimCamera":
        """Every geometry field set: those left None taken from ``device`` (default: robot.camera's default)."""
        device = device if device is not None else CameraDevice()
        mount = device.mount
        base = {"x_m": mount.x_m, "z_m": mount.z_m, "pitch_deg": mount.pitch_deg, "width": device.width,
                "height": device.height, "hfov_deg": device.hfov_deg, "fps": float(device.fps)}
        missing = {k: v for k, v in base.items() if getattr(self, k) is None}
        return self.model_copy(update=missing) if missing else self


class SimGyro(Strict):
    """The OpenCR's yaw-rate gyro (an MPU-9250), whose integral is the odometry heading with ``robot.heading: imu``.

    The defaults are the datasheet's: a rate noise density of 0.01 deg/s/sqrt(Hz) and a sensitivity
    tolerance of +-3% (taken as 2 sigma); the zero-rate offset left after the firmware's calibration at
    start-up is a guess on the pessimistic side (0.05 deg/s, 3 degrees a minute).
    """

    bias: NonNegative = Field(0.05, description="Sigma of the run's constant zero-rate offset, deg/s.")
    scale_error: Annotated[float, Field(ge=0.0, le=0.2)] = Field(
        0.015, description="Sigma of the run's relative sensitivity error (0.015: 1.5%).")
    noise_density: NonNegative = Field(0.01, description="White rate noise, deg/s per sqrt(Hz).")


class SimDrive(Strict):
    max_linear: Positive = Field(0.26, description="Waffle Pi top speed, m/s.")
    max_angular: Positive = Field(1.82, description="Waffle Pi top turn rate, rad/s.")
    motor_tau_s: NonNegative = Field(0.1, description="First-order motor lag time constant.")
    wheel_noise: NonNegative = Field(0.02, description="Relative speed noise of the wheels (slip).")
    gyro: SimGyro = Field(SimGyro(), description="The IMU's gyro: the odometry heading when robot.heading is imu "
                          "(the TurtleBot3's default; a wheel slip turns the robot and the gyro sees it).")


class CameraDropout(Strict):
    at_s: NonNegative = Field(description="Simulated time the camera stops delivering frames.")
    duration_s: Positive = Field(description="How long no frames arrive.")


class FrozenFrames(Strict):
    at_s: NonNegative = Field(description="Simulated time the camera starts repeating its last image.")
    duration_s: Positive = Field(description="How long frames keep coming (new stamps) with that same image.")


class CorruptedFrames(Strict):
    at_s: NonNegative = Field(description="Simulated time corrupted frames start.")
    duration_s: Positive = Field(description="How long every frame is corrupted.")
    rows: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.5, description="Share of each frame's rows, in one band at a random place, replaced by random bytes."
    )


class LightingFault(Strict):
    at_s: NonNegative = Field(description="Simulated time of the sudden change (a light switched off, the sun out).")
    duration_s: Positive | None = Field(None, description="How long it lasts (unset: to the end).")
    gain: Annotated[float, Field(gt=0.0, le=4.0)] = Field(1.0, description="Brightness multiplier on top of `sim.lighting`.")
    cast: Cast = Field([1.0, 1.0, 1.0], description="Per-channel multipliers on top of `sim.lighting`.")


class MissedPatch(Strict):
    office: Annotated[int, Field(ge=0)] = Field(description="Office index whose patch the camera does not see.")
    passes: list[Annotated[int, Field(ge=1)]] = Field(
        [1], min_length=1, description="On which passes over it (1 = the first time the robot gets there)."
    )


class FalsePatch(Strict):
    after_office: Annotated[int, Field(ge=0)] = Field(description="The stain lies between this office and the next.")
    at: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(0.5, description="Where between them, 0..1 along the tape.")
    colour: str = Field(description="Palette colour of the stain (e.g. a map colour: it reads as a patch).")
    length_m: Annotated[float, Field(gt=0.01, le=1.0)] = Field(0.25, description="Stain size along the tape.")
    width_m: Annotated[float, Field(gt=0.01, le=1.0)] = Field(0.35, description="Stain size across the tape.")


class Kidnap(Strict):
    at_s: NonNegative = Field(description="Simulated time the robot is lifted and put down elsewhere.")
    to_office: Annotated[int, Field(ge=0)] = Field(description="It is put down on the tape before this office.")
    before_m: Annotated[float, Field(gt=0.0, le=5.0)] = Field(
        0.5, description="How far before that office's patch centre, along the tape, heading along it."
    )
    lift_s: NonNegative = Field(
        1.5, description="How long it is in the air: the wheels spin freely (odometry counts, the robot stays put) "
        "and the IMU feels the tilt and the lift. 0: an instant teleport that no sensor notices."
    )
    tilt_deg: Annotated[float, Field(ge=0.0, le=90.0)] = Field(15.0, description="Body tilt while in the air.")


class WheelSlip(Strict):
    at_s: NonNegative = Field(description="Simulated time the burst starts (a wet or dusty stretch of floor).")
    duration_s: Positive = Field(description="How long it lasts.")
    left: Annotated[float, Field(ge=-1.0, le=1.0)] = Field(
        0.0, description="Extra relative slip of the left wheel (-0.5: it moves the robot half as far as it turns)."
    )
    right: Annotated[float, Field(ge=-1.0, le=1.0)] = Field(0.0, description="Extra relative slip of the right wheel.")


class LineGap(Strict):
    after_office: Annotated[int, Field(ge=0)] = Field(description="The gap lies between this office and the next.")
    at: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(0.5, description="Where between them, 0..1 along the tape.")
    length_m: Annotated[float, Field(gt=0.0, le=5.0)] = Field(description="Length of tape missing.")


class SimFaults(Strict):
    """Faults the simulator injects; each one has a test in tests/test_faults.py."""

    camera_dropouts: list[CameraDropout] = Field([], description="Periods with no camera frames.")
    frozen_frames: list[FrozenFrames] = Field([], description="Periods where the camera repeats one image.")
    corrupted_frames: list[CorruptedFrames] = Field([], description="Periods of frames with random-byte rows.")
    lighting_steps: list[LightingFault] = Field([], description="Sudden lighting changes on top of `sim.lighting`.")
    missed_patches: list[MissedPatch] = Field([], description="Patches the camera does not see on some passes.")
    false_patches: list[FalsePatch] = Field([], description="Stains on the floor that look like patches.")
    kidnaps: list[Kidnap] = Field([], description="The robot lifted and put down elsewhere on the tape.")
    wheel_slips: list[WheelSlip] = Field([], description="Bursts of wheel slip the encoders do not see.")
    line_gaps: list[LineGap] = Field([], description="Stretches where the tape is missing.")


Range = Annotated[list[float], Field(min_length=2, max_length=2, description="[low, high], drawn uniformly")]


class RandomTexture(Strict):
    """Floor texture a random lab paints over its floor image (hal/sim/randomize.py)."""

    speckle: Range = Field([0.0, 5.0], description="Per-floor-pixel grain, grey levels (sigma).")
    seam_spacing_m: Range = Field([0.3, 1.0], description="Tile or sheet seams: a grid this many metres apart.")
    seam_darkness: Range = Field([0.0, 20.0], description="Grey levels a seam (3 mm wide) is darker than the floor.")
    scuffs: Range = Field([0.0, 12.0], description="How many scuff marks (dark streaks 1-3 cm wide, 5-30 cm long).")
    scuff_darkness: Range = Field([3.0, 12.0], description="Grey levels a scuff is darker than the floor.")
    glare_spots: Range = Field([0.0, 4.0], description="How many glare spots (soft bright discs, radius 5-15 cm).")
    glare_brightness: Range = Field([5.0, 25.0], description="Grey levels a glare spot's centre is brighter.")


class MountTolerance(Strict):
    """How far the camera's true mount is from the one declared in robot.camera (uniform, plus or minus)."""

    x_m: NonNegative = Field(0.005, description="Ahead of the axle, metres.")
    z_m: NonNegative = Field(0.005, description="Height, metres.")
    pitch_deg: NonNegative = Field(2.0, description="Tilt, degrees.")
    hfov_deg: NonNegative = Field(1.0, description="Field of view, degrees (lens and scaling tolerance).")


class Randomize(Strict):
    """A random lab drawn from this envelope by ``seed`` (hal/sim/randomize.py documents every draw).

    It replaces the palette (floor, tape and every patch colour), the tape width, the patch size,
    the lens noise and vignetting; it declares a lens preset and tilt for robot.camera and renders
    the true camera within the mount tolerance of it; it adds exposure drift and paints floor
    texture. The same seed always draws the same lab."""

    seed: Annotated[int, Field(ge=0)] = Field(description="Which lab: the same seed draws the same lab.")
    floor_grey: Range = Field([140.0, 200.0], description="The floor's mean grey level.")
    floor_tint: Range = Field([0.0, 14.0], description="The floor's colourfulness (RGB units of chroma): 0 = grey.")
    floor_hue_deg: Range = Field([20.0, 70.0], description="The floor tint's hue (20-70: beige to warm grey).")
    tape_width_m: Range = Field([0.015, 0.05], description="Tape width.")
    tape_darkness: Range = Field([70.0, 150.0], description="Grey levels the tape is darker than the floor (at least to 30).")
    patch_distance: Range = Field([10.0, 60.0], description="RGB distance of each patch colour from the floor.")
    patch_lightness: Range = Field([-30.0, 30.0], description="Grey levels a patch is brighter (+) or darker (-) than the floor.")
    patch_chroma: Range = Field([8.0, 45.0], description="A patch's colourfulness relative to the floor (RGB units).")
    hue_shift_deg: Annotated[float, Field(ge=0.0, le=180.0)] = Field(
        30.0, description="A patch's hue moves up to this far from its name's hue (white balance).")
    min_patch_separation: NonNegative = Field(18.0, description="Least RGB distance between two patch colours.")
    patch_length_m: Range = Field([0.3, 0.5], description="Generated worlds: patch size along the tape.")
    patch_width_m: Range = Field([0.4, 0.6], description="Generated worlds: patch size across the tape.")
    lens_presets: list[Literal["picam-v2", "course-sim"]] = Field(
        ["picam-v2", "course-sim"], min_length=1, description="robot.camera.preset, drawn from these.")
    pitch_deg: Range = Field([60.0, 90.0], description="robot.camera.mount.pitch_deg (declared), drawn in this range.")
    mount_tolerance: MountTolerance = Field(MountTolerance(), description="True camera minus the declared one.")
    exposure_drift: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        0.1, description="Auto-exposure wander: brightness moves up to this share either way, over 20-120 s.")
    vignetting: Range = Field([0.0, 0.3], description="sim.camera.vignetting.")
    noise_sigma: Range = Field([2.0, 4.0], description="sim.noise_sigma.")
    texture: RandomTexture = Field(RandomTexture(), description="Floor texture.")


class SimSpec(Strict):
    world: WorldSpec = Field(GeneratedWorld(), description="The simulated floor.")
    palette: dict[str, RGB] = Field(
        description="RGB of the floor, the line and each patch colour as the camera sees them."
    )
    lighting: Lighting = Field(Lighting(), description="Overall gain and colour cast over time.")
    noise_sigma: NonNegative = Field(3.0, description="Per-pixel Gaussian noise, grey levels.")
    edge_blur_m: NonNegative = Field(0.01, description="Colour mixing width at patch and tape edges.")
    start_offset_m: NonNegative = Field(0.3, description="Generated worlds: start this far before the first office.")
    start_facing: Literal["along", "against"] = Field(
        "along", description="Put the robot down facing along the map's driving order, or against it (a mistake "
        "to rehearse: with localization.direction the robot turns round once the colours say so). Generated worlds "
        "mirror the start: start_offset_m past office start_before - 1, the first office it then meets; drawn "
        "worlds turn the robot round where their start is."
    )
    camera: SimCamera = Field(SimCamera(), description="Simulated lens effects (the camera itself: robot.camera).")
    drive: SimDrive = Field(SimDrive(), description="Drive limits and imperfections.")
    faults: SimFaults = Field(SimFaults(), description="Injected faults.")
    randomize: Randomize | None = Field(
        None, description="Draw a random lab from an envelope (palette, tape, patches, camera, light, texture); "
        "see hal/sim/randomize.py: the world builder and the backend draw it, a mission's robot.camera declares "
        "its lens).")
