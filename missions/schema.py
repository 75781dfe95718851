"""The mission file format, as pydantic models.

Every model forbids unknown keys, so a typo is an error rather than a silently ignored
setting. Cross-field checks (targets on the map, colours known, tables normalised) live in
:mod:`missions.checks` so that their errors can point at the offending YAML node.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag

Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Channel = Annotated[float, Field(ge=0.0, le=255.0)]
RGB = Annotated[list[Channel], Field(min_length=3, max_length=3, description="[R, G, B], 0-255")]
Range = Annotated[list[Channel], Field(min_length=2, max_length=2, description="[low, high], inclusive")]
Positive = Annotated[float, Field(gt=0.0)]
Cast = Annotated[
    list[Annotated[float, Field(gt=0.0, le=4.0)]],
    Field(min_length=3, max_length=3, description="[R, G, B] multipliers, 1 = neutral"),
]
NonNegative = Annotated[float, Field(ge=0.0)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------------- map


class Office(Strict):
    colour: str = Field(description="Colour name of the office patch (a key of `colours.classes`).")
    label: str | None = Field(None, description="Optional label, e.g. the office number on the door.")


class MapSpec(Strict):
    offices: list[str | Office] = Field(
        min_length=2,
        description="The offices in driving order: a colour name, or {colour, label}.",
    )
    start_before: int | str = Field(0, description="Office (index or label) the robot reaches first.")


# ------------------------------------------------------------------------ colours


class Box(Strict):
    r: Range = Field(description="Accepted red range [low, high], inclusive.")
    g: Range = Field(description="Accepted green range [low, high], inclusive.")
    b: Range = Field(description="Accepted blue range [low, high], inclusive.")


class ThresholdColours(Strict):
    """The report's Table 1: RGB boxes tried in the order listed; first match wins."""

    method: Literal["thresholds"] = Field(description="RGB box thresholds, first match in listed order.")
    classes: dict[str, Box] = Field(min_length=1, description="Colour name -> RGB box.")


class Reference(Strict):
    rgb: RGB = Field(description="Mean RGB of this class as the camera sees it under calibration light.")


class NearestColours(Strict):
    """Nearest reference colour after normalising by the floor colour seen at the time."""

    method: Literal["nearest"] = Field(description="Nearest reference colour with a reject distance.")
    floor: RGB = Field(description="Floor colour as the camera sees it when the references were taken.")
    line: RGB = Field(description="Line (tape) colour as the camera sees it.")
    classes: dict[str, Reference] = Field(min_length=1, description="Colour name -> reference colour.")
    max_distance: Positive = Field(
        40.0, description="Readings farther than this (RGB units, after normalisation) from every class are 'nothing'."
    )
    margin: NonNegative = Field(
        0.0,
        description="The nearest class must be closer than the second by this much, else 'nothing' "
        "(stops a reading that straddles two colours from becoming a confident wrong colour).",
    )
    track_floor: bool = Field(
        True, description="Follow slow lighting drift by tracking the floor colour between patches."
    )
    floor_tracking_rate: Probability = Field(0.05, description="EMA rate of the floor tracker per reading.")


ColourSpec = Annotated[Union[ThresholdColours, NearestColours], Field(discriminator="method")]


# ------------------------------------------------------------------- perception


class Band(Strict):
    rows: Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=2, max_length=2)] = Field(
        description="[top, bottom] of the band as fractions of the image height (0 = top)."
    )


class LineDetector(Strict):
    method: Literal["column", "robust"] = Field(
        "robust",
        description="'column': the report's darkest column of the band mean (integer pixel); "
        "'robust': sub-pixel centroid of dark, unsaturated pixels with lost-line detection.",
    )
    band: Band = Field(Band(rows=[0.85, 1.0]), description="Image rows used to find the line.")
    smoothing_px: Annotated[int, Field(ge=1, le=101)] = Field(10, description="Moving-average width over columns.")
    min_contrast: NonNegative = Field(
        25.0, description="'robust': the line must be this much darker (grey levels) than the floor, else lost."
    )
    max_chroma: NonNegative = Field(
        45.0, description="'robust': pixels more saturated than this (max-min RGB) are patch, never line."
    )


class ColourReading(Strict):
    band: Band = Field(Band(rows=[0.4, 0.6]), description="Image rows averaged for the colour reading.")


class Perception(Strict):
    line: LineDetector = Field(LineDetector(), description="How the line position is found.")
    colour: ColourReading = Field(ColourReading(), description="Where the patch colour is read.")


# ----------------------------------------------------------------- localization


class StateModel(Strict):
    offsets: list[int] = Field(
        [-1, 0, 1], min_length=1, description="Office displacements d in p(x_k+1 = x_k + d | u)."
    )
    forward: list[Probability] = Field(description="p(d | u=+1) for each offset (driving forward).")
    stay: list[Probability] = Field(description="p(d | u=0) for each offset.")
    backward: list[Probability] = Field(description="p(d | u=-1) for each offset.")


