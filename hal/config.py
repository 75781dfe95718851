"""Settings of the robot backends: serial link, camera device, watchdogs.

The mission file's ``robot`` section; composed by missions/schema.py.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Positive = Annotated[float, Field(gt=0.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class CameraMount(Strict):
    """Where the camera sits on the robot and how it is tilted (robot frame: x forward, z up)."""

    x_m: float = Field(0.13, description="Camera ahead of the wheel axle, metres.")
    z_m: Positive = Field(0.09, description="Camera height above the floor, metres.")
    pitch_deg: Annotated[float, Field(gt=10.0, le=90.0)] = Field(
        90.0, description="Tilt below horizontal, degrees (90 = straight down)."
    )


#: Named cameras. ``course-sim``: the course simulator's camera (86 degrees, straight down, 0.13 m
#: ahead of the axle, 0.09 m up: peer-lessons.md). ``picam-v2``: the Waffle Pi's Raspberry Pi Camera
#: Module v2.1 (IMX219, 62.2 x 48.8 degrees over its full 4:3 field, turtlebot3-hardware.md section 5);
#: its mount is the robot's, so it keeps the default mount unless ``mount`` says otherwise.
CAMERA_PRESETS: dict[str, dict[str, Any]] = {
    "course-sim": {"hfov_deg": 86.0, "mount": {"x_m": 0.13, "z_m": 0.09, "pitch_deg": 90.0}},
    "picam-v2": {"hfov_deg": 62.2},
}

#: What libcamera is asked for by default: the IMX219's full-field 2x2 binned mode (TurtleBot3's
#: camera.launch.py pins the same). Asked for 640x480 alone, libcamera picks the sensor's 640x480
#: mode, a 2x centre crop that sees about 26 x 20 degrees instead of 62.2 x 48.8.
FULL_FIELD_SENSOR_MODE = "1640x1232"


class CameraDevice(Strict):
    """The robot's camera: where frames come from, and its optics and mount (the one camera
    description: perception works through it and the simulator renders it)."""

    preset: Literal["picam-v2", "course-sim"] | None = Field(
        None, description="A named camera: 'picam-v2' (62.2 degrees, the Waffle Pi's Pi Camera v2.1) or "
        "'course-sim' (the course simulator's 86 degrees, straight down at 0.13 m ahead, 0.09 m up). "
        "Keys given next to it (hfov_deg, mount.pitch_deg, ...) override the preset's."
    )
    source: int | str = Field(
        0, description="Device index, /dev/videoN, 'libcamera' (the Raspberry Pi camera through GStreamer's "
        "libcamerasrc in sensor_mode, scaled to width x height), GStreamer pipeline, video file, or image folder "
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
    hfov_deg: Annotated[float, Field(gt=5.0, lt=170.0)] = Field(
        86.0, description="Horizontal field of view of the delivered image, degrees (square pixels; the "
        "vertical follows from width/height)."
    )
    mount: CameraMount = Field(CameraMount(), description="Where the camera sits and how it is tilted.")
    sensor_mode: Annotated[str, Field(pattern=r"^[0-9]+[x:][0-9]+$")] | None = Field(
        FULL_FIELD_SENSOR_MODE, description="Raspberry Pi camera (libcamera): the sensor mode to capture in, "
        "WIDTHxHEIGHT, scaled to width x height afterwards. Default: the IMX219's full-field binned mode, so "
        "the field of view is the lens's; null lets libcamera choose (at 640x480 it crops the centre)."
    )

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        """A preset fills in what is not given; explicit keys (mount keys one by one) win."""
        if not isinstance(data, dict) or not isinstance(data.get("preset"), str) or data["preset"] not in CAMERA_PRESETS:
            return data  # not a preset's name (a list, say): the field's own validation says what was expected
        preset = CAMERA_PRESETS[data["preset"]]
        merged = {**{k: v for k, v in preset.items() if k != "mount"}, **data}
        if "mount" in preset:
            given = data.get("mount")
            if given is None or isinstance(given, dict):
                merged["mount"] = {**preset["mount"], **(given or {})}
        return merged


class Reconnect(Strict):
    first_delay_s: Positive = Field(
        0.1, description="Wait before the first reconnect attempt after the serial link drops; doubles after each failure."
    )
    max_delay_s: Positive = Field(1.0, description="Longest wait between two reconnect attempts.")
    give_up_s: Positive = Field(
        5.0, description="End the run (robot stopped) if the link is not back after this many seconds."
    )


class RobotSpec(Strict):
    backend: str = Field(
        "sim", description="Which backend runs the mission, by name in the backend table (hal/backends.py): 'sim', "
        "'turtlebot', 'dynamixel', or one an installed plug-in registers; `--sim` on the command line forces 'sim'."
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
