"""The mission file format, as pydantic models.

Every model forbids unknown keys, so a typo is an error rather than a silently ignored
setting. Cross-field checks (targets on the map, colours known, tables normalised) live in
:mod:`missions.checks` so that their errors can point at the offending YAML node.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, PrivateAttr, Tag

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


class CalibratedColours(Strict):
    """Per-colour models learned by `mission calibrate`, in a space normalised by floor and tape.

    The loader reads the calibration file and attaches it (``model``); its colours are the
    classes. See perception/calibrated.py for the decision rule.
    """

    method: Literal["calibrated"] = Field(description="Calibrated per-colour models with a reject decision.")
    file: str = Field(description="Calibration file written by `mission calibrate`, relative to the mission file.")
    track_floor: bool = Field(
        True, description="Follow lighting drift by tracking the floor and tape colours between patches."
    )
    floor_tracking_rate: Probability = Field(
        0.05, description="EMA rate of the floor and tape trackers per reading (a light step is followed faster)."
    )
    reject_distance: Positive | None = Field(
        None, description="Override the calibration's reject gate (standard deviations from the nearest colour)."
    )
    margin: NonNegative | None = Field(
        None, description="Override the calibration's margin (standard deviations the best colour must win by)."
    )
    _model: Any = PrivateAttr(None)
    _path: str = PrivateAttr("")

    @property
    def model(self) -> Any:
        """The loaded calibration (a perception.calibrated.ColourModel), or None before loading."""
        return self._model

    @property
    def calibration_path(self) -> str:
        return self._path

    @property
    def classes(self) -> dict[str, Any]:
        """The calibrated colours (empty until the loader has attached the calibration)."""
        return dict(self._model.classes) if self._model is not None else {}


ColourSpec = Annotated[Union[ThresholdColours, NearestColours, CalibratedColours], Field(discriminator="method")]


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
    white_balance: bool = Field(
        True, description="'robust': where no line shows, look again with the band's colours balanced on "
        "its floor (a colour cast makes the grey floor look saturated). Frames showing the line are unchanged."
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


class Mismatch(Strict):
    """Notice when readings contradict the belief (the robot was moved, or the belief is wrong).

    A likelihood test on each reading: its predicted probability p(z | readings so far) against
    the probability a reading has on average under the same belief.
    """

    min_evidence_ratio: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(
        0.15, description="A reading is a mismatch when its predicted probability is below this fraction of the "
        "expected one (about 0.1 or less: a confident belief that reads a colour it says is not there)."
    )
    relocalize_mix: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.5, description="On a mismatch, mix this much uniform belief in (1 = start again from uniform); "
        "deliveries then wait for `min_updates` readings without a mismatch."
    )


class Localization(Strict):
    state_model: StateModel = Field(description="p(x_k+1 | x_k, u) for u in {-1, 0, +1}.")
    measurement_model: dict[str, dict[str, Probability]] | Literal["calibration"] = Field(
        description="p(z | x): for each true colour x, the probability of each reading z "
        "(every colour and 'nothing'); each row sums to 1. Or 'calibration': the smoothed confusion "
        "matrix learned by `mission calibrate` (needs colours.method: calibrated)."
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
    mismatch: Mismatch | None = Field(
        None, description="Re-localize when a reading contradicts the belief, instead of delivering on it (off if unset)."
    )


# --------------------------------------------------------------------- motion


class Controller(Strict):
    kind: Literal["p", "pd", "pid"] = Field("p", description="Line controller type.")
    kp: NonNegative = Field(description="rad/s per pixel of line error.")
    ki: NonNegative = Field(0.0, description="rad/s per pixel-second.")
    kd: NonNegative = Field(0.0, description="rad/s per pixel/second.")
    max_angular: Positive = Field(1.0, description="Clamp on the controller's angular command, rad/s.")


class LineSearch(Strict):
    """Where to look for a lost line before giving up (a gap in the tape, a turn too sharp, a slip)."""

    back_up_m: NonNegative = Field(
        0.3, description="Reverse at most this far, towards where the line was last seen (odometry)."
    )
    speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(0.05, description="Reversing speed, m/s.")
    sweep_deg: Annotated[float, Field(gt=0.0, le=180.0)] = Field(
        90.0, description="Then turn in place up to this far each way, first to the side the line was last seen on."
    )
    angular_speed: Annotated[float, Field(gt=0.0, le=1.82)] = Field(0.6, description="Sweep turn rate, rad/s.")
    ahead_m: NonNegative = Field(
        0.5, description="Last, drive this far straight on from where the line was last seen (a longer gap)."
    )


class LostLine(Strict):
    speed: NonNegative = Field(0.02, description="Speed while the line is lost (straight ahead), m/s.")
    timeout_s: Positive = Field(
        3.0, description="After this long lost: search if `search` is set, else the mission fails (robot stopped)."
    )
    search: LineSearch | None = Field(
        None, description="Search for the line after timeout_s; the mission fails, robot stopped, if it is not found."
    )


class LineFollowing(Strict):
    controller: Controller = Field(description="The controller that turns line error into an angular command.")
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
    beyond_patch_m: NonNegative = Field(
        0.15, description="'until_clear': once the patch has ended, drive on this far looking for the line; then "
        "hand over to line following's lost-line handling (the search starts from the patch's end, where the "
        "tape left the patch). On a curve a straight crossing comes off the tape beside it."
    )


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


class LiftDetection(Strict):
    """A robot lifted and put down elsewhere (kidnapped) must not go on with its old belief."""

    max_tilt_deg: Annotated[float, Field(gt=0.0, le=90.0)] = Field(
        10.0, description="Lifted when the IMU says the body is tilted more than this from level."
    )
    max_accel_dev: Annotated[float, Field(gt=0.0, le=50.0)] = Field(
        2.5, description="... or when the measured acceleration differs from gravity (9.81) by more than this, m/s^2."
    )
    confirm_s: NonNegative = Field(0.1, description="The tilt or acceleration must last this long (a bump does not).")
    settle_s: Positive = Field(
        1.0, description="Put down again after this long level and still (half the limits); then the filter "
        "starts again from a uniform belief and delivers only after localization.min_updates new readings."
    )


class Safety(Strict):
    stale_frame_s: Positive = Field(0.5, description="Stop the robot when the newest frame is older than this.")
    reject_frozen_frames: bool = Field(
        False, description="Frames repeating the same image (from the second repeat on) are not new: a stuck "
        "camera driver republishes its last image with new stamps. Needs sensor noise, as every real camera has."
    )
    reject_corrupted_frames: bool = Field(
        False, description="Frames with rows of random bytes (a torn or garbled transfer) are not used."
    )
    lift: LiftDetection | None = Field(
        None, description="Stop the wheels while the robot is lifted (IMU tilt or acceleration) and re-localize "
        "from scratch once it is put down. Needs a backend with an IMU (turtlebot, sim); none: not watched."
    )


class Runner(Strict):
    tick_hz: Annotated[float, Field(gt=0.0, le=200.0)] = Field(20.0, description="Tree ticks per second.")


class RunLogSpec(Strict):
    """The run log (MCAP, read by `mission report` and `run-mission --replay`); every tick is always logged."""

    frames_hz: Annotated[float, Field(ge=0.0, le=240.0)] = Field(
        1.0, description="Camera frames logged per second (0 = none). At the tick rate or more, "
        "`run-mission --replay` can re-run perception on the frames themselves."
    )
    frame_width: Annotated[int, Field(ge=16, le=4096)] = Field(
        320, description="Logged frames are scaled to this width, pixels (aspect ratio kept; never enlarged)."
    )
    jpeg_quality: Annotated[int, Field(ge=10, le=100)] = Field(80, description="JPEG quality of logged frames.")
    flush_s: Annotated[float, Field(gt=0.0, le=60.0)] = Field(
        0.5, description="Write the log to disk at least this often (wall-clock seconds): a crash loses at most this much."
    )


# ---------------------------------------------------------------------- robot


class CameraDevice(Strict):
    source: int | str = Field(
        0, description="Device index, /dev/videoN, GStreamer pipeline, video file, or image folder "
        "(a relative file or folder is taken from the mission's folder)."
    )
    width: Annotated[int, Field(ge=16, le=4096)] = Field(640, description="Requested image width, pixels.")
    height: Annotated[int, Field(ge=16, le=4096)] = Field(480, description="Requested image height, pixels.")
    fps: Positive = Field(30.0, description="Requested frame rate, frames per second.")
    timeout_s: Annotated[float, Field(gt=0.0, le=30.0)] = Field(
        2.0, description="The first frame must arrive within this; a camera silent this long ends the run (robot stopped)."
    )
    loop: bool = Field(
        False, description="Replays (video file or image folder): start again at the end instead of ending the run."
    )


class Reconnect(Strict):
    first_delay_s: Positive = Field(
        0.1, description="Wait before the first reconnect attempt after the serial link drops; doubles after each failure."
    )
    max_delay_s: Positive = Field(1.0, description="Longest wait between two reconnect attempts.")
    give_up_s: Positive = Field(
        5.0, description="End the run (robot stopped) if the link is not back after this many seconds."
    )


class RobotSpec(Strict):
    backend: Literal["sim", "turtlebot", "dynamixel"] = Field(
        "sim", description="Which backend runs the mission; `--sim` on the command line forces 'sim'."
    )
    port: str = Field("/dev/ttyACM0", description="Serial port of the OpenCR (or U2D2).")
    baudrate: Annotated[int, Field(ge=9600)] = Field(1_000_000, description="Serial baud rate of the OpenCR (or U2D2).")
    camera: CameraDevice = Field(CameraDevice(), description="The robot's camera.")
    heartbeat_s: Annotated[float, Field(gt=0.0, le=0.25)] = Field(
        0.1, description="turtlebot: OpenCR heartbeat period (the firmware stops the wheels after 0.5 s without one)."
    )
    command_timeout_s: Annotated[float, Field(ge=0.1, le=0.5)] = Field(
        0.4, description="Our command watchdog: send zero when the tree has not commanded the wheels for this long."
    )
    min_battery_v: Annotated[float, Field(ge=0.0, le=16.8)] = Field(
        11.0, description="Refuse to start below this battery voltage (Waffle Pi: 3-cell LiPo, 11.1 V nominal)."
    )
    heading: Literal["imu", "wheels"] = Field(
        "imu", description="turtlebot: odometry heading from the OpenCR's IMU yaw or from the wheels (dynamixel: wheels)."
    )
    release_torque_on_exit: bool = Field(
        True, description="Switch motor torque off after the final zero command (the wheels then turn freely)."
    )
    wheel_ids: Annotated[list[Annotated[int, Field(ge=0, le=252)]], Field(min_length=2, max_length=2)] = Field(
        [1, 2], description="dynamixel: DYNAMIXEL IDs of the [left, right] XM430 wheel motors."
    )
    bus_watchdog_s: Annotated[float, Field(ge=0.02, le=2.54)] = Field(
        0.2, description="dynamixel: the motors' own Bus Watchdog: they stop if no packet arrives for this long."
    )
    serial_timeout_s: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.05, description="Wait this long for a status packet before retrying the transaction."
    )
    retries: Annotated[int, Field(ge=0, le=10)] = Field(
        2, description="Retries of a timed-out or corrupt transaction before the link counts as lost."
    )
    reconnect: Reconnect = Field(Reconnect(), description="Reconnecting when the serial link drops (robot stopped meanwhile).")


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


class SimCamera(Strict):
    x_m: float = Field(0.13, description="Camera ahead of the wheel axle.")
    z_m: Positive = Field(0.09, description="Camera height above the floor.")
    pitch_deg: Annotated[float, Field(gt=10.0, le=90.0)] = Field(90.0, description="Tilt below horizontal (90 = straight down).")
    width: Annotated[int, Field(ge=16, le=4096)] = Field(640, description="Image width, pixels.")
    height: Annotated[int, Field(ge=16, le=4096)] = Field(480, description="Image height, pixels.")
    hfov_deg: Annotated[float, Field(gt=5.0, lt=170.0)] = Field(86.0, description="Horizontal field of view.")
    fps: Annotated[float, Field(gt=0.0, le=240.0)] = Field(30.0, description="Frame rate.")
    vignetting: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        0.0, description="Share of the brightness lost in the image corners (lens fall-off; 0 = none)."
    )


class SimDrive(Strict):
    max_linear: Positive = Field(0.26, description="Waffle Pi top speed, m/s.")
    max_angular: Positive = Field(1.82, description="Waffle Pi top turn rate, rad/s.")
    motor_tau_s: NonNegative = Field(0.1, description="First-order motor lag time constant.")
    wheel_noise: NonNegative = Field(0.02, description="Relative speed noise of the wheels (slip).")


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
    localization: Localization = Field(description="The Bayes filter over offices and when it may deliver.")
    line_following: LineFollowing = Field(description="How the robot follows the tape.")
    patch_detection: PatchDetection = Field(PatchDetection(), description="Debouncing of patch entry and exit.")
    double_check: DoubleCheck = Field(description="The second, confirming colour reading at a patch.")
    crossing: Crossing = Field(description="How the robot drives across a patch (the tape is hidden under it).")
    delivery: Delivery = Field(description="The delivery manoeuvre at a target office.")
    stop_when: StopWhen = Field(StopWhen(), description="When the mission is finished.")
    safety: Safety = Field(Safety(), description="Guards.")
    runner: Runner = Field(Runner(), description="Tick rate.")
    log: RunLogSpec = Field(RunLogSpec(), description="What the run log records (written unless `run-mission --no-log`).")
    robot: RobotSpec = Field(RobotSpec(), description="Which robot and its devices.")
    sim: SimSpec = Field(description="The simulated world (used with --sim or robot.backend: sim).")