class Localization(Strict):
    state_model: StateModel = Field(description="p(x_k+1 | x_k, u) for u in {-1, 0, +1}.")
    measurement_model: dict[str, dict[str, Probability]] = Field(
        description="p(z | x): for each true colour x, the probability of each reading z "
        "(every colour and 'nothing'); each row sums to 1."
    )
    control: Literal["forward", "stay", "backward"] = Field(
        "forward", description="The input u applied at each patch (the robot drives forward)."
    )
    prior: Literal["uniform", "start"] = Field(
        "uniform", description="Initial belief: uniform, or concentrated on `map.start_before`."
    )
    start_confidence: Probability = Field(0.5, description="With prior 'start': belief mass on the start office.")
    deliver_confidence: Probability = Field(0.5, description="Deliver only when the best office has at least this belief.")
    min_updates: Annotated[int, Field(ge=0)] = Field(0, description="Deliver only after this many patch readings.")
    uniform_mix: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        0.0, description="Mix this much uniform belief in after each update, so a wrong belief can recover."
    )


# --------------------------------------------------------------------- motion


class Controller(Strict):
    kind: Literal["p", "pd", "pid"] = Field("p", description="Line controller type.")
    kp: NonNegative = Field(description="rad/s per pixel of line error.")
    ki: NonNegative = Field(0.0, description="rad/s per pixel-second.")
    kd: NonNegative = Field(0.0, description="rad/s per pixel/second.")
    max_angular: Positive = Field(1.0, description="Clamp on the controller's angular command, rad/s.")


class LostLine(Strict):
    speed: NonNegative = Field(0.02, description="Speed while the line is lost (straight ahead), m/s.")
    timeout_s: Positive = Field(3.0, description="Give up (mission fails, robot stopped) after this long lost.")


class LineFollowing(Strict):
    controller: Controller
    cruise_speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(description="Forward speed, m/s.")
    setpoint_px: NonNegative = Field(320.0, description="Image column where the line should be.")
    slow_down: NonNegative = Field(
        0.0, description="Reduce speed by this fraction at full-scale error (0 = constant speed)."
    )
    lost_line: LostLine = Field(LostLine(), description="What to do when the line is not seen.")


class PatchDetection(Strict):
    enter_frames: Annotated[int, Field(ge=1, le=30)] = Field(
        1, description="Consecutive colour readings needed before a patch counts as found."
    )
    clear_frames: Annotated[int, Field(ge=1, le=60)] = Field(
        1, description="Consecutive 'nothing' readings that end a patch."
    )


class DoubleCheck(Strict):
    speed: NonNegative = Field(description="Creep speed before the second reading, m/s.")
    duration_s: NonNegative = Field(description="How long to creep before the second reading.")
    readings: Annotated[int, Field(ge=1, le=30)] = Field(
        1, description="Frames read at the second reading (majority vote)."
    )


class Crossing(Strict):
    mode: Literal["timed", "until_clear"] = Field(
        description="'timed': drive straight for duration_s; 'until_clear': drive straight until the patch ends."
    )
    speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(description="Speed across the patch, m/s.")
    duration_s: Positive = Field(9.0, description="'timed': how long to drive.")
    max_distance_m: Positive = Field(1.5, description="'until_clear': fail if the patch has not ended after this far.")
    hold_heading: bool = Field(False, description="Hold the heading from odometry while crossing.")


class Delivery(Strict):
    approach_speed: NonNegative = Field(0.0, description="Speed before the turn, m/s.")
    approach_s: NonNegative = Field(0.0, description="How long to drive before the turn.")
    turn_deg: Annotated[float, Field(gt=0.0, le=180.0)] = Field(90.0, description="Left turn angle.")
    angular_speed: Annotated[float, Field(gt=0.0, le=1.82)] = Field(description="Turn rate, rad/s.")
    turn_control: Literal["timed", "odometry"] = Field(
        "timed", description="'timed': angle/rate seconds; 'odometry': until the odometry heading is reached."
    )
    pause_s: NonNegative = Field(1.0, description="Pause facing the office.")
    depart_speed: NonNegative = Field(0.0, description="Speed after turning back, m/s.")
    depart_s: NonNegative = Field(0.0, description="How long to drive after turning back.")


class StopWhen(Strict):
    all_delivered: bool = Field(True, description="Finish when every target has been delivered.")
    laps: Positive | None = Field(None, description="Finish after this many laps (offices visited / map size).")
    time_s: Positive | None = Field(None, description="Finish after this many seconds.")


class Safety(Strict):
    stale_frame_s: Positive = Field(0.5, description="Stop the robot when the newest frame is older than this.")


class Runner(Strict):
    tick_hz: Annotated[float, Field(gt=0.0, le=200.0)] = Field(20.0, description="Tree ticks per second.")


# ---------------------------------------------------------------------- robot


class CameraDevice(Strict):
    source: int | str = Field(0, description="Device index, /dev/videoN, GStreamer pipeline, or video file.")
    width: Annotated[int, Field(ge=16, le=4096)] = 640
    height: Annotated[int, Field(ge=16, le=4096)] = 480
    fps: Positive = 30.0


class RobotSpec(Strict):
    backend: Literal["sim", "turtlebot", "dynamixel"] = Field(
        "sim", description="Which backend runs the mission; `--sim` on the command line forces 'sim'."
    )
    port: str = Field("/dev/ttyACM0", description="Serial port of the OpenCR (or U2D2).")
    baudrate: Annotated[int, Field(ge=9600)] = 1_000_000
    camera: CameraDevice = Field(CameraDevice(), description="The robot's camera.")


# ------------------------------------------------------------------------ sim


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


def _world_kind(value: Any) -> str:
    if isinstance(value, dict):
        return str(value.get("kind") or ("image" if "image" in value else "generated"))
    return str(getattr(value, "kind", "generated"))


WorldSpec = Annotated[
    Union[Annotated[GeneratedWorld, Tag("generated")], Annotated[ImageWorld, Tag("image")]],
    Discriminator(_world_kind),
]


class LightingStep(Strict):
    at_s: NonNegative = Field(description="Simulated time of the change.")
    gain: Positive = Field(1.0, description="Overall brightness gain from then on.")
    cast: Cast | None = Field(None, description="Per-channel colour cast multipliers from then on (None = keep).")
    ramp_s: NonNegative = Field(0.0, description="Blend to the new lighting over this many seconds (0 = a step).")


class Lighting(Strict):
    gain: Positive = Field(1.0, description="Overall brightness gain at the start.")
    cast: Cast = Field([1.0, 1.0, 1.0], description="Per-channel colour cast multipliers at the start.")
    changes: list[LightingStep] = Field([], description="Lighting changes over time.")


class SimCamera(Strict):
    x_m: float = Field(0.13, description="Camera ahead of the wheel axle.")
    z_m: Positive = Field(0.09, description="Camera height above the floor.")
    pitch_deg: Annotated[float, Field(gt=10.0, le=90.0)] = Field(90.0, description="Tilt below horizontal (90 = straight down).")
    width: Annotated[int, Field(ge=16, le=4096)] = 640
    height: Annotated[int, Field(ge=16, le=4096)] = 480
    hfov_deg: Annotated[float, Field(gt=5.0, lt=170.0)] = Field(86.0, description="Horizontal field of view.")
    fps: Annotated[float, Field(gt=0.0, le=240.0)] = Field(30.0, description="Frame rate.")


class SimDrive(Strict):
    max_linear: Positive = Field(0.26, description="Waffle Pi top speed, m/s.")
    max_angular: Positive = Field(1.82, description="Waffle Pi top turn rate, rad/s.")
    motor_tau_s: NonNegative = Field(0.1, description="First-order motor lag time constant.")
    wheel_noise: NonNegative = Field(0.02, description="Relative speed noise of the wheels (slip).")


class CameraDropout(Strict):
    at_s: NonNegative = Field(description="Simulated time the camera stops delivering frames.")
    duration_s: Positive = Field(description="How long no frames arrive.")


class SimFaults(Strict):
    camera_dropouts: list[CameraDropout] = Field([], description="Periods with no camera frames.")


class SimSpec(Strict):
    world: WorldSpec = Field(GeneratedWorld(), description="The simulated floor.")
    palette: dict[str, RGB] = Field(
        description="RGB of the floor, the line and each patch colour as the camera sees them."
    )
    lighting: Lighting = Field(Lighting(), description="Overall gain and colour cast over time.")
    noise_sigma: NonNegative = Field(3.0, description="Per-pixel Gaussian noise, grey levels.")
    edge_blur_m: NonNegative = Field(0.01, description="Colour mixing width at patch and tape edges.")
    start_offset_m: NonNegative = Field(0.3, description="Generated worlds: start this far before the first office.")
    camera: SimCamera = Field(SimCamera(), description="Camera mount and optics.")
    drive: SimDrive = Field(SimDrive(), description="Drive limits and imperfections.")
    faults: SimFaults = Field(SimFaults(), description="Injected faults.")


# -------------------------------------------------------------------- mission


class Mission(Strict):
    name: str = Field(description="Human name of the mission.")
    description: str = Field("", description="Free text.")
    map: MapSpec = Field(description="The topological map.")
    targets: list[int | str] = Field(min_length=1, description="Offices to deliver to (index or label).")
    colours: ColourSpec = Field(description="How patch colours are recognised.")
    perception: Perception = Field(Perception(), description="Where in the image the line and colour are read.")
    localization: Localization
    line_following: LineFollowing
    patch_detection: PatchDetection = Field(PatchDetection(), description="Debouncing of patch entry and exit.")
    double_check: DoubleCheck
    crossing: Crossing
    delivery: Delivery
    stop_when: StopWhen = Field(StopWhen(), description="When the mission is finished.")
    safety: Safety = Field(Safety(), description="Guards.")
    runner: Runner = Field(Runner(), description="Tick rate.")
    robot: RobotSpec = Field(RobotSpec(), description="Which robot and its devices.")
    sim: SimSpec = Field(description="The simulated world (used with --sim or robot.backend: sim).")
